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

#include "report_text.h"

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

void check_options(const VideoEvaluationOptions& options) {
  if (options.every < 1 || options.every > 10000)
    throw InvalidArgument("every must be in [1, 10000], got " + std::to_string(options.every));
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

VideoEvaluation evaluate_on_video(const PrototypeSet& original, const fs::path& video, const LandmarkDetector& detector,
                                  const VideoEvaluationOptions& options, const fs::path& side_by_side,
                                  const ProgressCallback& progress) {
  check_options(options);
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

namespace {

// One method's figure over the scored frames as an SVG polyline in a width by height box.
std::string polyline(const VideoEvaluation& e, double low, double high, int width, int height, bool multilayer,
                     bool detail) {
  std::ostringstream points;
  points << std::fixed << std::setprecision(1);
  for (const ScoredFrame& f : e.frames) {
    const ImageScores& s = multilayer ? f.multilayer : f.blendshape;
    const double value = detail ? s.detail_ratio : s.ssim;
    const double x = 40 + (width - 50) * double(f.frame) / std::max(1, e.frame_count - 1);
    const double y = 10 + (height - 30) * (1.0 - (std::clamp(value, low, high) - low) / (high - low));
    points << x << "," << y << " ";
  }
  return points.str();
}

std::string chart(const VideoEvaluation& e, bool detail) {
  const int width = 1200, height = 260;
  double low = INFINITY, high = -INFINITY;
  for (const ScoredFrame& f : e.frames)
    for (const ImageScores* s : {&f.multilayer, &f.blendshape}) {
      const double v = detail ? s->detail_ratio : s->ssim;
      low = std::min(low, v), high = std::max(high, v);
    }
  if (!(high > low)) high = low + 1e-3;
  std::ostringstream svg;
  svg << std::fixed << std::setprecision(3);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\">"
      << "<rect x=\"40\" y=\"10\" width=\"" << width - 50 << "\" height=\"" << height - 30
      << "\" fill=\"none\" stroke=\"#999\"/>"
      << "<text x=\"2\" y=\"20\" font-size=\"11\">" << high << "</text>"
      << "<text x=\"2\" y=\"" << height - 20 << "\" font-size=\"11\">" << low << "</text>"
      << "<text x=\"40\" y=\"" << height - 4 << "\" font-size=\"11\">frame 0</text>"
      << "<text x=\"" << width - 90 << "\" y=\"" << height - 4 << "\" font-size=\"11\">frame " << e.frame_count - 1
      << "</text>";
  for (int own : e.prototype_frames) {
    const double x = 40 + (width - 50) * double(own) / std::max(1, e.frame_count - 1);
    svg << "<line x1=\"" << x << "\" x2=\"" << x << "\" y1=\"10\" y2=\"" << height - 20
        << "\" stroke=\"#ddd\" stroke-dasharray=\"3,3\"/>";
  }
  svg << "<polyline fill=\"none\" stroke=\"#d62728\" stroke-width=\"1.2\" points=\""
      << polyline(e, low, high, width, height, false, detail) << "\"/>"
      << "<polyline fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1.2\" points=\""
      << polyline(e, low, high, width, height, true, detail) << "\"/></svg>";
  return svg.str();
}

}  // namespace

void write_video_evaluation_report(const VideoEvaluation& e, const fs::path& folder) {
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw FileError(folder, "cannot create the report folder: " + error.message());
  nlohmann::json report = {
      {"video", e.video},
      {"fps", e.fps},
      {"frame_count", e.frame_count},
      {"lost", e.lost},
      {"left_out", e.left_out},
      {"prototypes", nlohmann::json::array()},
      {"frames", nlohmann::json::array()},
      {"mean", {{"multilayer", scores_json(e.mean_multilayer)}, {"blendshape", scores_json(e.mean_blendshape)}}}};
  for (std::size_t p = 0; p < e.prototype_names.size(); ++p)
    report["prototypes"].push_back(
        {{"name", e.prototype_names[p]}, {"frame", e.prototype_frames[p]}, {"match", e.prototype_match[p]}});
  for (const ScoredFrame& f : e.frames)
    report["frames"].push_back(
        {{"frame", f.frame}, {"multilayer", scores_json(f.multilayer)}, {"blendshape", scores_json(f.blendshape)}});
  std::ostringstream table;
  table << std::fixed << std::setprecision(3)
        << "| method | SSIM | blurred SSIM | PSNR | detail ratio | equivalent blur | finest band |\n"
           "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [name, s] :
       {std::pair<const char*, const ImageScores&>{"multilayer", e.mean_multilayer}, {"blendshape", e.mean_blendshape}})
    table << "| " << name << " | " << s.ssim << " | " << s.blurred_ssim << " | " << s.psnr << " | " << s.detail_ratio
          << " | " << s.equivalent_blur << " | " << s.finest_band_ratio << " |\n";
  std::ostringstream prototypes;
  prototypes << std::fixed << std::setprecision(3);
  for (std::size_t p = 0; p < e.prototype_names.size(); ++p)
    prototypes << (p ? ", " : "") << e.prototype_names[p] << " at " << e.prototype_frames[p] << " ("
               << e.prototype_match[p] << ")";
  const std::string summary = "Every scored frame of " + e.video + " (" + std::to_string(e.frames.size()) + " of " +
                              std::to_string(e.frame_count) + "; " + std::to_string(e.lost) + " lost, " +
                              std::to_string(e.left_out) +
                              " near a prototype's own frame) re-synthesised from the prototypes at its tracked "
                              "points and scored against itself inside the face; the means:";
  write_file_atomically(folder / "report.json", report.dump(2) + "\n");
  write_file_atomically(folder / "report.md", "# facesynth evaluation on video\n\n" + summary + "\n\n" + table.str() +
                                                  "\nThe prototypes' own frames (mean absolute difference there): " +
                                                  prototypes.str() + ".\n");
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>facesynth evaluation on "
       << html_escaped(e.video) << "</title><style>body{font-family:sans-serif;margin:2em;color:#222}"
       << "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}"
       << "</style></head><body>\n<h1>facesynth evaluation on " << html_escaped(e.video) << "</h1>\n<p>"
       << html_escaped(summary) << "</p>\n<table><tr><th>method</th><th>SSIM</th><th>blurred SSIM</th><th>PSNR</th>"
       << "<th>detail ratio</th><th>equivalent blur</th><th>finest band</th></tr>\n"
       << std::fixed << std::setprecision(3);
  for (const auto& [name, s] : {std::pair<const char*, const ImageScores&>{"multi-layer", e.mean_multilayer},
                                {"blend shape", e.mean_blendshape}})
    html << "<tr><td>" << name << "</td><td>" << s.ssim << "</td><td>" << s.blurred_ssim << "</td><td>" << s.psnr
         << "</td><td>" << s.detail_ratio << "</td><td>" << s.equivalent_blur << "</td><td>" << s.finest_band_ratio
         << "</td></tr>\n";
  html << "</table>\n<h2>SSIM per frame</h2><p><span style=\"color:#1f77b4\">multi-layer</span>, "
       << "<span style=\"color:#d62728\">blend shape</span>; dashed: the prototypes' own frames</p>\n"
       << chart(e, false) << "\n<h2>Detail ratio per frame</h2>\n"
       << chart(e, true) << "\n<p>Prototypes: " << html_escaped(prototypes.str()) << "</p>\n</body></html>\n";
  write_file_atomically(folder / "report.html", html.str());
}

}  // namespace facesynth
