// Per-region blend weights from feature points (paper §4.3, eq. 10).
//
// For a region R with controlling points G^R (segmentation.h), given the new points with head motion
// removed, G_new^R, and the prototypes' aligned points G_i^R (i = 1 .. m), the weights solve
//
//   minimise    ‖G_new^R − Σ_i w_i G_i^R‖² + λ ‖w‖²
//   subject to  Σ_i w_i = 1,  w_i ≥ 0,
//
// a strictly convex quadratic program on the simplex. The ridge term λ‖w‖² (λ = ε · tr(AᵀA) / m with
// A = [G_1^R − Ḡ^R … G_m^R − Ḡ^R] the prototypes about their mean — on the simplex centring leaves the
// objective unchanged — and ε = 1e-3 by default) makes the minimiser unique even when the problem is
// underdetermined (few points, many prototypes) and a Lipschitz-continuous function of G_new^R: moving a
// point by δ moves the weights by O(δ), so a scrubbed timeline never flickers. It prefers spreading weight
// over near-equivalent prototypes to picking one of them arbitrarily.
//
// With an anchor prototype a (options.anchor, e.g. the neutral) the ridge is λ ‖w − e_a‖² instead: the same
// uniqueness and continuity, but ties go to the anchor, so the anchor's own points give exactly w = e_a
// (zero residual and zero ridge), whereas λ‖w‖² spreads weight onto every prototype that does not move the
// region's points (a mesh's expressions that act elsewhere: UV maps set the neutral as the anchor).
//
// Solver: an exact primal active-set method (the equality-constrained KKT system on the support, with
// blocking steps and the most violated multiplier added), which terminates in finitely many steps at KKT
// tolerance 1e-10 — the paper's SQP reduces to this on a quadratic objective.
#pragma once

#include <facesynth/points.h>

#include <Eigen/Core>
#include <vector>

namespace facesynth {

// minimise ½ wᵀ Q w − cᵀ w  subject to  Σ w = 1, w ≥ 0.  Q: m by m symmetric positive definite, c: m.
// Returns w (m). Throws InvalidArgument for mismatched sizes or non-finite input.
Eigen::VectorXd simplex_qp(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c);

// Largest violation of the KKT conditions of simplex_qp at w (stationarity on the support, dual
// feasibility off it, primal feasibility): 0 at the exact optimum.
double simplex_qp_kkt_violation(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& w);

struct RegionWeightOptions {
  double ridge = 1e-3;  // ε above
  int anchor = -1;      // the prototype the ridge pulls towards (a above), or -1: λ‖w‖²
};

// Weights of every region: for region r, w^r (m) solves eq. (10) on region_points[r].
// new_points: N by 2, head motion removed (neutral frame); prototype_points: m point sets N by 2 (aligned,
// head motion removed); region_points: per region, point indices. Returns R by m.
Eigen::MatrixXd region_weights(const Points& new_points, const std::vector<Points>& prototype_points,
                               const std::vector<std::vector<int>>& region_points,
                               const RegionWeightOptions& options = {});

// The same for points of any dimension D (UV maps: the feature vertices' 3-D positions, N by 3): new_points
// N by D, prototype_points m sets N by D; G^R stacks the D coordinates of R's points.
Eigen::MatrixXd region_weights(const Eigen::MatrixXd& new_points, const std::vector<Eigen::MatrixXd>& prototype_points,
                               const std::vector<std::vector<int>>& region_points,
                               const RegionWeightOptions& options = {});

}  // namespace facesynth
