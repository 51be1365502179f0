// The One Euro filter (Casiez, Roussel and Vogel, "1€ Filter: A Simple Speed-based Low-pass Filter for Noisy
// Input in Interactive Systems", CHI 2012): a first-order low-pass filter whose cutoff rises with the signal's
// speed, so a still face stops jittering while a fast mouth keeps up.
//
// For a sample x_i at time t_i (period T_i = t_i - t_{i-1}):
//   alpha(f_c)  = 1 / (1 + tau / T_i),  tau = 1 / (2 pi f_c)
//   dx_i        = alpha(d_cutoff) * (x_i - x^_{i-1}) / T_i + (1 - alpha(d_cutoff)) * dx_{i-1}
//   f_c         = min_cutoff + beta * |dx_i|
//   x^_i        = alpha(f_c) * x_i + (1 - alpha(f_c)) * x^_{i-1}
// Each of the D channels is filtered on its own (the paper's per-coordinate use).
#pragma once

#include <Eigen/Core>

namespace facesynth {

struct OneEuroParameters {
  double min_cutoff = 1.0;         // Hz: the cutoff at rest (lower: less jitter, more lag when slow)
  double beta = 0.007;             // s per unit: how fast the cutoff rises with speed (higher: less lag when fast)
  double derivative_cutoff = 1.0;  // Hz: smoothing of the speed estimate (the paper's fixed 1 Hz)
};

class OneEuroFilter {
 public:
  // Throws InvalidArgument unless min_cutoff and derivative_cutoff are > 0 and beta >= 0 (all finite).
  explicit OneEuroFilter(const OneEuroParameters& parameters);

  // Filters `sample` (D values, the same D every call) taken at `time` seconds, which must increase; the first
  // sample after construction or reset() passes unchanged.
  Eigen::VectorXd filter(const Eigen::VectorXd& sample, double time);

  // Forgets the history (e.g. after the face was lost for some frames).
  void reset();

 private:
  OneEuroParameters parameters_;
  bool started_ = false;
  double last_time_ = 0.0;
  Eigen::VectorXd value_, speed_;
};

}  // namespace facesynth
