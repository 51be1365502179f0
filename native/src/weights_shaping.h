// Internal to synthesis (synthesis.h, steps 2-3): the region weights' soft threshold, the outside's source, and
// the feathered region weights per grid cell that blend the lowest band (eq. 9).
#pragma once

#include <facesynth/model.h>
#include <facesynth/synthesis_options.h>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "cell_weights.h"

namespace facesynth::detail {

// Soft threshold (synthesis.h, step 2): max(0, v - floor) renormalised to sum to one, the floor capped at
// half the largest value so that one always survives; continuous in the values, unlike a hard cut.
// values: 1 by m, non-negative, summing to one (in place).
void soft_threshold(Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> values, double floor);

// The maximum-effect switch (§4.5) for a region whose largest weight is `largest`: 0 below threshold -
// softness, 1 above threshold + softness, C1 between.
double dominance(double largest, const SynthesisOptions& options);

// Step 3's outside of the face and its rim (SynthesisOptions::outside): the neutral's, or a share of the
// prototype that dominates the whole face with the neutral's for the rest.
struct OutsideMix {
  int dominant;  // the prototype whose region weights' mean is largest
  double share;  // its share of the outside, [0, 1]; 0 with OutsideSource::neutral
};
// w: R by m region weights (soft-thresholded).
OutsideMix outside_mix(const Model& m, const Eigen::MatrixXd& w, const SynthesisOptions& options);

// The feathered region weights per cell, W_i(k) = Σ_R f_R(k) w_i^R plus the outside's source outside the face.
// cell_feather: R + 1 maps, G by G CV_32F (the feathered region maps, the last outside the face); w: R by m.
CellWeights blend_weights(const Model& m, const std::vector<cv::Mat>& cell_feather, const Eigen::MatrixXd& w,
                          const OutsideMix& outside);

}  // namespace facesynth::detail
