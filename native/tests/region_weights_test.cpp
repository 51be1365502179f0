#include <facesynth/errors.h>
#include <facesynth/region_weights.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "test_support.h"

namespace facesynth {
namespace {

double objective(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& w) {
  return 0.5 * w.dot(Q * w) - c.dot(w);
}

// The Euclidean projection onto the simplex {w : Σ w = 1, w ≥ 0} (Duchi et al., ICML 2008): sort, find the
// threshold θ, clip.
Eigen::VectorXd onto_simplex(const Eigen::VectorXd& v) {
  std::vector<double> sorted(v.data(), v.data() + v.size());
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  double sum = 0.0, theta = 0.0;
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    sum += sorted[k];
    const double candidate = (sum - 1.0) / double(k + 1);
    if (sorted[k] - candidate > 0) theta = candidate;
  }
  return (v.array() - theta).cwiseMax(0.0).matrix();
}

// An independent solver (no KKT system, no active set): accelerated projected gradient (FISTA with adaptive
// restart, O'Donoghue and Candès 2015) at step 1/L, run until the iterate stops moving.
Eigen::VectorXd projected_gradient(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c) {
  const double L = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Q).eigenvalues().maxCoeff();
  const int m = int(c.size());
  Eigen::VectorXd w = Eigen::VectorXd::Constant(m, 1.0 / m), y = w;
  double t = 1.0;
  for (int iteration = 0; iteration < 2000000; ++iteration) {
    const Eigen::VectorXd next = onto_simplex(y - (Q * y - c) / L);
    if ((next - w).dot(y - next) > 0) {  // the momentum points uphill: restart it
      t = 1.0;
      y = w;
      continue;
    }
    const double t_next = (1 + std::sqrt(1 + 4 * t * t)) / 2;
    y = next + ((t - 1) / t_next) * (next - w);
    const double moved = (next - w).cwiseAbs().maxCoeff();
    w = next;
    t = t_next;
    if (moved < 1e-16) break;
  }
  return w;
}

TEST(SimplexQp, MatchesAnIndependentSolverAndMeetsKktTolerance) {
  std::mt19937 random(11);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 300; ++trial) {
    const int m = 1 + trial % 7, n = 1 + trial % 5;
    Eigen::MatrixXd A(n, m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) A(i, j) = normal(random);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) b(i) = 2 * normal(random);
    const Eigen::MatrixXd Q = A.transpose() * A + 1e-3 * Eigen::MatrixXd::Identity(m, m);
    const Eigen::VectorXd c = A.transpose() * b;
    const Eigen::VectorXd w = simplex_qp(Q, c);
    EXPECT_NEAR(w.sum(), 1.0, 1e-12);
    EXPECT_GE(w.minCoeff(), 0.0);
    EXPECT_LT(simplex_qp_kkt_violation(Q, c, w), 1e-8) << "trial " << trial;
    EXPECT_LT((w - projected_gradient(Q, c)).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial;
    EXPECT_LE(objective(Q, c, w), objective(Q, c, projected_gradient(Q, c)) + 1e-12) << "trial " << trial;
  }
}

// Prototype point sets: a neutral and expressions moving some points.
std::vector<Points> prototypes_of(const Points& neutral, int count, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal(0, 6);
  std::vector<Points> sets{neutral};
  for (int i = 1; i < count; ++i) {
    Points p = neutral;
    for (Eigen::Index k = 0; k < p.rows(); ++k) p.row(k) += Eigen::RowVector2d(normal(random), normal(random));
    sets.push_back(p);
  }
  return sets;
}

TEST(RegionWeights, RecoverAPrototypeFromItsOwnPoints) {
  Points neutral(12, 2);
  for (int k = 0; k < 12; ++k) neutral.row(k) << 100 + 20 * (k % 4), 100 + 25 * (k / 4);
  const auto sets = prototypes_of(neutral, 6, 3);
  const std::vector<std::vector<int>> regions = {{0, 1, 2, 3, 4, 5}, {6, 7, 8, 9, 10, 11}};
  for (int i = 0; i < 6; ++i) {
    const Eigen::MatrixXd w = region_weights(sets[size_t(i)], sets, regions);
    for (int r = 0; r < 2; ++r) EXPECT_GT(w(r, i), 0.9) << "prototype " << i << " region " << r;
  }
}

TEST(RegionWeights, AreUniqueAndContinuousWhenUnderdetermined) {
  // 2 points (4 numbers) and 12 prototypes: many exact solutions; the ridge picks one, continuously.
  Points neutral(2, 2);
  neutral << 0, 0, 10, 0;
  const auto sets = prototypes_of(neutral, 12, 5);
  const std::vector<std::vector<int>> regions = {{0, 1}};
  Points target = 0.3 * sets[2] + 0.7 * sets[7];
  const Eigen::MatrixXd base = region_weights(target, sets, regions);
  for (double epsilon : {1e-2, 1e-3, 1e-4}) {
    Points moved = target;
    moved(0, 0) += epsilon;
    const double change = (region_weights(moved, sets, regions) - base).cwiseAbs().maxCoeff();
    EXPECT_LT(change, 50 * epsilon) << epsilon;  // Lipschitz: O(ε), not a jump
  }
}

TEST(RegionWeights, AnAnchorTakesTheTiesAndComesBackExactlyAtItsOwnPoints) {
  // Three prototypes, one region whose two points only prototype 2 moves: 0 and 1 are equivalent there (a
  // mesh's expression acting elsewhere). At those points λ‖w‖² splits the weight between 0 and 1; anchored
  // at 0, the weight is 0's alone, and prototype 2's own points still give prototype 2.
  Points still(2, 2), moved(2, 2);
  still << 0, 0, 10, 0;
  moved << 0, 3, 10, 3;
  const std::vector<Points> sets = {still, still, moved};
  const std::vector<std::vector<int>> regions = {{0, 1}};
  const Eigen::MatrixXd spread = region_weights(still, sets, regions);
  EXPECT_NEAR(spread(0, 0), 0.5, 1e-3);
  EXPECT_NEAR(spread(0, 1), 0.5, 1e-3);
  RegionWeightOptions anchored;
  anchored.anchor = 0;
  const Eigen::MatrixXd exact = region_weights(still, sets, regions, anchored);
  EXPECT_NEAR(exact(0, 0), 1.0, 1e-9);
  EXPECT_NEAR(exact(0, 2), 0.0, 1e-9);
  EXPECT_GT(region_weights(moved, sets, regions, anchored)(0, 2), 0.99);
  anchored.anchor = 3;
  EXPECT_THROW(region_weights(still, sets, regions, anchored), InvalidArgument);
}

TEST(RegionWeights, RefuseMismatchedPoints) {
  Points neutral(3, 2);
  neutral << 0, 0, 1, 0, 0, 1;
  const auto sets = prototypes_of(neutral, 3, 6);
  EXPECT_THROW(region_weights(neutral.topRows(2), sets, {{0, 1}}), InvalidArgument);
  Points bad = neutral;
  bad(1, 1) = std::nan("");
  EXPECT_THROW(region_weights(bad, sets, {{0, 1}}), InvalidArgument);
  EXPECT_THROW(region_weights(neutral, sets, {{0, 7}}), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
