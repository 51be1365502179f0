// Resampling through a warp map with Lanczos-4 (the feature-based warp's second half, warp.h). Why Lanczos-4,
// and why this boundary policy: docs/design-notes.md, "Resampling".
#pragma once

#include <facesynth/warp_map.h>

#include <opencv2/core.hpp>
#include <vector>

namespace facesynth {

// Resamples `source` through `map` into `target` with Lanczos-4 (8 by 8 taps, the kernel tabulated at 1024
// sub-pixel phases; rows in parallel; the AVX2 build bit-identical to the portable one).
//   source: H' by W' by C, CV_32F (C >= 1)
//   map: H by W, CV_32FC2 source positions (warp_map)
//   target (out): H by W by C, CV_32F; must not alias source; written in place when of that size and type.
// Taps beyond the source's edge mirror it; a position outside the source reads its nearest edge line, ever
// smoother with the distance. Errors: InvalidArgument. Cost: 64 multiply-adds per pixel and channel.
void remap_image(const cv::Mat& source, const cv::Mat& map, cv::Mat& target);

// What remap_image does to a frequency: |Σ_k w_k(t) e^{-2πi f (k - 3 - t)}|², the energy response of its
// Lanczos-4 taps w_k at sub-pixel phase `phase` (t in [0, 1], the tabulated phase nearest it) along one axis
// at `frequency` (cycles per pixel, |f| <= 0.5). 1 at phase 0 (the samples themselves); at phase 0.5 it
// falls to 0.6 at 0.45 cycles per pixel and 0 at 0.5. A 2-D position's is the product of its axes'.
double lanczos_energy_response(double phase, double frequency);

// remap_image from `source` upsampled 2x first by a long half-sample interpolator (a 64-tap Kaiser-windowed
// sinc, flat within 0.4 % up to 0.45 cycles per pixel): at 2x Lanczos-4 is flat over the original band, where
// on the image itself it keeps 0.89-0.96 of a face's finest band (finest_band_path, issue 28: its
// phase-averaged energy response falls to 0.6 at 0.45 cycles per pixel). For one-off resamplings that carry
// detail on (alignment), not per frame: 4x the pixels, plus 192 multiply-adds per source pixel and plane.
// Positions at whole pixels read the source's samples (the upsampling keeps them), so an identity map copies
// the source. Same arguments, boundary policy and errors as remap_image.
void remap_image_band_limited(const cv::Mat& source, const cv::Mat& map, cv::Mat& target);

// The edge lines remap's boundary policy extends past a source: for each of C planes its top and bottom
// rows (W values) and left and right columns (H values), lines[4 c + k] with k = top, bottom, left, right.
struct FrameEdges {
  cv::Size size;
  std::vector<std::vector<float>> lines;
};
// The edges of `planes` (C >= 1, each H by W CV_32FC1; InvalidArgument otherwise).
FrameEdges frame_edges(const std::vector<cv::Mat>& planes);
// a + share (b - a), line by line (a and b of one size and plane count).
FrameEdges mix_frame_edges(const FrameEdges& a, const FrameEdges& b, double share);

// The post-warp's resampling: C planes and, in the same pass over a banded map, half-size planes (4:2:0
// chroma, colour.h), each band's map rows made just before they are used, in cache.
//   planes: C (1 to 4) source planes, each H' by W' CV_32FC1, of one size and layout
//   half_planes: 0 or more planes of chroma_size(H' by W'), CV_32FC1, resampled at the mean of each 2 by 2
//     block of the map's positions (one row or column at an odd edge), in their own coordinates
//     (position / 2 - 0.25)
//   map: the map (H by W) to resample through
//   edges, half_edges: the edge lines positions outside the source extend (frame_edges of the planes and
//     of the half planes for the planes' own; synthesis gives the neutral's where a dominant prototype's
//     edge is hair, synthesis.h); inside the source, and within the 4 px past it where the fill fades in,
//     they change nothing. half_edges is unused (may be empty) without half planes.
//   target (out): H by W by C, CV_32F; half_targets (out): one chroma_size(H by W) CV_32FC1 per half plane
//     (all written in place when of that shape).
// The same pixels as remap_image through map.all_rows() (and for the half planes through the 2 by 2 means).
// Errors: InvalidArgument for mismatched planes, edges or aliasing.
void remap_planes(const std::vector<cv::Mat>& planes, const std::vector<cv::Mat>& half_planes, const BandedWarpMap& map,
                  const FrameEdges& edges, const FrameEdges& half_edges, cv::Mat& target,
                  std::vector<cv::Mat>& half_targets);

}  // namespace facesynth
