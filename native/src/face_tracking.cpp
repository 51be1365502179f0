#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/face_tracking.h>
#include <facesynth/video_reader.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>

namespace facesynth {
namespace {

constexpr double kConsistencyScale = 0.04;  // d_0 in face_tracking.h

// Centroid and RMS radius of a shape: the frame a detector box is placed in.
void centre_and_radius(const Points& points, Eigen::RowVector2d& centre, double& radius) {
  centre = points.colwise().mean();
  radius = std::sqrt((points.rowwise() - centre).rowwise().squaredNorm().mean());
}

constexpr double kUnbounded = std::numeric_limits<double>::infinity();

std::vector<OptionField<TrackingOptions>> tracking_rows() {
  using O = TrackingOptions;
  return {
      {"smoothing", "Smoothing", "Remove tracking jitter with the One Euro filter", OptionType::boolean, 0, 1,
       {{"one-euro", "One Euro", "The One Euro filter"}, {"none", "None", "The raw fits"}}, "",
       [](const O& o) { return o.smoothing ? 1.0 : 0.0; }, [](O& o, double v) { o.smoothing = v != 0; }},
      {"min_cutoff", "Cutoff at Rest", "One Euro filter: the cutoff at rest, in Hz (lower: less jitter, more lag)",
       OptionType::real, 0.01, kUnbounded, {}, "",
       [](const O& o) { return o.one_euro.min_cutoff; }, [](O& o, double v) { o.one_euro.min_cutoff = v; }},
      {"beta", "Speed Coefficient",
       "One Euro filter: how fast the cutoff rises with speed, per eye distance per second (higher: less lag in "
       "fast moves)",
       OptionType::real, 0, kUnbounded, {}, "",
       [](const O& o) { return o.one_euro.beta; }, [](O& o, double v) { o.one_euro.beta = v; }},
      {"lost_below", "Lost Below",
       "Confidence under which a frame is detected afresh, and lost if that fails too (0: never lost)",
       OptionType::real, 0, 1, {}, "",
       [](const O& o) { return o.lost_below; }, [](O& o, double v) { o.lost_below = v; }},
      {"min_tracked_fraction", "Least Tracked Fraction",
       "The clip fails when fewer of its frames than this fraction were tracked", OptionType::real, 0, 1, {}, "",
       [](const O& o) { return o.min_tracked_fraction; }, [](O& o, double v) { o.min_tracked_fraction = v; }},
  };
}

}  // namespace

const OptionTable<TrackingOptions>& tracking_option_fields() {
  static const OptionTable<TrackingOptions> table{"tracking", tracking_rows()};
  return table;
}

void check_tracking_options(const TrackingOptions& options) {
  check_options(tracking_option_fields(), options);
  if (!(std::isfinite(options.one_euro.derivative_cutoff) && options.one_euro.derivative_cutoff > 0))
    throw InvalidArgument("tracking: derivative_cutoff must be a finite number > 0, got " +
                          std::to_string(options.one_euro.derivative_cutoff));
}

FaceTracker::FaceTracker(const LandmarkDetector& detector, double lost_below)
    : detector_(detector), lost_below_(lost_below) {
  check_option(tracking_option_fields(), "lost_below", lost_below);
}

FaceBox FaceTracker::box_from(const Points& points) const {
  Eigen::RowVector2d centre;
  double radius;
  centre_and_radius(points, centre, radius);
  const double half = 0.5 * relation_->size * radius;
  const double x = centre.x() + relation_->dx * radius, y = centre.y() + relation_->dy * radius;
  return {x - half, y - half, x + half, y + half};
}

std::optional<TrackedFrame> FaceTracker::fit_from(const cv::Mat& gray, const FaceBox& box, int frame,
                                                  double time) const {
  const Points first = detector_.fit(gray, box);
  Points second = detector_.fit(gray, box_from(first));
  const double scale = eye_distance(second);
  if (!(scale > 1.0)) return std::nullopt;  // a collapsed shape: not a face
  const double d = std::sqrt((first - second).rowwise().squaredNorm().mean()) / scale;
  TrackedFrame result;
  result.frame = frame;
  result.time = time;
  result.confidence = std::exp(-(d / kConsistencyScale) * (d / kConsistencyScale));
  result.points = std::move(second);
  return result;
}

TrackedFrame FaceTracker::track(const cv::Mat& image, int frame, double time) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw InvalidArgument("tracking: a frame must be 8-bit gray or RGB, got " + std::to_string(image.channels()) +
                          " channels of depth " + std::to_string(image.depth()));
  cv::Mat gray;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  else gray = image;
  TrackedFrame lost;  // what a lost frame says: the best confidence of the fits it rejected
  lost.frame = frame;
  lost.time = time;
  if (previous_) {
    std::optional<TrackedFrame> tracked = fit_from(gray, box_from(*previous_), frame, time);
    if (tracked && tracked->confidence >= lost_below_) {
      previous_ = tracked->points;
      return *tracked;
    }
    if (tracked) lost.confidence = tracked->confidence;
  }
  // First frame, or the face was lost: detect afresh, nearest the last position when there are several faces.
  std::vector<FaceBox> faces = detector_.find_faces(gray);
  if (previous_ && faces.size() > 1) {
    const Eigen::RowVector2d last = previous_->colwise().mean();
    std::sort(faces.begin(), faces.end(), [&](const FaceBox& a, const FaceBox& b) {
      auto distance = [&](const FaceBox& f) {
        return (Eigen::RowVector2d(0.5 * (f.left + f.right), 0.5 * (f.top + f.bottom)) - last).norm();
      };
      return distance(a) < distance(b);
    });
  }
  previous_.reset();
  if (faces.empty()) return lost;
  const FaceBox& face = faces.front();
  const Points shape = detector_.fit(gray, face);
  Eigen::RowVector2d centre;
  double radius;
  centre_and_radius(shape, centre, radius);
  if (!(radius > 0.0)) return lost;
  relation_ = BoxRelation{(0.5 * (face.left + face.right) - centre.x()) / radius,
                          (0.5 * (face.top + face.bottom) - centre.y()) / radius,
                          0.5 * (face.width() + face.height()) / radius};
  std::optional<TrackedFrame> detected = fit_from(gray, face, frame, time);
  if (!detected || detected->confidence < lost_below_) {
    if (detected) lost.confidence = std::max(lost.confidence, detected->confidence);
    return lost;
  }
  previous_ = detected->points;
  return *detected;
}

void smooth_track(FaceTrack& track, const OneEuroParameters& parameters) {
  std::vector<double> distances;
  for (const TrackedFrame& frame : track.frames)
    if (frame.points) distances.push_back(eye_distance(*frame.points));
  if (distances.empty()) return;
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  const double scale = std::max(distances[distances.size() / 2], 1e-6);
  // The filter is linear in its input but for the cutoff's rise with speed: filtering pixels with beta / scale
  // is filtering eye distances with beta.
  OneEuroParameters in_pixels = parameters;
  in_pixels.beta = parameters.beta / scale;
  OneEuroFilter filter(in_pixels);
  for (TrackedFrame& frame : track.frames) {
    if (!frame.points) {
      filter.reset();
      continue;
    }
    Eigen::Map<Eigen::VectorXd> coordinates(frame.points->data(), frame.points->size());
    coordinates = filter.filter(coordinates, frame.time);
  }
}

FaceTrack track_frames(VideoReader& reader, const LandmarkDetector& detector, double lost_below,
                       const std::function<void(const cv::Mat&, const TrackedFrame&)>& each,
                       const ProgressCallback& progress, double progress_share) {
  FaceTrack track;
  track.video = reader.path().filename().string();
  track.fps = reader.info().fps;
  track.width = reader.info().width;
  track.height = reader.info().height;
  FaceTracker tracker(detector, lost_below);
  const double expected = std::max<double>(reader.info().frame_count_estimate, 1);
  cv::Mat rgb;
  double time = 0.0, last_time = -1.0;
  for (int frame = 0; reader.read(rgb, time); ++frame) {
    if (!(time > last_time)) time = last_time + 1.0 / track.fps;
    last_time = time;
    track.frames.push_back(tracker.track(rgb, frame, time));
    if (each) each(rgb, track.frames.back());
    if (progress) progress(progress_share * std::min(1.0, (frame + 1) / expected), "tracking");
  }
  return track;
}

FaceTrack track_video(const std::filesystem::path& video, const LandmarkDetector& detector,
                      const TrackingOptions& options, const ProgressCallback& progress) {
  check_tracking_options(options);
  VideoReader reader(video);
  FaceTrack track = track_frames(reader, detector, options.lost_below, {}, progress);
  if (track.frames.empty()) throw FileError(video, "has no frames");
  const int tracked = track.tracked_count(), total = static_cast<int>(track.frames.size());
  if (tracked == 0) throw FileError(video, "no face found in any of its " + std::to_string(total) + " frames");
  if (tracked < options.min_tracked_fraction * total)
    throw FileError(video, "the face was tracked in only " + std::to_string(tracked) + " of " + std::to_string(total) +
                               " frames (under " +
                               std::to_string(int(std::lround(options.min_tracked_fraction * 100))) +
                               " %): too little of the clip shows a face dlib can follow");
  if (options.smoothing) smooth_track(track, options.one_euro);
  return track;
}

}  // namespace facesynth
