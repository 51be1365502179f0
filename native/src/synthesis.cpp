#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/synthesis.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Weight of the next cell at position u (cell units, centres at integers): flat over the middle half of a
// cell, a C1 ramp over the half around its border — short cross-fades, so two tiles' details are averaged
// (and lose contrast) over a quarter of the area only, yet no border shows.
double cell_ramp(double u, int cells) {
  if (u <= 0 || u >= cells - 1) return 0.0;
  return smoothstep((u - std::floor(u) - 0.25) / 0.5);
}

// One contribution to a cell: prototype index and weight.
struct Pick {
  int prototype;
  float weight;
};

}  // namespace

Synthesizer::Synthesizer(std::shared_ptr<const Model> model, double feather_cells) : model_(std::move(model)) {
  if (!model_) throw InvalidArgument("synthesizer: no model");
  if (!(feather_cells > 0)) throw InvalidArgument("synthesizer: feather_cells must be > 0");
  const Model& m = *model_;
  const int regions = m.segmentation.region_count;
  const cv::Mat labels = m.segmentation.pixel_labels();
  const double cell_pixels = double(std::max(m.image_size.width, m.image_size.height)) / m.grid;
  for (int g = 0; g < m.layout.layer_count(); ++g) {
    const cv::Size size = m.layout.layer_size(g);
    const double scale = double(size.width) / m.image_size.width;
    cv::Mat small;
    cv::resize(labels, small, size, 0, 0, cv::INTER_NEAREST);
    std::vector<cv::Mat> maps;
    cv::Mat total = cv::Mat::zeros(size, CV_32FC1);
    for (int r = 0; r <= regions; ++r) {
      const int label = r < regions ? r : -1;
      cv::Mat indicator;
      cv::compare(small, label, indicator, cv::CMP_EQ);
      indicator.convertTo(indicator, CV_32F, 1.0 / 255);
      cv::GaussianBlur(indicator, indicator, cv::Size(0, 0), feather_cells * cell_pixels * scale, 0, cv::BORDER_REPLICATE);
      total += indicator;
      maps.push_back(indicator);
    }
    for (cv::Mat& map : maps) map /= total;
    feather_.push_back(std::move(maps));
  }
}

Eigen::MatrixXd Synthesizer::weights(const Points& points, const SynthesisOptions& options) const {
  const Model& m = *model_;
  if (points.rows() != m.point_count())
    throw InvalidArgument("synthesis: " + std::to_string(points.rows()) + " points given, the model has " +
                          std::to_string(m.point_count()));
  check_finite(points, "synthesis points");
  const Points head_free = apply_similarity(fit_similarity(points, m.neutral_points), points);
  std::vector<Points> aligned;
  for (const ModelPrototype& p : m.prototypes) aligned.push_back(p.aligned_points);
  return region_weights(head_free, aligned, m.segmentation.region_points, options.weights);
}

void Synthesizer::synthesize(const Points& points, const SynthesisOptions& options, cv::Mat& out) const {
  const Model& m = *model_;
  const Eigen::MatrixXd w = weights(points, options);
  const int regions = m.segmentation.region_count, prototypes = int(m.prototypes.size());
  const int L = m.layout.layer_count(), C = m.channels, G = m.grid;
  const int neutral = m.neutral_index;

  // Per-cell picks for every high layer: σ match (softmin) blended with the dominant prototype.
  const int per_layer = m.layout.orientations;
  std::vector<std::vector<std::vector<Pick>>> picks(size_t(L - 1), std::vector<std::vector<Pick>>(size_t(G * G)));
  if (options.method == SynthesisMethod::multilayer) {
    for (int k = 0; k < G * G; ++k) {
      const int region = m.segmentation.cell_labels.at<int>(k);
      for (int g = 0; g + 1 < L; ++g) {
        std::vector<Pick>& chosen = picks[size_t(g)][size_t(k)];
        if (region < 0) {
          chosen.push_back({neutral, 1.0f});
          continue;
        }
        std::vector<double> mix(static_cast<size_t>(prototypes), 0.0);
        // The σ match over this layer's orientations (sub-bands g*K .. g*K+K-1; the lowpass has none).
        std::vector<double> distance(static_cast<size_t>(prototypes), 0.0);
        double expected_total = 1e-12;
        for (int o = 0; o < per_layer; ++o) {
          const int f = g * per_layer + o;
          double expected = 0;
          for (int i = 0; i < prototypes; ++i) expected += w(region, i) * m.prototypes[size_t(i)].sigma[size_t(f)].at<float>(k);
          expected_total += expected;
          for (int i = 0; i < prototypes; ++i)
            distance[size_t(i)] += std::abs(expected - m.prototypes[size_t(i)].sigma[size_t(f)].at<float>(k));
        }
        // Candidates: the prototypes that take part in the region's expression (weight at least
        // `candidate_weight` of the largest), so a tile never comes from an unrelated expression.
        Eigen::Index dominant;
        const double largest = w.row(region).maxCoeff(&dominant);
        const auto candidate = [&](int i) { return w(region, i) >= options.candidate_weight * largest; };
        double closest = std::numeric_limits<double>::infinity();
        for (int i = 0; i < prototypes; ++i)
          if (candidate(i)) closest = std::min(closest, distance[size_t(i)]);
        double sum = 0;
        for (int i = 0; i < prototypes; ++i) {
          mix[size_t(i)] = candidate(i) ? std::exp(-(distance[size_t(i)] - closest) / expected_total /
                                                   options.selection_softness)
                                        : 0.0;
          sum += mix[size_t(i)];
        }
        for (double& value : mix) value /= sum;
        const double beta = smoothstep((largest - (options.threshold - options.threshold_softness)) /
                                       std::max(2 * options.threshold_softness, 1e-9));
        for (double& value : mix) value *= 1 - beta;
        mix[size_t(dominant)] += beta;
        for (int i = 0; i < prototypes; ++i)
          if (mix[size_t(i)] > 1e-3) chosen.push_back({i, float(mix[size_t(i)])});
        float kept = 0;
        for (const Pick& p : chosen) kept += p.weight;
        for (Pick& p : chosen) p.weight /= kept;
      }
    }
  }

  // Sum of layers in the neutral geometry, per channel.
  std::vector<cv::Mat> planes(static_cast<size_t>(C));
  cv::Mat layer32, full;
  for (int c = 0; c < C; ++c) planes[size_t(c)] = cv::Mat::zeros(m.image_size, CV_32FC1);
  for (int g = 0; g < L; ++g) {
    const cv::Size size = m.layout.layer_size(g);
    const bool blend = g >= L - 1 - options.blended_levels || options.method == SynthesisMethod::blendshape;
    // Per-pixel prototype weights at this layer's resolution.
    std::vector<cv::Mat> weight_maps(static_cast<size_t>(prototypes));
    if (blend) {
      for (int i = 0; i < prototypes; ++i) {
        cv::Mat map = (i == neutral ? 1.0 : 0.0) * feather_[size_t(g)][size_t(regions)];
        for (int r = 0; r < regions; ++r)
          if (w(r, i) > 0) map += w(r, i) * feather_[size_t(g)][size_t(r)];
        weight_maps[size_t(i)] = map;
      }
    } else {
      // Bilinear cross-fade of the cell picks between cell centres.
      for (int i = 0; i < prototypes; ++i) weight_maps[size_t(i)] = cv::Mat::zeros(size, CV_32FC1);
      for (int y = 0; y < size.height; ++y) {
        const double v = (y + 0.5) * G / size.height - 0.5;
        const int r0 = std::clamp(int(std::floor(v)), 0, G - 1), r1 = std::clamp(r0 + 1, 0, G - 1);
        const double ty = cell_ramp(v, G);
        for (int x = 0; x < size.width; ++x) {
          const double u = (x + 0.5) * G / size.width - 0.5;
          const int c0 = std::clamp(int(std::floor(u)), 0, G - 1), c1 = std::clamp(c0 + 1, 0, G - 1);
          const double tx = cell_ramp(u, G);
          const int cells[4] = {r0 * G + c0, r0 * G + c1, r1 * G + c0, r1 * G + c1};
          const double corner[4] = {(1 - ty) * (1 - tx), (1 - ty) * tx, ty * (1 - tx), ty * tx};
          for (int q = 0; q < 4; ++q)
            for (const Pick& p : picks[size_t(g)][size_t(cells[q])])
              weight_maps[size_t(p.prototype)].at<float>(y, x) += float(corner[q] * p.weight);
        }
      }
    }
    // Prototypes that contribute anywhere to this layer (decided once, not per channel).
    std::vector<bool> used(static_cast<size_t>(prototypes));
    for (int i = 0; i < prototypes; ++i) {
      double largest = 0;
      cv::minMaxLoc(weight_maps[size_t(i)], nullptr, &largest);
      used[size_t(i)] = largest > 1e-6;
    }
    for (int c = 0; c < C; ++c) {
      cv::Mat sum = cv::Mat::zeros(size, CV_32FC1);
      for (int i = 0; i < prototypes; ++i) {
        if (!used[size_t(i)]) continue;
        m.prototypes[size_t(i)].layers[size_t(c * L + g)].convertTo(layer32, CV_32F);
        sum += weight_maps[size_t(i)].mul(layer32);
      }
      if (size == m.image_size) planes[size_t(c)] += sum;
      else upsample_layer(sum, m.layout, g, full), planes[size_t(c)] += full;
    }
  }
  cv::Mat neutral_frame;
  cv::merge(planes, neutral_frame);

  if (!options.post_warp) {
    neutral_frame.copyTo(out);
    return;
  }
  const AlignmentWarp warp = alignment_warp(m.neutral_points, points, m.image_size, m.options.alignment);
  cv::Mat warped;
  remap_image(neutral_frame, warp.map, warped);
  if (out.size() == warped.size() && out.type() == warped.type()) warped.copyTo(out);  // in place, no realloc
  else out = warped;
}

}  // namespace facesynth
