// The finest layer's gain that gives back what the post-warp's resampling takes of a prototype's finest band
// (synthesis.h step 5; issue 28).
//
// Lanczos-4 at sub-pixel phase t = (t_x, t_y) scales the energy of frequency f by R_t(f) = r(t_x, f_x)
// r(t_y, f_y) (lanczos_energy_response): 1 at whole pixels, 0.6 at 0.45 cycles per pixel half-way between
// them. With the finest band's energy scored as evaluation scores it, E(x) = Σ_f w(f) |x̂(f)|² with
// w(f) = (1 - exp(-2π² |f|²))² (the complement of a Gaussian of σ 1 px, squared), a prototype whose full-size
// layers sum to C, its finest layer B scaled by g before the resampling, keeps
//
//   E_t(g) = a_t + 2 (g - 1) b_t + (g - 1)² c_t,
//   a_t = Σ_f w R_t |Ĉ|²,   b_t = Σ_f w R_t Re(Ĉ conj(B̂)),   c_t = Σ_f w R_t |B̂|²,
//
// of e = Σ_f w |Ĉ|², what it had. The gain over the phases a region of the output reads (the post-warp map's
// there) is the g >= 1 with mean_t E_t(g) = e, at most `limit`:
//
//   g = 1 + (-b + sqrt(b² + c (e - a))) / c,   a, b, c the means of a_t, b_t, c_t,
//
// 1 where the map reads whole pixels (a face synthesised at the neutral's points). Why scale the finest layer
// alone: the resampling takes what lies above 0.3 cycles per pixel, and only that layer reaches there.
#pragma once

#include <array>
#include <opencv2/core.hpp>

namespace facesynth {

class PostWarpGain {
 public:
  struct Terms {
    double a = 1, b = 0, c = 0;  // a_t, b_t, c_t over e
  };
  // Gain 1 at every phase.
  PostWarpGain() = default;
  // full: the sum of a prototype's full-size layers; finest: its finest layer; both h by w CV_32F (h, w >= 8),
  // a patch of the face (Hann-windowed here). InvalidArgument otherwise.
  PostWarpGain(const cv::Mat& full, const cv::Mat& finest);
  // The terms at phase (tx, ty), each in [0, 1) (the tabulated phase nearest it: steps of 1/16, folded into
  // [0, 1/2] by the kernel's symmetry).
  const Terms& terms(double tx, double ty) const;
  // g for the mean terms of a region, in [1, limit].
  static double gain(const Terms& mean, double limit);

 private:
  static constexpr int kSteps = 8;  // phases 0, 1/16, ..., 8/16 along each axis
  std::array<Terms, (kSteps + 1) * (kSteps + 1)> table_{};
};

}  // namespace facesynth
