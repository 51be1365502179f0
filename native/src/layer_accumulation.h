// Internal to synthesis (synthesis.h, step 5): every layer summed with its per-cell weights (interpolated
// between cell centres) and the pyramid collapsed; colour's chroma blended beside.
#pragma once

#include <facesynth/model.h>
#include <facesynth/steerable_pyramid.h>

#include <opencv2/core.hpp>
#include <vector>

#include "cell_weights.h"

namespace facesynth::detail {

// Scratch buffers one thread reuses from call to call (a model's sizes rarely change between calls).
struct Workspace {
  std::vector<std::vector<cv::Mat>> planes;  // [size index][channel]
  std::vector<TwiceUpsampler> upsamplers;  // [channel]
  std::vector<cv::Mat> direct;             // [channel]: partial sums FFT-upsampled straight to full size
  cv::Mat upsampled;
  std::vector<cv::Mat> chroma, warped_chroma;  // colour: the blended {U, V} at half size, before and after the warp
  cv::Mat warped_luma;
};

// Every layer summed with its weights and the pyramid collapsed, into work.planes.back() (C full-size planes).
// sizes: the distinct layer sizes, smallest first; size_index: each layer's.
void collapse_layers(const Model& m, const std::vector<cv::Size>& sizes, const std::vector<int>& size_index,
                     const std::vector<const CellWeights*>& cell_weights, const std::vector<bool>& tiles,
                     Workspace& work);

// Colour: the chroma at half size, blended with the lowpass's weights (both methods: colour carries no detail).
// chroma: out, 2 planes of chroma_size(m.image_size) CV_32F.
void blend_chroma(const Model& m, const CellWeights& blended, std::vector<cv::Mat>& chroma);

}  // namespace facesynth::detail
