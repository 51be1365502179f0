// Internal to synthesis (synthesis.h, step 4b): the energy a blend of band-pass layers loses, given back per
// grid cell from the prototypes' cell covariances.
#pragma once

#include <facesynth/model.h>

#include <vector>

#include "cell_weights.h"

namespace facesynth::detail {

// The smoothed cell covariances of the prototypes' luminance in layer g: G² by m(m + 1)/2, [cell][packed pair
// i <= j], E_k[l_i l_j] averaged over each cell's pixels, then smoothed over the cell grid.
std::vector<float> cell_covariances(const Model& m, int g);

// Each cell's blend weights scaled by gain(k) = clamp(Sigma(k) / σ_blend(k), 1, limit), with σ_blend² =
// Σ_ab W_a W_b C_ab from `covariance` (cell_covariances of the layer, P prototypes) without touching a pixel.
void restore_energy(const std::vector<float>& covariance, size_t P, double limit, CellWeights& cells);

}  // namespace facesynth::detail
