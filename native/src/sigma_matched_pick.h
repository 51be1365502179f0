// Internal to synthesis (synthesis.h, step 4): the high bands' tiles per grid cell, picked by matching
// standard deviations (eqs. 11-12), or taken from the dominant prototype past the threshold (§4.5).
#pragma once

#include <facesynth/model.h>
#include <facesynth/synthesis_options.h>

#include <Eigen/Core>
#include <vector>

#include "cell_weights.h"
#include "weights_shaping.h"

namespace facesynth::detail {

// Per grid cell of a high layer g (0 .. L-2), the tiles to take: a softmin over the σ distance of the
// candidates, blended with the dominant prototype. sigma: G² by (sub-bands - 1) by m, contiguous per cell
// (σ(P_i^f, k)); w: R by m region weights; outside: the face's outside and rim (outside_mix).
CellWeights cell_picks(const Model& m, const std::vector<float>& sigma, const Eigen::MatrixXd& w,
                       const OutsideMix& outside, int g, const SynthesisOptions& options);

}  // namespace facesynth::detail
