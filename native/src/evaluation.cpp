#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/evaluation.h>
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

cv::Mat blurred(const cv::Mat& image, double sigma) {
  if (sigma <= 0) return image.clone();
  cv::Mat out;
  cv::GaussianBlur(image, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  return out;
}

double masked_mean(const cv::Mat& values, const cv::Mat& mask) { return cv::mean(values, mask)[0]; }

double ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, double data_range) {
  const double c1 = std::pow(0.01 * data_range, 2), c2 = std::pow(0.03 * data_range, 2);
  const cv::Mat mu_a = blurred(a, 1.5), mu_b = blurred(b, 1.5);
  const cv::Mat var_a = blurred(a.mul(a), 1.5) - mu_a.mul(mu_a);
  const cv::Mat var_b = blurred(b.mul(b), 1.5) - mu_b.mul(mu_b);
  const cv::Mat cov = blurred(a.mul(b), 1.5) - mu_a.mul(mu_b);
  cv::Mat numerator = (2 * mu_a.mul(mu_b) + c1).mul(2 * cov + c2);
  cv::Mat denominator = (mu_a.mul(mu_a) + mu_b.mul(mu_b) + c1).mul(var_a + var_b + c2);
  cv::Mat map;
  cv::divide(numerator, denominator, map);
  return masked_mean(map, mask);
}

double detail_energy(const cv::Mat& gray, const cv::Mat& mask) {
  const cv::Mat band = blurred(gray, 0.5) - blurred(gray, 2.0);
  return masked_mean(band.mul(band), mask);
}

}  // namespace

ImageScores score_image(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask, double data_range,
                        const cv::Mat& finest_mask) {
  if (image.size() != truth.size() || image.type() != truth.type() || mask.size() != image.size())
    throw InvalidArgument("score_image: image, truth and mask must have one size and type");
  if (cv::countNonZero(mask) == 0) throw InvalidArgument("score_image: empty mask");
  if (!(data_range > 0)) throw InvalidArgument("score_image: data_range must be > 0");
  if (!finest_mask.empty() && (finest_mask.size() != mask.size() || finest_mask.type() != CV_8UC1))
    throw InvalidArgument("score_image: the finest-band mask must be CV_8U of the image's size");
  const cv::Mat a = luminance(image), b = luminance(truth);
  ImageScores s;
  s.ssim = ssim(a, b, mask, data_range);
  s.blurred_ssim = ssim(blurred(a, 1.5), blurred(b, 1.5), mask, data_range);
  cv::Mat difference = a - b;
  s.psnr = 10 * std::log10(data_range * data_range / std::max(masked_mean(difference.mul(difference), mask), 1e-12));
  const double truth_energy = std::max(detail_energy(b, mask), 1e-20), energy = detail_energy(a, mask);
  s.detail_ratio = energy / truth_energy;
  if (s.detail_ratio < 1) {
    double low = 0, high = 8;  // bisection: energy of the blurred truth falls monotonically with σ
    for (int i = 0; i < 30; ++i) {
      const double mid = 0.5 * (low + high);
      (detail_energy(blurred(b, mid), mask) > energy ? low : high) = mid;
    }
    s.equivalent_blur = 0.5 * (low + high);
  }
  cv::Mat finest;  // a new buffer: `mask` is the caller's, read only
  if (!finest_mask.empty()) cv::bitwise_and(mask, finest_mask, finest);
  if (finest.empty() || cv::countNonZero(finest) == 0) finest = mask;
  const auto finest_energy = [&](const cv::Mat& gray) {
    const cv::Mat band = gray - blurred(gray, 1.0);
    return masked_mean(band.mul(band), finest);
  };
  s.finest_band_ratio = finest_energy(a) / std::max(finest_energy(b), 1e-20);
  return s;
}

namespace {

// `held` synthesised at its own points by both methods and scored against itself.
HeldOutResult score_prototype(const Prototype& held, const Prototype& neutral, const Synthesizer& synthesizer,
                              const EvaluationOptions& options) {
  HeldOutResult result;
  result.name = held.name;
  // The output has the neutral's size. A held-out photo of another size is compared in that frame at its own
  // pixel coordinates (cropped or padded, the padding left out of the mask) when its points lie in it: resized
  // to the frame instead, its face was squeezed (stock-emotions-a: 1024 wide onto the neutral's 954), its
  // points no longer its own — so not even in sample did it come back — and its finest band was blurred by the
  // resize (in-sample finest-band ratio 1.15 where the synthesis had in fact lost 10 %). Points outside the
  // frame leave the resize as the only comparison.
  const cv::Size frame = neutral.image.size();
  const bool own_coordinates = (held.points.col(0).array() >= 0).all() && (held.points.col(1).array() >= 0).all() &&
                               (held.points.col(0).array() < frame.width).all() &&
                               (held.points.col(1).array() < frame.height).all();
  cv::Mat valid(frame, CV_8U, cv::Scalar(255));
  if (held.image.size() == frame) {
    held.image.copyTo(result.truth);
  } else if (own_coordinates) {
    const cv::Rect shared = cv::Rect(cv::Point(0, 0), held.image.size()) & cv::Rect(cv::Point(0, 0), frame);
    cv::copyMakeBorder(held.image(shared), result.truth, 0, frame.height - shared.height, 0,
                       frame.width - shared.width, cv::BORDER_REPLICATE);
    valid.setTo(0);
    valid(shared).setTo(255);
  } else {
    cv::resize(held.image, result.truth, frame, 0, 0, cv::INTER_AREA);
  }
  const Points scaled = own_coordinates ? held.points
                                        : Points(held.points.array().rowwise() *
                                                 Eigen::Array<double, 1, 2>(double(frame.width) / held.image.cols,
                                                                            double(frame.height) / held.image.rows));
  result.mask = face_mask(scaled, frame);
  result.mask &= valid;
  // The truth's colours through the tone curves alignment gives this photo (align_to_neutral's, fitted on it
  // in the neutral geometry; on its face, as alignment applies them), so that a model reproducing it exactly
  // scores 1 (a curve fitted on the photo in its own geometry, over its own skin, is another curve: in-sample
  // detail ratios moved by up to 0.03 with it); with equalisation off they are identities. Float maps
  // (displacements) are measurements, kept as they are by the analysis too, and scored on their own scale:
  // SSIM's constants and PSNR's peak take the truth's range inside the face, not 1.
  const bool measurements = result.measurements = held.source_depth == CV_32F;
  double data_range = 1.0;
  if (measurements) {
    double low = 0, high = 0;
    cv::minMaxLoc(luminance(result.truth), &low, &high, nullptr, nullptr, result.mask);
    data_range = std::max(high - low, 1e-12);
  } else if (options.analysis.alignment.equalize_colours) {
    apply_tone_curves_on_face(
        align_to_neutral(held.image, held.points, neutral.image, neutral.points, options.analysis.alignment)
            .tone_curves,
        scaled, result.truth);
  }
  SynthesisOptions multilayer = options.synthesis, blendshape = options.synthesis;
  multilayer.method = SynthesisMethod::multilayer;
  blendshape.method = SynthesisMethod::blendshape;
  synthesizer.synthesize(scaled, multilayer, result.multilayer_image);
  synthesizer.synthesize(scaled, blendshape, result.blendshape_image);
  const cv::Mat finest = finest_band_mask(scaled, frame);
  result.multilayer = score_image(result.multilayer_image, result.truth, result.mask, data_range, finest);
  result.blendshape = score_image(result.blendshape_image, result.truth, result.mask, data_range, finest);
  const int band = synthesizer.neutral_band_pixels(options.synthesis);
  if (band > 0)
    cv::erode(result.mask, result.inside_mask,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * band + 1, 2 * band + 1)));
  else result.inside_mask = result.mask;  // read only from here on
  if (cv::countNonZero(result.inside_mask) > 0) {
    result.multilayer_inside =
        score_image(result.multilayer_image, result.truth, result.inside_mask, data_range, finest);
    result.blendshape_inside =
        score_image(result.blendshape_image, result.truth, result.inside_mask, data_range, finest);
  }
  return result;
}

}  // namespace

ImageScores mean_scores(const std::vector<ImageScores>& scores) {
  ImageScores mean;
  for (const ImageScores& s : scores) {
    mean.ssim += s.ssim, mean.blurred_ssim += s.blurred_ssim, mean.psnr += s.psnr;
    mean.detail_ratio += s.detail_ratio, mean.equivalent_blur += s.equivalent_blur;
    mean.finest_band_ratio += s.finest_band_ratio;
  }
  const double n = std::max<double>(scores.size(), 1);
  mean.ssim /= n, mean.blurred_ssim /= n, mean.psnr /= n, mean.detail_ratio /= n, mean.equivalent_blur /= n,
      mean.finest_band_ratio /= n;
  return mean;
}

namespace {

void require_three(const PrototypeSet& set, const char* what) {
  if (set.prototypes.size() < 3)
    throw InvalidArgument(std::string("evaluation: ") + what + " needs at least 3 prototypes, got " +
                          std::to_string(set.prototypes.size()));
}

}  // namespace

std::vector<HeldOutResult> evaluate_leave_one_out(const PrototypeSet& set, const EvaluationOptions& options,
                                                  const ProgressCallback& progress) {
  require_three(set, "leave-one-out");
  std::vector<HeldOutResult> results;
  const size_t folds = set.prototypes.size() - 1;
  for (size_t t = 0, fold = 0; t < set.prototypes.size(); ++t) {
    if (t == set.neutral_index) continue;
    const Prototype& held = set.prototypes[t];
    if (progress) progress(double(fold) / double(folds), "leave out " + held.name);
    PrototypeSet rest = set;
    rest.prototypes.erase(rest.prototypes.begin() + long(t));
    if (rest.neutral_index > t) --rest.neutral_index;
    const auto model = std::make_shared<const Model>(analyze(rest, options.analysis));
    const Synthesizer synthesizer(model);
    results.push_back(score_prototype(held, set.neutral(), synthesizer, options));
    ++fold;
  }
  if (progress) progress(1.0, "done");
  return results;
}

std::vector<HeldOutResult> evaluate_in_sample(const PrototypeSet& set, const EvaluationOptions& options,
                                              const ProgressCallback& progress) {
  require_three(set, "the in-sample evaluation");
  if (progress) progress(0.0, "analyse the whole set");
  const auto model = std::make_shared<const Model>(analyze(set, options.analysis));
  const Synthesizer synthesizer(model);
  std::vector<HeldOutResult> results;
  for (size_t t = 0; t < set.prototypes.size(); ++t) {
    if (t == set.neutral_index) continue;
    if (progress)
      progress(0.5 + 0.5 * double(results.size()) / double(set.prototypes.size() - 1),
               "synthesise " + set.prototypes[t].name);
    results.push_back(score_prototype(set.prototypes[t], set.neutral(), synthesizer, options));
  }
  if (progress) progress(1.0, "done");
  return results;
}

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
