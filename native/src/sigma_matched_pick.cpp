#include "sigma_matched_pick.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facesynth::detail {

// The stability rule of synthesis.h: candidates within `candidate_weight` of the largest weight, distances
// averaged over `selection_smoothing` cells, a softmin of `selection_softness`.
CellWeights cell_picks(const Model& m, const std::vector<float>& sigma, const Eigen::MatrixXd& w,
                       const OutsideMix& outside, int g, const SynthesisOptions& options) {
  const int G = m.grid, prototypes = int(m.prototypes.size()), per_layer = m.layout.orientations;
  const size_t P = static_cast<size_t>(prototypes);
  const size_t bands = sigma.size() / size_t(G * G) / P;
  // Pass 1, per face cell: the σ distance of every prototype over this layer's orientations (sub-bands
  // g*K .. g*K+K-1), relative to the expected σ: r_i(k) = Σ_f |Sigma_f - σ_i^f| / Σ_f Sigma_f.
  std::vector<double> relative(size_t(G * G) * P, 0.0);
  for (int k = 0; k < G * G; ++k) {
    const int region = m.segmentation.cell_labels.at<int>(k);
    if (region < 0) continue;
    double* r = relative.data() + size_t(k) * P;
    double expected_total = 1e-12;
    for (int o = 0; o < per_layer; ++o) {
      const float* s = sigma.data() + (size_t(k) * bands + size_t(g * per_layer + o)) * P;
      double expected = 0;
      for (int i = 0; i < prototypes; ++i) expected += w(region, i) * s[i];
      expected_total += expected;
      for (int i = 0; i < prototypes; ++i) r[i] += std::abs(expected - s[i]);
    }
    for (int i = 0; i < prototypes; ++i) r[i] /= expected_total;
  }
  // Pass 2: the distances averaged over the face cells within `selection_smoothing` cells, so neighbours
  // tend to pick the same prototype (fewer tile borders where different details meet), then the softmin.
  const int radius = std::max(0, options.selection_smoothing);
  CellWeights picks(size_t(G * G));
  std::vector<double> mix(P), distance(P);
  std::vector<Pick> chosen;
  for (int k = 0; k < G * G; ++k) {
    const int region = m.segmentation.cell_labels.at<int>(k);
    if (region < 0) {
      if (outside.share < 1) picks.add(m.neutral_index, float(1 - outside.share));
      if (outside.share > 0) picks.add(outside.dominant, float(outside.share));
      picks.close_cell();
      continue;
    }
    std::fill(distance.begin(), distance.end(), 0.0);
    int neighbours = 0;
    const int row = k / G, column = k % G;
    for (int y = std::max(0, row - radius); y <= std::min(G - 1, row + radius); ++y)
      for (int x = std::max(0, column - radius); x <= std::min(G - 1, column + radius); ++x) {
        if (m.segmentation.cell_labels.at<int>(y * G + x) < 0) continue;
        const double* r = relative.data() + size_t(y * G + x) * P;
        for (size_t i = 0; i < P; ++i) distance[i] += r[i];
        ++neighbours;
      }
    for (double& d : distance) d /= neighbours;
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
      // exp(-40) is far below the 1e-3 a pick needs: skip the call.
      const double exponent = (distance[size_t(i)] - closest) / options.selection_softness;
      mix[size_t(i)] = candidate(i) && exponent < 40 ? std::exp(-exponent) : 0.0;
      sum += mix[size_t(i)];
    }
    const double beta = dominance(largest, options);
    for (double& value : mix) value = value / sum * (1 - beta);
    mix[size_t(dominant)] += beta;
    chosen.clear();
    for (int i = 0; i < prototypes; ++i)
      if (mix[size_t(i)] > 1e-3) chosen.push_back({i, float(mix[size_t(i)])});
    float kept = 0;
    for (const Pick& p : chosen) kept += p.weight;
    for (const Pick& p : chosen) picks.add(p.prototype, p.weight / kept);
    picks.close_cell();
  }
  return picks;
}

}  // namespace facesynth::detail
