#include <facesynth/errors.h>
#include <facesynth/warp.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <functional>
#include <limits>

#include "warp_test_support.h"

namespace facesynth {
namespace {

using testing::jittered;
using testing::scattered_points;
using testing::smallest_jacobian;

TEST(ThinPlateSpline, InterpolatesThePointsExactly) {
  const Points from = scattered_points(40, {800, 600}, 1);
  const Points to = jittered(from, 15, 2);
  const ThinPlateSpline spline(from, to);
  EXPECT_LT((spline(from) - to).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(ThinPlateSpline, ReproducesAffineMapsEverywhere) {
  const Points from = scattered_points(20, {500, 500}, 3);
  Eigen::Matrix2d linear;
  linear << 1.1, 0.2, -0.15, 0.9;
  const Eigen::RowVector2d shift(12.5, -7.0);
  const Points to = (from * linear.transpose()).rowwise() + shift;
  const ThinPlateSpline spline(from, to);
  const Points probes = scattered_points(100, {900, 900}, 4).array() - 200;  // far outside the points too
  const Points expected = (probes * linear.transpose()).rowwise() + shift;
  EXPECT_LT((spline(probes) - expected).cwiseAbs().maxCoeff(), 1e-6);
}

// The spline's own log (thin_plate_spline.cpp) against a textbook TPS: the dense system solved with std::log, evaluated
// term by term (in kilopixels: in pixels the system is too badly conditioned for a plain LU).
TEST(ThinPlateSpline, MatchesATextbookSolveWithTheStandardLog) {
  const Points from = scattered_points(70, {1024, 1024}, 5) / 1000, to = jittered(from * 1000, 12, 6) / 1000;
  const auto kernel = [](double r2) { return r2 > 0 ? r2 * std::log(r2) : 0.0; };
  const Eigen::Index n = from.rows();
  Eigen::MatrixXd system = Eigen::MatrixXd::Zero(n + 3, n + 3), rhs = Eigen::MatrixXd::Zero(n + 3, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) system(i, j) = kernel((from.row(i) - from.row(j)).squaredNorm());
    system.block(i, n, 1, 3) << 1, from(i, 0), from(i, 1);
    system.block(n, i, 3, 1) << 1, from(i, 0), from(i, 1);
  }
  rhs.topRows(n) = to;
  const Eigen::MatrixXd solution = system.fullPivLu().solve(rhs);
  const ThinPlateSpline spline(from, to);
  const Points probes = (scattered_points(500, {1400, 1400}, 7).array() - 200) / 1000;
  double worst = 0;
  for (Eigen::Index p = 0; p < probes.rows(); ++p) {
    Eigen::RowVector2d value = solution.row(n) + probes(p, 0) * solution.row(n + 1) + probes(p, 1) * solution.row(n + 2);
    for (Eigen::Index i = 0; i < n; ++i) value += kernel((probes.row(p) - from.row(i)).squaredNorm()) * solution.row(i);
    worst = std::max(worst, (spline(Eigen::Vector2d(probes.row(p).transpose())).transpose() - value).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst * 1000, 1e-7);  // pixels
}

TEST(ThinPlateSpline, RefusesDegeneratePointSets) {
  Points collinear(5, 2);
  for (int i = 0; i < 5; ++i) collinear.row(i) << i, 2 * i;
  EXPECT_THROW(ThinPlateSpline(collinear, collinear), InvalidArgument);
  Points conflicting = scattered_points(6, {100, 100}, 5);
  conflicting.row(5) = conflicting.row(0);
  Points targets = conflicting;
  targets(5, 0) += 10;
  EXPECT_THROW(ThinPlateSpline(conflicting, targets), InvalidArgument);
  EXPECT_NO_THROW(ThinPlateSpline(conflicting, conflicting));  // duplicated but consistent
  Points with_nan = scattered_points(6, {100, 100}, 6);
  with_nan(2, 1) = std::nan("");
  EXPECT_THROW(ThinPlateSpline(with_nan, with_nan), InvalidArgument);
  EXPECT_THROW(ThinPlateSpline(scattered_points(2, {100, 100}, 7), scattered_points(2, {100, 100}, 7)), InvalidArgument);
}


}  // namespace
}  // namespace facesynth
