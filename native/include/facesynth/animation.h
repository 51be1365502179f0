// Animating a rig from a tracked performance: every frame of a track (retargeting.h, in the model's image)
// synthesised, delivered in frame order (facesynth animate).
#pragma once

#include <facesynth/face_track.h>
#include <facesynth/progress.h>
#include <facesynth/synthesis.h>

#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace facesynth {

// Frames [first, last] of a track by their numbers, inclusive; last = -1: to the track's end.
struct FrameRange {
  int first = 0;
  int last = -1;
};

// The points each frame of `range` is synthesised at, in order: a tracked frame's own; a lost frame holds
// the last tracked one before it (the first tracked one when none is). InvalidArgument when the track's image
// is not the model's (retarget it onto the model first), when the range is empty or outside the track's
// frames (the message states them), or when no frame of the track is tracked.
std::vector<Points> animation_points(const FaceTrack& track, const Model& model, const FrameRange& range);

// Synthesises every frame of `range` (at animation_points) and hands each to `sink` in frame order, with its
// frame number: H by W by C CV_32F, as Synthesizer::synthesize gives it, so bit-identical to synthesising
// that frame's points alone. Up to `workers` frames are synthesised at once (0: one per core), each also
// over OpenCV's pool. Progress per frame; an exception from `sink` or `progress` stops the work and is
// rethrown once every worker has stopped.
void animate(const Synthesizer& synthesizer, const FaceTrack& track, const SynthesisOptions& options,
             const FrameRange& range, const std::function<void(int frame, const cv::Mat& image)>& sink,
             const ProgressCallback& progress = {}, int workers = 0);

// The frame loop animate() runs, for points of any origin (a mesh rig's feature vertices from a take:
// arkit_take_positions): points[i] (as Synthesizer::synthesize takes them) synthesised and handed to
// sink(frames[i], image) in order, the same workers, progress and errors. InvalidArgument when the counts differ.
void animate_points(const Synthesizer& synthesizer, const std::vector<Eigen::MatrixXd>& points,
                    const std::vector<int>& frames, const SynthesisOptions& options,
                    const std::function<void(int frame, const cv::Mat& image)>& sink,
                    const ProgressCallback& progress = {}, int workers = 0);

// What animate() hands each frame to.
using FrameSink = std::function<void(int frame, const cv::Mat& image)>;

// A sink writing each frame into `folder` as frame_NNNNN<extension> by frame number (write_image at `depth`:
// ".png" and CV_8U, or ".exr" and CV_32F for maps), the folder created and checked writable before any frame.
FrameSink frame_folder_sink(const std::filesystem::path& folder, const std::string& extension, int depth);

// Whether `path` names a video file animate_to_file writes through ffmpeg (.mp4, .mov, .mkv), rather than a
// folder of frames.
bool is_video_path(const std::filesystem::path& path);

// animate() into `out`: a video (is_video_path: video_writer.h at the track's fps, with the first audio
// stream of `audio` from the range's first frame's time, when given) or a folder (created if missing) of
// frame_NNNNN.png named by frame number, each PNG as `facesynth synthesize` writes it. Every check (the
// points, the range, the destination, ffmpeg's presence) is made before the first frame; a video appears
// only complete. InvalidArgument for `audio` with a folder. Returns the number of frames written.
int animate_to_file(const Synthesizer& synthesizer, const FaceTrack& track, const SynthesisOptions& options,
                    const FrameRange& range, const std::filesystem::path& out,
                    const std::optional<std::filesystem::path>& audio = std::nullopt,
                    const ProgressCallback& progress = {});

}  // namespace facesynth
