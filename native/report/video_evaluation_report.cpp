#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/video_evaluation_report.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "report_text.h"

namespace facesynth {
namespace fs = std::filesystem;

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
