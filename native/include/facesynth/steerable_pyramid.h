// Steerable pyramid (paper §4.1): an exact-reconstruction, self-inverting frequency-domain construction as in
// Simoncelli & Freeman (1995) and pyrtools' SteerablePyramidFreq, with the paper's extra split of the
// high-pass residual into orientation sub-bands.
//
// Frequency masks (r: radial frequency, 1 at 0.5 cycles/pixel, isotropic in cycles per pixel for any aspect;
// ρ = log2 r; θ = atan2(f_y, f_x), from +x towards +y with image rows pointing down):
//   H0(ρ) = sin(π/2 (ρ + 1)), L0(ρ) = cos(π/2 (ρ + 1))          on -1 <= ρ <= 0 (0 / 1 outside)
//   level j: B_j(ρ) = sin(π/2 (ρ + j + 2)), L_j(ρ) = cos(π/2 (ρ + j + 2))   on -j-2 <= ρ <= -j-1
//   orientation k of K:  A_k(θ) = α cos^n(θ - kπ/K),  n = K - 1,  α² = 2^{2n} (n!)² / (K (2n)!)
// so that Σ_k A_k² = 1 and H0² + L0² = B_j² + L_j² = 1: the masks form a tight frame and the same masks,
// conjugated, collapse the pyramid exactly.
//   highpass_band(k) = F⁻¹[ (-i)^n A_k H0 F(x) ]           (the paper's split of H0; full size)
//   band(j, k)       = F⁻¹[ (-i)^n A_k B_j L_{j-1}…L0 F(x) ] (level j size)
//   lowpass          = F⁻¹[ L_{levels-1} … L0 F(x) ]         (size after `levels` halvings)
// Each level halves the size by cropping the spectrum: a side of n samples becomes (n + 1) / 2 (integer
// division), as in pyrtools, so odd and non-power-of-two sizes work. Bands are in image units (a constant
// image gives lowpass = that constant, bands = 0), so standard deviations are comparable across levels.
// Orientation k responds to frequencies at angle kπ/K: orientation 0 to vertical structures (x-frequency).
//
// Boundary policy: the DFT makes the image periodic, exactly as pyrtools' frequency pyramid: content near
// one edge can leak into the bands at the opposite edge. Callers that need another boundary pad first.
//
// Requirements: levels >= 1, orientations in [1, 16], and levels <= floor(log2(min(H, W))) - 2, so the
// lowpass keeps at least 4 samples a side (pyrtools' limit).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace facesynth {

struct PyramidLayout {
  cv::Size image_size;
  int levels = 3;
  int orientations = 4;

  // Throws InvalidArgument, stating the limit, for impossible combinations.
  void validate() const;
  // Size of the bands of level j (j = 0 .. levels; level `levels` is the lowpass).
  cv::Size level_size(int level) const;
  // Largest `levels` for an image of `size`.
  static int max_levels(cv::Size size);
  // Number of sub-bands: K high-pass orientation bands + levels * K bands + 1 lowpass.
  int subband_count() const { return (levels + 1) * orientations + 1; }

  // Layers (see level_contributions): 0 the high-pass residual, 1 + j level j, levels + 1 the lowpass.
  int layer_count() const { return levels + 2; }
  // The grid a layer is sampled on: the coarsest on which it is still 2x oversampled (level j's contribution
  // has no frequency above r = 2^-j, so it lives on grid max(0, j - 1); the lowpass on grid levels - 1).
  cv::Size layer_size(int layer) const;
};

// What each level adds to the image when the pyramid collapses, all orientations together: with S = F(x),
//   layer 0 (high-pass) = F⁻¹[H0² S],   layer 1 + j = F⁻¹[B_j² L_{j-1}² … L0² S],
//   layer levels + 1 (lowpass) = F⁻¹[L_{levels-1}² … L0² S],
// radial filters that sum to one, so the layers sum to the image exactly (after upsample_layer). Each layer
// is sampled on layout.layer_size(layer). image: H by W CV_32FC1; layers: layer_count() matrices CV_32FC1.
// Cost: one forward FFT and one inverse FFT per layer; no pyramid is built.
void level_contributions(const cv::Mat& image, const PyramidLayout& layout, std::vector<cv::Mat>& layers);

// Band-limited (exact, FFT zero-padding) upsampling of a layer to the full image size. layer: its
// layer_size, CV_32FC1; out: H by W CV_32FC1.
void upsample_layer(const cv::Mat& layer, const PyramidLayout& layout, int index, cv::Mat& out);

// fine += coarse interpolated to twice its size, in the pyramid's own sampling (coarse sample j sits on fine
// sample 2j; periodic boundary, as the FFT's). For signals 2x oversampled, as every layer and every partial
// sum of the collapse from the lowpass up is: a separable 16-tap Lanczos-8 half-sample interpolator, within
// 0.13 % of the range of the exact FFT upsampling (steerable_pyramid_test; docs/design-notes.md, "Pyramid").
// Synthesis collapses its pyramid with it, level by level from the lowpass up.
// coarse: h by w CV_32FC1; fine: 2h by 2w CV_32FC1.
void add_upsampled_twice(const cv::Mat& coarse, cv::Mat& fine);

// add_upsampled_twice one fine row at a time: a collapse writes each row of the next partial sum from the
// coarser one and adds that size's layers to it while the row is in cache, instead of zeroing the sum, adding
// the layers and then reading and writing it all again for the upsampled part. prepare() interpolates every
// coarse row along x (kept: h by 2w); row() then writes or adds fine row Y. After prepare(), row() may be
// called from any number of threads at once (it only reads); prepare() must not run concurrently with it.
class TwiceUpsampler {
 public:
  // coarse: h by w CV_32FC1.
  void prepare(const cv::Mat& coarse);
  // fine_row: 2w floats; row Y (in [0, 2h)) of the upsampled coarse is written (accumulate false) or added.
  void row(int Y, float* fine_row, bool accumulate) const;

 private:
  cv::Mat along_x_;  // h by 2w: every coarse row interpolated along x
};

class SteerablePyramid {
 public:
  // Decomposes `image` (H by W, CV_32FC1). Throws InvalidArgument for other types or impossible sizes.
  explicit SteerablePyramid(const cv::Mat& image, int levels = 3, int orientations = 4);
  // A pyramid of zero bands with `layout`, to be filled (e.g. by synthesis) and reconstructed.
  explicit SteerablePyramid(const PyramidLayout& layout);

  const PyramidLayout& layout() const { return layout_; }

  // Decomposes `image` (of this pyramid's size) again, reusing the band storage: animation loops and
  // analysis of many same-sized prototypes avoid reallocating tens of megabytes per call.
  void build(const cv::Mat& image);

  // band(level, orientation): level in [0, levels), orientation in [0, K). Size layout().level_size(level).
  const cv::Mat& band(int level, int orientation) const;
  cv::Mat& band(int level, int orientation);
  // The paper's orientation split of the high-pass residual H0: full size.
  const cv::Mat& highpass_band(int orientation) const;
  cv::Mat& highpass_band(int orientation);
  // The whole high-pass residual (sum of its orientation bands).
  cv::Mat highpass() const;
  const cv::Mat& lowpass() const { return lowpass_; }
  cv::Mat& lowpass() { return lowpass_; }

  // Flat sub-band access, f in [0, subband_count()): f < K the high-pass bands, then level 0's K bands,
  // level 1's, ..., and last the lowpass.
  const cv::Mat& subband(int f) const;
  cv::Mat& subband(int f);

  // Collapses the pyramid into `image` (H by W, CV_32FC1).
  void reconstruct(cv::Mat& image) const;
  cv::Mat reconstruct() const;

 private:
  PyramidLayout layout_;
  std::vector<cv::Mat> highpass_bands_;  // K
  std::vector<cv::Mat> bands_;           // levels * K, level-major
  cv::Mat lowpass_;
};

}  // namespace facesynth
