// Internal to synthesis (synthesis.h, step 5): the finest layer's picks scaled by what the post-warp's
// resampling takes of the finest band where the warp reads each cell (post_warp_gain.h).
#pragma once

#include <facesynth/model.h>
#include <facesynth/post_warp_gain.h>
#include <facesynth/warp_map.h>

#include <vector>

#include "cell_weights.h"

namespace facesynth::detail {

// Per prototype (m of them), the terms of post-warp compensation, from a patch of the neutral's face.
std::vector<PostWarpGain> post_warp_gains(const Model& m);

// Each cell's picks of layer `finest` (G² cells) scaled by the gain of its prototype over the phases the
// post-warp `map` reads in that cell (its positions sampled every `stride` pixels along both axes; a cell
// read nowhere keeps gain 1). gains: post_warp_gains(m).
void compensate_post_warp(const Model& m, const BandedWarpMap& map, const std::vector<PostWarpGain>& gains, int stride,
                          CellWeights& finest);

}  // namespace facesynth::detail
