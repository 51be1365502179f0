// Tracking a face through a video: dlib's 68 points on every frame (facesynth track).
//
// The HOG detector runs on the first frame and whenever the face is lost; on every other frame the shape
// predictor starts from a box predicted from the previous frame's points (the detector box's place and size
// relative to the points' centroid and RMS radius, learnt from the last detection), which is some 40 times
// cheaper than detecting.
//
// Confidence. The predictor says nothing of how well it fitted, so the fit is run twice: once from the
// predicted box (shape A), once from the box shape A implies (shape B). On a face both land on the same
// shape; away from one the cascade's answer depends on where it starts. With d the RMS distance between A and
// B over the eyes' distance, confidence = exp(-(d / d_0)²), d_0 = 0.04. A frame below `lost_below` is
// detected afresh; if that fails too (or finds no face) the frame is lost: no points, and the confidence of
// the best fit it rejected (0 when there was none).
//
// Jitter: one_euro_filter.h over each run of tracked frames, on the coordinates divided by the clip's median
// eye distance (so its parameters do not depend on the video's resolution); a lost frame restarts it.
#pragma once

#include <facesynth/face_track.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/one_euro_filter.h>
#include <facesynth/option_table.h>
#include <facesynth/progress.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <opencv2/core.hpp>

namespace facesynth {

// The user-facing members' ranges, defaults and help: tracking_option_fields() (face_tracking.cpp).
struct TrackingOptions {
  bool smoothing = true;                      // the One Euro filter over each run of tracked frames
  OneEuroParameters one_euro{2.0, 3.0, 1.0};  // units: eye distances, seconds (see above)
  double lost_below = 0.3;                    // confidence under which a frame is detected afresh / lost
  double min_tracked_fraction = 0.5;          // fewer tracked frames than this: the whole clip fails
};

// The table of TrackingOptions (option_table.h): smoothing, min_cutoff, beta, lost_below and
// min_tracked_fraction. The CLI's track flags, track()'s keywords, the stub and the add-on's are made from it.
const OptionTable<TrackingOptions>& tracking_option_fields();

// InvalidArgument("tracking: " + the first row's problem), also for one_euro.derivative_cutoff <= 0.
void check_tracking_options(const TrackingOptions& options);

// One frame at a time, for callers that decode themselves.
class FaceTracker {
 public:
  // lost_below: in [0, 1] (TrackingOptions::lost_below).
  FaceTracker(const LandmarkDetector& detector, double lost_below);
  // `rgb`: H by W by 3 CV_8U (R, G, B) or H by W CV_8U gray. Returns the frame's raw (unsmoothed) points: a
  // lost frame has none (and the confidence of the best fit it rejected). InvalidArgument for another type.
  TrackedFrame track(const cv::Mat& rgb, int frame, double time);

 private:
  struct BoxRelation {
    double dx = 0, dy = 0, size = 0;  // box centre offset and side, in RMS radii of the points
  };
  std::optional<TrackedFrame> fit_from(const cv::Mat& gray, const FaceBox& box, int frame, double time) const;
  FaceBox box_from(const Points& points) const;

  const LandmarkDetector& detector_;
  double lost_below_;
  std::optional<BoxRelation> relation_;
  std::optional<Points> previous_;
};

class VideoReader;

// Tracks every frame `reader` has left (raw fits: no smoothing), calling `each(rgb, frame)` after each
// (callers that also measure the frames); progress rises to `progress_share` over the clip (from its frame
// count estimate). Times that do not increase (some containers repeat one) are moved to 1/fps after the last.
FaceTrack track_frames(VideoReader& reader, const LandmarkDetector& detector, double lost_below,
                       const std::function<void(const cv::Mat& rgb, const TrackedFrame& frame)>& each = {},
                       const ProgressCallback& progress = {}, double progress_share = 1.0);

// Applies the One Euro filter to the tracked frames of `track` in place (each run of consecutive tracked
// frames filtered on its own; lost frames stay lost). InvalidArgument for parameters OneEuroFilter refuses.
void smooth_track(FaceTrack& track, const OneEuroParameters& parameters);

// Decodes `video` (video_reader.h) and tracks every frame. InvalidArgument for options out of range
// (check_tracking_options, before the video is opened); FileError naming the video when it cannot be read or
// decoded, has no frames, when no frame shows a face, or when fewer than `min_tracked_fraction` of its frames
// were tracked. Progress is reported per frame (fraction from the container's frame count estimate); an
// exception from it cancels, and is rethrown.
FaceTrack track_video(const std::filesystem::path& video, const LandmarkDetector& detector,
                      const TrackingOptions& options, const ProgressCallback& progress = {});

}  // namespace facesynth
