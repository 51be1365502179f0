#include "weights_shaping.h"

#include <algorithm>

namespace facesynth::detail {
namespace {

// Soft threshold of the blend weights per cell (blend_weights).
constexpr double kCellWeightFloor = 0.01;

}  // namespace

void soft_threshold(Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> values, double floor) {
  const double capped = std::min(floor, 0.5 * values.maxCoeff());
  const Eigen::RowVectorXd kept = (values.array() - capped).max(0.0);
  values = kept / kept.sum();
}

double dominance(double largest, const SynthesisOptions& options) {
  return smoothstep((largest - (options.threshold - options.threshold_softness)) /
                    std::max(2 * options.threshold_softness, 1e-9));
}

// Step 3's outside of the face and its rim (SynthesisOptions::outside): the neutral's, or a share of the
// prototype that dominates the whole face (its region weights' mean past the threshold, through the
// maximum-effect switch) with the neutral's for the rest. Why the neutral's by default: after alignment the
// prototypes' silhouettes lie apart, and on the way to a dominant prototype (its share 0 -> 1 while its mean
// weight crosses 0.60-0.70) the two dissolve into each other — franck's laugh, reached from the neutral,
// shows a see-through second head of hair and ear for a tenth of the way. At its own points the share is 1,
// and the prototype comes back whole (in-sample face SSIM 0.976-0.997 on the five sets, 0.86-0.95 with the
// neutral's rim).
OutsideMix outside_mix(const Model& m, const Eigen::MatrixXd& w, const SynthesisOptions& options) {
  if (options.outside == OutsideSource::neutral) return {m.neutral_index, 0.0};
  Eigen::Index dominant;
  const double largest = w.colwise().mean().maxCoeff(&dominant);
  return {int(dominant), dominant == m.neutral_index ? 0.0 : dominance(largest, options)};
}

// (f: the feathered region maps, Synthesizer's feathering), soft-thresholded at kCellWeightFloor.
CellWeights blend_weights(const Model& m, const std::vector<cv::Mat>& cell_feather, const Eigen::MatrixXd& w,
                          const OutsideMix& outside) {
  const int G = m.grid, regions = m.segmentation.region_count;
  const size_t P = m.prototypes.size();
  CellWeights cells(size_t(G * G));
  std::vector<double> mix(P);
  for (int k = 0; k < G * G; ++k) {
    std::fill(mix.begin(), mix.end(), 0.0);
    const double outside_feather = cell_feather[size_t(regions)].at<float>(k);
    mix[size_t(m.neutral_index)] = (1 - outside.share) * outside_feather;
    mix[size_t(outside.dominant)] += outside.share * outside_feather;
    for (int r = 0; r < regions; ++r) {
      const double f = cell_feather[size_t(r)].at<float>(k);
      if (f > 0)
        for (size_t i = 0; i < P; ++i) mix[i] += f * w(r, Eigen::Index(i));
    }
    // Soft-thresholded like the region weights: the feathering mixes the prototypes of neighbouring
    // regions, and a weight of a percent costs a pass and adds nothing visible.
    soft_threshold(Eigen::Map<Eigen::RowVectorXd>(mix.data(), Eigen::Index(P)), kCellWeightFloor);
    for (size_t i = 0; i < P; ++i)
      if (mix[i] > 0) cells.add(int(i), float(mix[i]));
    cells.close_cell();
  }
  return cells;
}

}  // namespace facesynth::detail
