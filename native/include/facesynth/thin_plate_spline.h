// The thin-plate spline (TPS) of the feature-based warp (warp.h).
//
// f: R^2 -> R^2 minimises the bending energy  ∫∫ |f_xx|^2 + 2|f_xy|^2 + |f_yy|^2  subject to f(p_i) = q_i:
//   f(x) = a_0 + A x + Σ_i w_i U(|x - p_i|),  U(r) = r^2 log r^2,  with
//   [ K + λI  P ] [ w ]   [ q ]
//   [ P^T     0 ] [ a ] = [ 0 ],   K_ij = U(|p_i - p_j|),  P_i = [1  p_i^T].
// λ (default 0: interpolation) trades exactness for smoothness when points are noisy. Why a TPS and not a
// piecewise-affine or moving-least-squares warp: docs/design-notes.md, "Warping".
#pragma once

#include <facesynth/points.h>

#include <Eigen/Core>
#include <vector>

namespace facesynth {

class ThinPlateSpline {
 public:
  // Fits f with f(from_i) ≈ to_i. from, to: N by 2, N >= 3, not all collinear (InvalidArgument otherwise;
  // duplicate `from` points with different `to` are reported too). regularization: λ >= 0, in units of the
  // squared point spread (scale-free). Cost: one (N+3)-square solve.
  ThinPlateSpline(const Points& from, const Points& to, double regularization = 0.0);

  // f at one position. Cost: O(N), vectorised over the centres.
  Eigen::Vector2d operator()(const Eigen::Vector2d& x) const;
  // f at many positions: M by 2 in, M by 2 out, rows in parallel (InvalidArgument for a non-finite one).
  Points operator()(const Points& x) const;
  // The sum of the terms of some of the spline's points, Σ_{i in subset} w_i U(|x - from_i|) (f(x) is the
  // affine part plus all N terms), at `count` positions x: the warp map corrects its grid interpolation with
  // the terms of near points. subset: subset_size indices into from (0 .. N-1); x, out: count positions.
  void sum_terms(const int* subset, int subset_size, const Eigen::Vector2d* x, int count, Eigen::Vector2d* out) const;
  // The same sum at one position.
  Eigen::Vector2d sum_terms_at(const int* subset, int subset_size, const Eigen::Vector2d& x) const;

 private:
  Points centres_;                                    // N by 2, normalised coordinates
  Eigen::Matrix<double, Eigen::Dynamic, 2> weights_;  // N by 2
  Eigen::Matrix<double, 3, 2> affine_;                // rows: constant, x, y
  Eigen::Vector2d offset_;                            // normalisation: (x - offset) / scale
  double scale_;
  std::vector<double> lanes_;  // centre x, centre y, weight x, weight y: 4 arrays padded to SIMD lanes
};

}  // namespace facesynth
