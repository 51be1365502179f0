#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/model.h>
#include <facesynth/neutral_choice.h>

#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

// A set whose expressions move no feature point this far (pixels, head motion removed) has no motion at all.
constexpr double kMinimumExpressionMotion = 0.5;

cv::Mat as_half(const cv::Mat& plane) {
  cv::Mat half;
  plane.convertTo(half, CV_16F);
  return half;
}

void report(const ProgressCallback& progress, double fraction, const std::string& stage) {
  if (progress) progress(fraction, stage);
}

}  // namespace

cv::Mat cell_deviation(const std::vector<cv::Mat>& bands, int grid) {
  if (bands.empty()) throw InvalidArgument("cell_deviation: no bands");
  const cv::Mat& first = bands.front();
  cv::Mat sigma(grid, grid, CV_32FC1);
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const int y0 = r * first.rows / grid, y1 = std::max(y0 + 1, (r + 1) * first.rows / grid);
      const int x0 = c * first.cols / grid, x1 = std::max(x0 + 1, (c + 1) * first.cols / grid);
      const cv::Range rows(y0, std::min(y1, first.rows)), columns(x0, std::min(x1, first.cols));
      double variance = 0, only = 0;
      for (const cv::Mat& band : bands) {
        cv::Scalar mean, deviation;
        cv::meanStdDev(band(rows, columns), mean, deviation);
        variance += deviation[0] * deviation[0], only = deviation[0];
      }
      sigma.at<float>(r, c) = float(bands.size() == 1 ? only : std::sqrt(variance));  // one band: its σ as is
    }
  return sigma;
}

std::vector<std::string> Model::shown_point_names() const {
  if (!point_names.empty()) return point_names;
  if (point_count() == kDlibPointCount) return dlib68_point_names();
  std::vector<std::string> names;
  for (int i = 0; i < point_count(); ++i) names.push_back("point_" + std::to_string(i));
  return names;
}

std::string Model::description() const {
  if (kind == ModelKind::uv_map) return channels == 3 ? "vector map" : "single-channel map";
  if (channels == 3) return "colour photo";
  return source_depth == CV_32F ? "single-channel map" : "grey photo";
}

long long Model::resident_bytes() const {
  long long bytes = static_cast<long long>(neutral_image.total() * neutral_image.elemSize() + face_mask.total() +
                                           segmentation.cell_labels.total() * 4);
  for (const ModelPrototype& p : prototypes) {
    for (const cv::Mat& layer : p.layers) bytes += static_cast<long long>(layer.total() * layer.elemSize());
    for (const cv::Mat& plane : p.chroma) bytes += static_cast<long long>(plane.total() * plane.elemSize());
    for (const cv::Mat& s : p.sigma) bytes += static_cast<long long>(s.total() * s.elemSize());
  }
  return bytes;
}

cv::Mat Model::reassemble(int prototype, int channel) const {
  if (prototype < 0 || prototype >= static_cast<int>(prototypes.size()) || channel < 0 || channel >= channels)
    throw InvalidArgument("reassemble: prototype or channel out of range");
  const ModelPrototype& p = prototypes[size_t(prototype)];
  cv::Mat sum = cv::Mat::zeros(image_size, CV_32FC1), layer, full;
  const int planes = layer_planes(), plane = planes == 1 ? 0 : channel;
  for (int g = 0; g < layout.layer_count(); ++g) {
    p.layers[size_t(g * planes + plane)].convertTo(layer, CV_32F);
    if (layer.size() == image_size) sum += layer;
    else upsample_layer(layer, layout, g, full), sum += full;
  }
  if (channels == 1 || planes > 1) return sum;
  std::vector<cv::Mat> chroma(2);
  for (int k = 0; k < 2; ++k) p.chroma[size_t(k)].convertTo(chroma[size_t(k)], CV_32F);
  cv::Mat rgb;
  merge_luma_chroma(sum, chroma, rgb);
  cv::extractChannel(rgb, full, channel);
  return full;
}

namespace {

// Prototypes that do not move leave eq. (1)'s motion correlation undefined: refused up front (the mirror
// images alone would still "move" wherever the face is not perfectly symmetric).
void check_the_set_moves(const PrototypeSet& set) {
  if (set.prototypes.size() < 2)
    throw InvalidArgument("analysis: a prototype set needs at least 2 prototypes, got " +
                          std::to_string(set.prototypes.size()));
  const Prototype& neutral = set.neutral();
  double largest_motion = 0;
  for (const Prototype& prototype : set.prototypes) {
    const Points moved = apply_similarity(fit_similarity(prototype.points, neutral.points), prototype.points);
    largest_motion = std::max(largest_motion, (moved - neutral.points).rowwise().norm().maxCoeff());
  }
  if (largest_motion < kMinimumExpressionMotion)
    throw InvalidArgument((set.folder.empty() ? std::string("analysis") : set.folder.string()) +
                          ": no face cell moves across the prototypes: their feature points differ from the "
                          "neutral's by at most " + std::to_string(largest_motion) + " px once head motion is "
                          "removed (are they all identical?)");
}

}  // namespace

std::string Model::neutral_reason() const {
  std::vector<Points> faces;
  std::vector<std::string> names;
  for (const ModelPrototype& prototype : prototypes) faces.push_back(prototype.points), names.push_back(prototype.name);
  return facesynth::neutral_reason(faces, names, static_cast<std::size_t>(neutral_index));
}

const OptionTable<AnalysisOptions>& analysis_option_fields() {
  using O = AnalysisOptions;
  static const OptionTable<AnalysisOptions> table{"analysis", {
      {"grid", "Grid", "Segmentation grid: cells per side of the motion-correlation graph", OptionType::integer, 2,
       1024, {}, "", [](const O& o) { return double(o.segmentation.grid); },
       [](O& o, double v) { o.segmentation.grid = int(v); }},
      {"regions", "Regions", "Region count", OptionType::integer, 0, 100,
       {{"auto", "Automatic", "chosen by normalized cuts' criterion (eq. 5)"}}, "",
       [](const O& o) { return double(o.segmentation.regions.value_or(0)); },
       [](O& o, double v) { o.segmentation.regions = v == 0 ? std::nullopt : std::optional<int>(int(v)); }},
      {"levels", "Levels", "Steerable pyramid levels", OptionType::integer, 1, 16, {}, "",
       [](const O& o) { return double(o.levels); }, [](O& o, double v) { o.levels = int(v); }},
      {"orientations", "Orientations", "Steerable pyramid orientations per level", OptionType::integer, 1, 16, {}, "",
       [](const O& o) { return double(o.orientations); }, [](O& o, double v) { o.orientations = int(v); }},
  }};
  return table;
}

Model analyze(const PrototypeSet& set, const AnalysisOptions& options, const ProgressCallback& progress) {
  check_options(analysis_option_fields(), options);
  check_the_set_moves(set);
  report(progress, 0.0, "neutral " + set.neutral_reason);
  const Prototype& neutral = set.neutral();
  Model model;
  model.image_size = neutral.image.size();
  model.channels = neutral.image.channels();
  model.source_depth = neutral.source_depth;
  model.layout = PyramidLayout{model.image_size, options.levels, options.orientations};
  model.layout.validate();
  model.grid = options.segmentation.grid;
  model.options = options;
  model.neutral_points = neutral.points;
  model.symmetric_pairs = set.metadata.symmetric_pairs;
  model.point_names = set.metadata.point_names;
  model.neutral_index = static_cast<int>(set.neutral_index);
  neutral.image.convertTo(model.neutral_image, CV_16F);
  model.face_mask = face_mask(neutral.points, model.image_size);
  const cv::Mat cells = face_cells(model.face_mask, model.grid);

  const size_t m = set.prototypes.size();
  const int F = model.layout.subband_count();
  std::vector<cv::Mat> cell_motions;
  for (size_t i = 0; i < m; ++i) {
    const std::string which = set.prototypes[i].name + " (" + std::to_string(i + 1) + "/" + std::to_string(m) + ")";
    report(progress, 0.9 * double(i) / double(m), "align " + which);
    const Prototype& source = set.prototypes[i];
    model.prototype_bytes += static_cast<long long>(source.image.total()) * source.image.channels();
    ModelPrototype prototype;
    prototype.name = source.name;
    prototype.points = source.points;
    cv::Mat aligned_image;
    if (i == set.neutral_index) {
      aligned_image = source.image;  // aligned to itself: no resampling, no tone curve
      prototype.aligned_points = source.points;
      prototype.head_pose << 1, 0, 0, 0, 1, 0;
    } else {
      // Float prototypes (displacement maps) carry measurements, not exposure: their values are kept.
      AlignmentOptions alignment = options.alignment;
      alignment.equalize_colours = alignment.equalize_colours && source.source_depth != CV_32F;
      const AlignedPrototype aligned = align_to_neutral(source.image, source.points, neutral.image, neutral.points, alignment);
      aligned_image = aligned.image;
      prototype.aligned_points = aligned.points;
      prototype.head_pose = aligned.head_pose;
      cell_motions.push_back(cell_motion(aligned.motion, model.grid));
      if (options.mirror_for_segmentation && !set.metadata.symmetric_pairs.empty()) {
        const Points mirrored = mirror_points(source.points, source.image.cols, set.metadata.symmetric_pairs);
        cell_motions.push_back(cell_motion(
            motion_field(alignment_warp(mirrored, neutral.points, model.image_size, options.alignment)), model.grid));
      }
    }
    report(progress, 0.9 * (double(i) + 0.5) / double(m), "decompose " + which);
    // Colour photos: the layers decompose the luminance, the chroma is kept at half size (colour.h).
    cv::Mat luma;
    std::vector<cv::Mat> chroma, layers;
    if (model.channels == 3) split_luma_chroma(aligned_image, luma, chroma);
    else luma = aligned_image;
    level_contributions(luma, model.layout, layers);
    for (const cv::Mat& layer : layers) prototype.layers.push_back(as_half(layer));
    for (const cv::Mat& plane : chroma) prototype.chroma.push_back(as_half(plane));
    const SteerablePyramid pyramid(luma, model.layout.levels, model.layout.orientations);
    for (int f = 0; f + 1 < F; ++f) prototype.sigma.push_back(cell_deviation({pyramid.subband(f)}, model.grid));
    model.prototypes.push_back(std::move(prototype));
  }
  report(progress, 0.9, "segment");
  model.segmentation = segment_face(cell_motions, cells, neutral.points, model.image_size, options.segmentation);
  report(progress, 1.0, "done");
  return model;
}

}  // namespace facesynth
