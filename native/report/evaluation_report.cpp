#include <facesynth/errors.h>
#include <facesynth/evaluation_report.h>
#include <facesynth/face_layout.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>

#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "report_text.h"

namespace facesynth {
namespace fs = std::filesystem;

namespace {

// The mean of one method's scores: over the whole face, or (inside) over the results that have inside
// scores (unset when none has).
std::optional<ImageScores> mean_of(const std::vector<HeldOutResult>& results, bool multilayer, bool inside = false) {
  std::vector<ImageScores> scores;
  for (const auto& r : results) {
    const std::optional<ImageScores>& s =
        inside ? (multilayer ? r.multilayer_inside : r.blendshape_inside) : (multilayer ? r.multilayer : r.blendshape);
    if (s) scores.push_back(*s);
  }
  if (scores.empty()) return std::nullopt;
  return mean_scores(scores);
}

nlohmann::json inside_json(const std::optional<ImageScores>& multilayer, const std::optional<ImageScores>& blendshape) {
  if (!multilayer || !blendshape) return nullptr;
  return {{"multilayer", scores_json(*multilayer)}, {"blendshape", scores_json(*blendshape)}};
}

// A float map (a displacement) as shaded relief lit from the upper left, its slopes scaled by the truth's
// so the three panels compare: their values (millimetres, say) would show as flat white.
// The slope towards the light (upper left) of a map's luminance: d/dx + d/dy.
cv::Mat slope(const cv::Mat& map) {
  const cv::Mat gray = luminance(map);
  cv::Mat gx, gy;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3, 0.125);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3, 0.125);
  return gx + gy;
}

cv::Mat relief(const cv::Mat& map, double slope_scale) { return 0.5 - 0.2 / slope_scale * slope(map); }

// truth | blend shape | multi-layer over the face's box, then the box's centre enlarged to each face's width.
cv::Mat montage(const HeldOutResult& r) {
  const cv::Rect box = cv::boundingRect(r.mask) & cv::Rect(cv::Point(0, 0), r.truth.size());
  std::vector<cv::Mat> faces, crops;
  const int side = std::max(8, std::min(box.width, box.height) / 4);
  const cv::Rect detail(box.x + box.width / 2 - side / 2, box.y + box.height / 3 - side / 2, side, side);
  std::vector<cv::Mat> shown{r.truth, r.blendshape_image, r.multilayer_image};
  if (r.measurements) {
    cv::Scalar mean, deviation;
    cv::meanStdDev(slope(r.truth), mean, deviation, r.mask);
    for (cv::Mat& image : shown) image = relief(image, std::max(deviation[0], 1e-12));
  }
  for (const cv::Mat* image : {&shown[0], &shown[1], &shown[2]}) {
    cv::Mat face;
    cv::resize(as_rgb(*image)(box), face, cv::Size(box.width * 400 / box.height, 400), 0, 0, cv::INTER_AREA);
    faces.push_back(face);
    cv::Mat crop;
    cv::resize(as_rgb(*image)(detail & cv::Rect(cv::Point(0, 0), image->size())), crop, cv::Size(face.cols, face.cols),
               0, 0, cv::INTER_NEAREST);
    crops.push_back(crop);
  }
  cv::Mat top, bottom, all;
  cv::hconcat(faces, top);
  cv::hconcat(crops, bottom);
  cv::vconcat(top, bottom, all);
  cv::min(cv::max(all, 0.0), 1.0, all);
  return all;
}

// Text drawn turned a quarter left (read bottom to top), its baseline's start at `at`: long names fit under
// narrow bars.
void vertical_text(cv::Mat& chart, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  cv::Mat label(size.height + baseline + 2, size.width + 2, chart.type(), cv::Scalar::all(1.0));
  cv::putText(label, text, {1, size.height + 1}, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
  cv::Mat turned;
  cv::rotate(label, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect where =
      cv::Rect(at.x - turned.cols / 2, at.y, turned.cols, turned.rows) & cv::Rect(0, 0, chart.cols, chart.rows);
  turned(cv::Rect(0, 0, where.width, where.height)).copyTo(chart(where));
}

// Two bar charts, detail ratio and SSIM, of both methods per held-out prototype and their mean: a y axis with
// ticks and gridlines, each bar's value above it, the full names under the bars, a legend.
cv::Mat figures(const std::vector<HeldOutResult>& results, const ImageScores& mean_blend,
                const ImageScores& mean_multi) {
  struct Group {
    std::string name;
    ImageScores blend, multi;
  };
  std::vector<Group> groups;
  for (const HeldOutResult& r : results) groups.push_back({r.name, r.blendshape, r.multilayer});
  groups.push_back({"mean", mean_blend, mean_multi});
  int longest = 0;
  for (const Group& g : groups) {
    int baseline = 0;
    longest = std::max(longest, cv::getTextSize(g.name, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width);
  }
  const int bar = 30, gap = 18, group = 2 * bar + gap, left = 70, plot = 260, title = 40;
  const int width = std::max(620, left + group * int(groups.size()) + 20);
  const int panel_height = title + plot + 12;
  const int names_top = 2 * panel_height + 10, height = names_top + longest + 50;
  cv::Mat chart(height, width, CV_32FC3, cv::Scalar::all(1.0));
  const cv::Scalar black = cv::Scalar::all(0), grid = cv::Scalar::all(0.85);
  const cv::Scalar blend(0.6, 0.6, 0.6), multi(0.9, 0.45, 0.1);  // RGB (write_image takes RGB): grey, orange
  for (int panel = 0; panel < 2; ++panel) {
    const int top_y = panel * panel_height + title, base = top_y + plot;
    const double top = panel == 0 ? 1.5 : 1.0, step = panel == 0 ? 0.25 : 0.2;
    const std::string heading = panel == 0 ? "Detail ratio (fine detail against the truth's; 1 = as much)"
                                           : "SSIM against the truth (1 = identical)";
    cv::putText(chart, heading, {left, top_y - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
    for (double tick = 0; tick <= top + 1e-9; tick += step) {
      const int y = base - int(std::lround(plot * tick / top));
      cv::line(chart, {left, y}, {width - 10, y},
               std::abs(tick - 1) < 1e-9 && panel == 0 ? cv::Scalar(0.3, 0.7, 0.3) : grid, 1);
      cv::line(chart, {left - 5, y}, {left, y}, black, 1);
      std::ostringstream label;
      label << std::fixed << std::setprecision(2) << tick;
      cv::putText(chart, label.str(), {left - 45, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    }
    cv::line(chart, {left, top_y}, {left, base}, black, 1);
    cv::line(chart, {left, base}, {width - 10, base}, black, 1);
    for (size_t i = 0; i < groups.size(); ++i) {
      const double values[2] = {panel == 0 ? groups[i].blend.detail_ratio : groups[i].blend.ssim,
                                panel == 0 ? groups[i].multi.detail_ratio : groups[i].multi.ssim};
      for (int k = 0; k < 2; ++k) {
        const int x = left + gap / 2 + int(i) * group + k * bar;
        const int h = int(std::lround(plot * std::clamp(values[k] / top, 0.0, 1.0)));
        cv::rectangle(chart, {x + 1, base - h}, {x + bar - 2, base}, k == 0 ? blend : multi, cv::FILLED);
        std::ostringstream value;
        value << std::fixed << std::setprecision(2) << values[k];
        cv::putText(chart, value.str(), {x - 1, base - h - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.33, black, 1, cv::LINE_AA);
      }
    }
  }
  for (size_t i = 0; i < groups.size(); ++i)  // the full name under each pair of bars
    vertical_text(chart, groups[i].name, {left + gap / 2 + int(i) * group + bar, names_top}, 0.45, black);
  const int legend_y = height - 22;
  cv::rectangle(chart, {left, legend_y - 10}, {left + 14, legend_y + 2}, blend, cv::FILLED);
  cv::putText(chart, "blend shape", {left + 20, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  cv::rectangle(chart, {left + 140, legend_y - 10}, {left + 154, legend_y + 2}, multi, cv::FILLED);
  cv::putText(chart, "multi-layer (facesynth)", {left + 160, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
              cv::LINE_AA);
  return chart;
}

// Text for HTML: the five characters that would otherwise be markup.
// report.html: the table, the figures and every held-out frame's montage, as local files beside it (no
// network, no scripts).
std::string html_report(const std::vector<HeldOutResult>& results, const ImageScores& mean_multi,
                        const ImageScores& mean_blend, bool in_sample) {
  const std::string title = in_sample ? "facesynth in-sample evaluation" : "facesynth leave-one-out evaluation";
  std::ostringstream html;
  html << std::fixed << std::setprecision(3);
  html
      << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
      << "<title>" << title << "</title>\n<style>\n"
      << "body{font-family:sans-serif;margin:2em;max-width:1400px;color:#222}\n"
      << "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}\n"
      << "th{background:#f3f3f3}td.name,th.name{text-align:left}tr.mean td{font-weight:bold;background:#fafafa}\n"
      << "td.better,tr.mean td.better{background:#e1f0e1}figure{margin:1.5em 0}figcaption{color:#555;margin-top:.3em}\n"
      << "img{max-width:100%;border:1px solid #ddd}\n</style></head><body>\n"
      << "<h1>" << title << "</h1>\n"
      << (in_sample ? "<p>Each non-neutral prototype is synthesised at its own feature points from a model of the "
                      "whole set, by blend shape and by facesynth's multi-layer method, then compared with itself "
                      "(ideally identical: what the model reproduces). SSIM and "
                    : "<p>Each non-neutral prototype is held out and synthesised at its own feature points from the "
                      "others, by blend shape and by facesynth's multi-layer method, then compared with the photo it "
                      "never saw. SSIM and ")
      << "blurred SSIM: structural similarity (1 = identical); PSNR in dB; detail ratio: the synthesis's fine "
      << "detail over the truth's (1 = as much, below 1 = blurred); equivalent blur: the Gaussian &sigma; (px) "
      << "that blurs the truth to the same detail; finest band: the energy of the finest band (the image less its "
      << "blur by &sigma; 1 px) over the truth's, on the face less the eyes and the mouth (1 = as much, above 1 = "
      << "invented). The better value of each pair is shaded.</p>\n";
  html << "<table>\n<tr><th class=\"name\">" << (in_sample ? "prototype" : "held out")
       << "</th><th class=\"name\">method</th><th>SSIM</th>"
       << "<th>blurred SSIM</th><th>PSNR</th><th>detail ratio</th><th>equivalent blur</th><th>finest band</th></tr>\n";
  const auto rows = [&](const std::string& name, const ImageScores& multi, const ImageScores& blend, bool mean) {
    // A value, shaded when it is the better of the pair: `merit` of each (higher is better).
    const auto cell = [&](double value, double merit, double other_merit) {
      html << "<td" << (merit > other_merit ? " class=\"better\"" : "") << ">" << value << "</td>";
    };
    const auto row = [&](const char* method, const ImageScores& s, const ImageScores& o) {
      html << "<tr" << (mean ? " class=\"mean\"" : "") << "><td class=\"name\">" << html_escaped(name)
           << "</td><td class=\"name\">" << method << "</td>";
      cell(s.ssim, s.ssim, o.ssim);
      cell(s.blurred_ssim, s.blurred_ssim, o.blurred_ssim);
      cell(s.psnr, s.psnr, o.psnr);
      cell(s.detail_ratio, -std::abs(s.detail_ratio - 1), -std::abs(o.detail_ratio - 1));  // nearer 1 is better
      cell(s.equivalent_blur, -s.equivalent_blur, -o.equivalent_blur);
      cell(s.finest_band_ratio, -std::abs(s.finest_band_ratio - 1), -std::abs(o.finest_band_ratio - 1));
      html << "</tr>\n";
    };
    row("multi-layer", multi, blend);
    row("blend shape", blend, multi);
  };
  for (const HeldOutResult& r : results) rows(r.name, r.multilayer, r.blendshape, false);
  rows("mean", mean_multi, mean_blend, true);
  html << "</table>\n<figure><img src=\"figures.png\" alt=\"bar charts of detail ratio and SSIM\">"
       << "<figcaption>Detail ratio and SSIM per held-out prototype and their mean.</figcaption></figure>\n";
  for (const HeldOutResult& r : results)
    html << "<h2>" << html_escaped(r.name) << "</h2>\n<figure><img src=\"" << html_escaped(r.name) << ".png\" alt=\""
         << html_escaped(r.name) << ": truth, blend shape, multi-layer\"><figcaption>Left to right: the held-out "
         << (r.measurements ? "map (shaded relief)" : "photo")
         << ", blend shape, multi-layer; below, the centre of each face "
         << "enlarged.</figcaption></figure>\n";
  html << "</body></html>\n";
  return html.str();
}

}  // namespace

void write_evaluation_report(const std::vector<HeldOutResult>& results, const fs::path& folder, bool in_sample) {
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw FileError(folder, "cannot create the report folder: " + error.message());
  nlohmann::json report = {{"prototypes", nlohmann::json::array()}};
  const std::string header = std::string("| ") + (in_sample ? "prototype" : "held out") +
                             " | method | SSIM | blurred SSIM | PSNR | detail ratio | equivalent blur | finest band |\n"
                             "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  std::ostringstream table, inside_table;  // the whole face; inside the outside's band
  table << std::fixed << std::setprecision(3) << header;
  inside_table << std::fixed << std::setprecision(3);
  const auto row = [](std::ostringstream& to, const std::string& name, const char* method,
                      const std::optional<ImageScores>& s) {
    if (s)
      to << "| " << name << " | " << method << " | " << s->ssim << " | " << s->blurred_ssim << " | " << s->psnr << " | "
         << s->detail_ratio << " | " << s->equivalent_blur << " | " << s->finest_band_ratio << " |\n";
  };
  for (const HeldOutResult& r : results) {
    report["prototypes"].push_back({{"name", r.name},
                                    {"multilayer", scores_json(r.multilayer)},
                                    {"blendshape", scores_json(r.blendshape)},
                                    {"inside", inside_json(r.multilayer_inside, r.blendshape_inside)}});
    row(table, r.name, "multilayer", r.multilayer);
    row(table, r.name, "blendshape", r.blendshape);
    row(inside_table, r.name, "multilayer", r.multilayer_inside);
    row(inside_table, r.name, "blendshape", r.blendshape_inside);
    write_image(folder / (r.name + ".png"), montage(r));
  }
  const ImageScores mean_multi = mean_of(results, true).value_or(ImageScores{});
  const ImageScores mean_blend = mean_of(results, false).value_or(ImageScores{});
  const std::optional<ImageScores> inside_multi = mean_of(results, true, true),
                                   inside_blend = mean_of(results, false, true);
  report["mean"] = {{"multilayer", scores_json(mean_multi)},
                    {"blendshape", scores_json(mean_blend)},
                    {"inside", inside_json(inside_multi, inside_blend)}};
  row(table, "**mean**", "multilayer", mean_multi);
  row(table, "**mean**", "blendshape", mean_blend);
  row(inside_table, "**mean**", "multilayer", inside_multi);
  row(inside_table, "**mean**", "blendshape", inside_blend);
  if (!inside_table.str().empty())
    table << "\nInside the face, away from the band along its border where the outside's source (the neutral, "
             "unless --outside dominant) shows through (the rim and the outside's feathering; \"inside\" in "
             "report.json):\n\n"
          << header << inside_table.str();
  write_file_atomically(folder / "report.json", report.dump(2) + "\n");
  write_file_atomically(folder / "report.md",
                        std::string(in_sample ? "# facesynth in-sample evaluation\n\nEach non-neutral prototype "
                                                "synthesised at its own points from a model of the whole set: ideally "
                                                "itself"
                                              : "# facesynth leave-one-out evaluation\n\nEach non-neutral prototype "
                                                "held out and synthesised at its own points from the others") +
                            " (see native/include/facesynth/evaluation.h for the figures' definitions).\n\n" +
                            table.str());
  write_image(folder / "figures.png", figures(results, mean_blend, mean_multi));
  write_file_atomically(folder / "report.html", html_report(results, mean_multi, mean_blend, in_sample));
}

}  // namespace facesynth

