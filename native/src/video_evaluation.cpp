#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/face_tracking.h>
#include <facesynth/file_io.h>
#include <facesynth/model.h>
#include <facesynth/synthesis.h>
#include <facesynth/video_evaluation.h>
#include <facesynth/video_reader.h>
#include <facesynth/video_writer.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>


namespace facesynth {
namespace {

namespace fs = std::filesystem;

// A frame as the prototype matching sees it: gray, a quarter of the size.
cv::Mat small_gray(const cv::Mat& image, cv::Size size) {
  cv::Mat gray, small;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  else gray = image;
  cv::resize(gray, small, size, 0, 0, cv::INTER_AREA);
  small.convertTo(small, CV_32F, image.depth() == CV_8U ? 1.0 / 255 : 1.0);
  return small;
}

// The set at the video's size.
PrototypeSet at_size(const PrototypeSet& set, cv::Size size) {
  PrototypeSet scaled = set;
  for (Prototype& p : scaled.prototypes) {
    if (p.image.size() == size) continue;
    const Eigen::Array<double, 1, 2> factor(double(size.width) / p.image.cols, double(size.height) / p.image.rows);
    cv::resize(p.image, p.image, size, 0, 0, cv::INTER_AREA);
    p.points = (p.points.array().rowwise() * factor).matrix();
  }
  return scaled;
}

void check_video_options(const VideoEvaluationOptions& options) {
  check_options(video_evaluation_option_fields(), options);
  if (options.margin < 0 || options.margin > 10000)
    throw InvalidArgument("margin must be in [0, 10000], got " + std::to_string(options.margin));
  check_synthesis_options(options.evaluation.synthesis);
}

// Pass 1: the clip tracked, and each prototype's best-matching frame.
FaceTrack track_and_match(const fs::path& video, const PrototypeSet& set, const LandmarkDetector& detector,
                          VideoEvaluation& result, const ProgressCallback& progress) {
  VideoReader reader(video);
  const cv::Size quarter(std::max(1, reader.info().width / 4), std::max(1, reader.info().height / 4));
  std::vector<cv::Mat> targets;
  for (const Prototype& p : set.prototypes) targets.push_back(small_gray(p.image, quarter));
  result.prototype_frames.assign(set.prototypes.size(), -1);
  result.prototype_match.assign(set.prototypes.size(), INFINITY);
  FaceTrack track = track_frames(
      reader, detector, TrackingOptions().lost_below,
      [&](const cv::Mat& rgb, const TrackedFrame& frame) {
        const cv::Mat small = small_gray(rgb, quarter);
        for (std::size_t p = 0; p < targets.size(); ++p) {
          const double difference = cv::norm(small, targets[p], cv::NORM_L1) / double(small.total());
          if (difference < result.prototype_match[p])
            result.prototype_match[p] = difference, result.prototype_frames[p] = frame.frame;
        }
      },
      progress, 0.4);
  if (track.tracked_count() == 0) throw FileError(video, "no face found in any of its frames");
  smooth_track(track, TrackingOptions().one_euro);
  return track;
}

}  // namespace

const OptionTable<VideoEvaluationOptions>& video_evaluation_option_fields() {
  using O = VideoEvaluationOptions;
  static const OptionTable<VideoEvaluationOptions> table{"video evaluation", {
      {"every", "Every", "Score every N-th frame of the clip", OptionType::integer, 1, 10000, {}, "",
       [](const O& o) { return double(o.every); }, [](O& o, double v) { o.every = int(v); }},
  }};
  return table;
}

VideoEvaluation evaluate_on_video(const PrototypeSet& original, const fs::path& video, const LandmarkDetector& detector,
                                  const VideoEvaluationOptions& options, const fs::path& side_by_side,
                                  const ProgressCallback& progress) {
  check_video_options(options);
  VideoEvaluation result;
  result.video = video.filename().string();
  VideoInfo info;
  { info = VideoReader(video).info(); }
  const cv::Size size(info.width, info.height);
  const PrototypeSet set = at_size(original, size);
  for (const Prototype& p : set.prototypes) result.prototype_names.push_back(p.name);
  const FaceTrack track = track_and_match(video, set, detector, result, progress);
  result.fps = track.fps;
  result.frame_count = static_cast<int>(track.frames.size());

  auto near_a_prototype = [&](int frame) {
    for (int own : result.prototype_frames)
      if (std::abs(frame - own) <= options.margin) return true;
    return false;
  };
  std::vector<int> scored;
  for (const TrackedFrame& frame : track.frames) {
    if (frame.frame % options.every != 0) continue;
    if (!frame.points) ++result.lost;
    else if (near_a_prototype(frame.frame)) ++result.left_out;
    else scored.push_back(frame.frame);
  }
  if (scored.empty())
    throw InvalidArgument(video.string() + ": no frame left to score (every " + std::to_string(options.every) + ", " +
                          std::to_string(result.lost) + " lost, " + std::to_string(result.left_out) +
                          " near a prototype's own frame)");

  if (progress) progress(0.4, "analysing the prototypes");
  const auto model = std::make_shared<const Model>(analyze(set, options.evaluation.analysis));
  const Synthesizer synthesizer(model);
  SynthesisOptions multilayer = options.evaluation.synthesis, blendshape = options.evaluation.synthesis;
  multilayer.method = SynthesisMethod::multilayer;
  blendshape.method = SynthesisMethod::blendshape;
  std::optional<VideoWriter> writer;
  if (!side_by_side.empty()) {
    fs::create_directories(side_by_side.parent_path());  // only now: every check before made nothing
    writer.emplace(side_by_side, cv::Size(3 * size.width, size.height), track.fps / options.every);
  }

  // Pass 2: the scored frames synthesised by both methods at their points and scored against themselves.
  VideoReader reader(video);
  cv::Mat rgb, truth, multi, blend;
  double time;
  std::size_t next = 0;
  for (int frame = 0; next < scored.size() && reader.read(rgb, time); ++frame) {
    if (frame != scored[next]) continue;
    const Points& points = *track.frames[frame].points;
    rgb.convertTo(truth, CV_32F, 1.0 / 255);
    synthesizer.synthesize(points, multilayer, multi);
    synthesizer.synthesize(points, blendshape, blend);
    if (truth.channels() != multi.channels()) cv::cvtColor(truth, truth, cv::COLOR_RGB2GRAY);
    const cv::Mat mask = face_mask(points, size), finest = finest_band_mask(points, size);
    result.frames.push_back(
        {frame, score_image(multi, truth, mask, 1.0, finest), score_image(blend, truth, mask, 1.0, finest)});
    if (writer) {
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{truth, blend, multi}, row);
      writer->write(row);
    }
    ++next;
    if (progress) progress(0.45 + 0.55 * next / scored.size(), "scoring frames");
  }
  if (writer) writer->finish();
  std::vector<ImageScores> multi_scores, blend_scores;
  for (const ScoredFrame& f : result.frames) multi_scores.push_back(f.multilayer), blend_scores.push_back(f.blendshape);
  result.mean_multilayer = mean_scores(multi_scores);
  result.mean_blendshape = mean_scores(blend_scores);
  return result;
}

}  // namespace facesynth
