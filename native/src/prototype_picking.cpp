#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/face_tracking.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/prototype_set.h>
#include <facesynth/retargeting.h>
#include <facesynth/video_reader.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

namespace fs = std::filesystem;

constexpr double kMinConfidence = 0.5, kMinSharpness = 0.7, kNearDuplicate = 0.015;

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

double frame_sharpness(const cv::Mat& rgb, const Points& points) {
  const cv::Rect face = cv::Rect(cv::Point(int(points.col(0).minCoeff()), int(points.col(1).minCoeff())),
                                 cv::Point(int(points.col(0).maxCoeff()) + 1, int(points.col(1).maxCoeff()) + 1)) &
                        cv::Rect(0, 0, rgb.cols, rgb.rows);
  if (face.width < 3 || face.height < 3) return 0.0;
  cv::Mat gray, laplacian;
  cv::cvtColor(rgb(face), gray, cv::COLOR_RGB2GRAY);
  cv::Laplacian(gray, laplacian, CV_32F);
  cv::Scalar mean, deviation;
  cv::meanStdDev(laplacian, mean, deviation);
  return deviation[0] * deviation[0];
}

std::string still_name(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05d", frame);
  return name;
}

}  // namespace

const OptionTable<PrototypePickOptions>& prototype_pick_option_fields() {
  using O = PrototypePickOptions;
  static const OptionTable<PrototypePickOptions> table{"prototype picking", {
      {"count", "Prototypes", "How many prototypes to pick, the neutral included (fewer when the clip has too little variety)", OptionType::integer, 2, 200, {},
       "", [](const O& o) { return double(o.count); }, [](O& o, double v) { o.count = int(v); }},
  }};
  return table;
}

std::vector<int> pick_prototype_frames(const FaceTrack& track, const FrameMeasures& measures,
                                       const PrototypePickOptions& options) {
  check_options(prototype_pick_option_fields(), options);
  if (measures.sharpness.size() != track.frames.size()) throw InvalidArgument("one sharpness per frame is needed");
  std::vector<double> sharpness, opening;
  for (std::size_t i = 0; i < track.frames.size(); ++i)
    if (track.frames[i].points) {
      sharpness.push_back(measures.sharpness[i]);
      opening.push_back(eye_opening(*track.frames[i].points));
    }
  const double sharp = kMinSharpness * median(sharpness), open = kOpenEyesFraction * median(opening);

  // The rules, in order; each frame is counted by the first it fails.
  int unsure = 0, blurred = 0, blinking = 0, turned = 0;
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& frame = track.frames[i];
    if (!frame.points || frame.confidence < kMinConfidence) ++unsure;
    else if (measures.sharpness[i] < sharp) ++blurred;
    else if (eye_opening(*frame.points) < open) ++blinking;
    else candidates.push_back(i);
  }
  std::size_t neutral;
  if (options.neutral_frame) {
    const auto found = std::find_if(track.frames.begin(), track.frames.end(),
                                    [&](const TrackedFrame& f) { return f.frame == *options.neutral_frame; });
    if (found == track.frames.end() || !found->points)
      throw InvalidArgument("neutral frame " + std::to_string(*options.neutral_frame) + " is not a tracked frame");
    neutral = static_cast<std::size_t>(found - track.frames.begin());
  } else {
    FaceTrack closed = track;  // the closed-mouth candidates alone, the rest as if lost
    for (TrackedFrame& frame : closed.frames) frame.points.reset();
    for (std::size_t i : candidates)
      if (inner_lip_gap(*track.frames[i].points) < kClosedMouthGap) closed.frames[i].points = track.frames[i].points;
    if (closed.tracked_count() == 0)
      for (std::size_t i : candidates) closed.frames[i].points = track.frames[i].points;  // nobody closes the mouth
    if (closed.tracked_count() == 0)
      throw InvalidArgument("no frame can be a prototype: " + std::to_string(unsure) + " lost or unsure, " +
                            std::to_string(blurred) + " blurred, " + std::to_string(blinking) + " mid-blink");
    const int frame = median_shape_frame(closed);
    neutral = static_cast<std::size_t>(std::find_if(track.frames.begin(), track.frames.end(),
                                                    [&](const TrackedFrame& f) { return f.frame == frame; }) -
                                       track.frames.begin());
  }
  const Points& reference = *track.frames[neutral].points;
  const double neutral_turn = head_turn_degrees(reference), scale = eye_distance(reference);
  std::vector<Points> shapes;
  std::vector<std::size_t> usable;
  for (std::size_t i : candidates) {
    const Points& points = *track.frames[i].points;
    if (std::abs(head_turn_degrees(points) - neutral_turn) > kLargeHeadTurnDegrees) {
      ++turned;
      continue;
    }
    usable.push_back(i);
    shapes.push_back(apply_similarity(fit_similarity(points, reference), points) / scale);
  }
  const Points neutral_shape = reference / scale;
  std::vector<double> nearest(usable.size());
  for (std::size_t c = 0; c < usable.size(); ++c)
    nearest[c] = std::sqrt((shapes[c] - neutral_shape).rowwise().squaredNorm().mean());
  std::vector<int> picked = {track.frames[neutral].frame};
  while (static_cast<int>(picked.size()) < options.count) {
    const auto best = std::max_element(nearest.begin(), nearest.end());
    if (best == nearest.end() || *best < kNearDuplicate) break;
    const std::size_t c = static_cast<std::size_t>(best - nearest.begin());
    picked.push_back(track.frames[usable[c]].frame);
    for (std::size_t o = 0; o < usable.size(); ++o)
      nearest[o] = std::min(nearest[o], std::sqrt((shapes[o] - shapes[c]).rowwise().squaredNorm().mean()));
  }
  if (picked.size() < 2)
    throw InvalidArgument("only the neutral can be a prototype: of " + std::to_string(track.frames.size()) +
                          " frames, " + std::to_string(unsure) + " lost or unsure, " + std::to_string(blurred) +
                          " blurred, " + std::to_string(blinking) + " mid-blink, " + std::to_string(turned) +
                          " turned, the rest near-duplicates of the neutral");
  return picked;
}

PickedPrototypes pick_prototypes(const fs::path& video, const fs::path& folder, const LandmarkDetector& detector,
                                 const PrototypePickOptions& options, const std::optional<FaceTrack>& given,
                                 const ProgressCallback& progress) {
  // Pass 1: the raw fits (unless given) and each frame's sharpness.
  FaceTrack track;
  FrameMeasures measures;
  {
    VideoReader reader(video);
    if (given && (given->width != reader.info().width || given->height != reader.info().height))
      throw FileError(video, "is " + std::to_string(reader.info().width) + " by " +
                                 std::to_string(reader.info().height) + ", its track " + std::to_string(given->width) +
                                 " by " + std::to_string(given->height) + ": not this video's track");
    if (given) {
      track = *given;
      const double expected = std::max<double>(reader.info().frame_count_estimate, 1);
      cv::Mat rgb;
      double time;
      for (std::size_t index = 0; reader.read(rgb, time); ++index) {
        const bool has = index < track.frames.size() && track.frames[index].points;
        measures.sharpness.push_back(has ? frame_sharpness(rgb, *track.frames[index].points) : 0.0);
        if (progress) progress(0.9 * std::min(1.0, (index + 1) / expected), "measuring frames");
      }
    } else {
      track = track_frames(
          reader, detector, TrackingOptions().lost_below,
          [&](const cv::Mat& rgb, const TrackedFrame& frame) {
            measures.sharpness.push_back(frame.points ? frame_sharpness(rgb, *frame.points) : 0.0);
          },
          progress, 0.9);
    }
    if (measures.sharpness.size() != track.frames.size())
      throw FileError(video, "has " + std::to_string(measures.sharpness.size()) + " frames, its track " +
                                 std::to_string(track.frames.size()) + ": not this video's track");
  }
  if (track.tracked_count() == 0) throw FileError(video, "no face found in any frame");
  std::vector<int> frames;
  try {
    frames = pick_prototype_frames(track, measures, options);
  } catch (const InvalidArgument& problem) {
    throw FileError(video, problem.what());
  }
  // Pass 2: the picked frames as stills; prototypes.json last.
  fs::create_directories(folder);
  check_destination(folder / "prototypes.json");
  std::vector<int> sorted = frames;
  std::sort(sorted.begin(), sorted.end());
  VideoReader reader(video);
  cv::Mat rgb, pixels;
  double time;
  std::size_t next = 0;
  for (int frame = 0; next < sorted.size() && reader.read(rgb, time); ++frame) {
    if (frame != sorted[next]) continue;
    const auto& points = *std::find_if(track.frames.begin(), track.frames.end(), [&](const TrackedFrame& f) {
                            return f.frame == frame;
                          })->points;
    rgb.convertTo(pixels, CV_32F, 1.0 / 255);
    write_image(folder / (still_name(frame) + ".png"), pixels, CV_8U);
    write_pts(folder / (still_name(frame) + ".pts"), points);
    ++next;
    if (progress) progress(0.9 + 0.1 * next / sorted.size(), "writing stills");
  }
  if (next != sorted.size()) throw FileError(video, "ended before frame " + std::to_string(sorted[next]));
  write_file_atomically(folder / "prototypes.json",
                        nlohmann::json{{"neutral", still_name(frames.front())}}.dump(2) + "\n");
  return {frames, still_name(frames.front()), folder};
}

}  // namespace facesynth
