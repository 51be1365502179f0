#include <facesynth/arkit_solver.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/retargeting.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace facesynth {
namespace {

constexpr int kPoseUnknowns = 6;  // δω (3), δs, δt (2)
constexpr int kUnknowns = kPoseUnknowns + kArkitShapeCount;
constexpr int kMaxGaussNewtonSteps = 30;
constexpr double kStepTolerance = 1e-7;  // of the weights and the rotation (radians), relative for the scale
constexpr double kJawSideWeight = 0.1;   // c_i on points 0-5 and 11-16 (arkit_solver.h)

using Matrix58 = Eigen::Matrix<double, kUnknowns, kUnknowns>;
using Vector58 = Eigen::Matrix<double, kUnknowns, 1>;

double point_weight(int i) { return i <= 5 || (i >= 11 && i <= 16) ? kJawSideWeight : 1.0; }

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// The scaled orthographic pose nearest the best affine map of `model` (68 by 3) onto `points`: a start for
// Gauss-Newton when there is no previous frame.
HeadPose affine_pose(const Points& points, const FacePoints3d& model) {
  Eigen::Matrix<double, 68, 4> design;
  design << model, Eigen::VectorXd::Ones(68);
  const Eigen::Matrix<double, 4, 2> affine = design.colPivHouseholderQr().solve(points);
  Eigen::Matrix<double, 2, 3> linear = affine.topRows<3>().transpose();
  linear.row(1) *= -1.0;  // undo Π's flip of y
  // Gram-Schmidt: the rows of a scaled rotation's top two rows (Gauss-Newton refines what this leaves).
  const Eigen::RowVector3d first = linear.row(0).normalized();
  const Eigen::RowVector3d second = (linear.row(1) - linear.row(1).dot(first) * first).normalized();
  HeadPose pose;
  pose.rotation.row(0) = first;
  pose.rotation.row(1) = second;
  pose.rotation.row(2) = first.cross(second);
  pose.scale = (linear.row(0).norm() + linear.row(1).norm()) / 2;
  pose.translation = affine.row(3).transpose();
  return pose;
}

// min ½ xᵀHx + gᵀx subject to lower ≤ x ≤ upper (±infinity for free unknowns), H positive definite, from the
// feasible x = 0: a primal active-set method (exact; a handful of iterations for 58 unknowns).
Vector58 bounded_quadratic_minimum(const Matrix58& H, const Vector58& g, const Vector58& lower, const Vector58& upper) {
  enum State { free_unknown, at_lower, at_upper };
  // Unknowns already at a bound start bound (most weights rest at 0): few releases then, not many bindings.
  std::array<State, kUnknowns> state;
  for (int j = 0; j < kUnknowns; ++j) state[j] = lower[j] == 0.0 ? at_lower : upper[j] == 0.0 ? at_upper : free_unknown;
  Vector58 x = Vector58::Zero();
  for (int iteration = 0; iteration < 4 * kUnknowns; ++iteration) {
    std::vector<int> free;
    for (int j = 0; j < kUnknowns; ++j)
      if (state[j] == free_unknown) free.push_back(j);
    // The minimum over the free unknowns with the others held at their bounds.
    const int n = static_cast<int>(free.size());
    Eigen::MatrixXd H_free(n, n);
    Eigen::VectorXd rhs(n);
    for (int a = 0; a < n; ++a) {
      rhs[a] = -g[free[a]];
      for (int j = 0; j < kUnknowns; ++j)
        if (state[j] != free_unknown) rhs[a] -= H(free[a], j) * x[j];
      for (int b = 0; b < n; ++b) H_free(a, b) = H(free[a], free[b]);
    }
    const Eigen::VectorXd target = H_free.ldlt().solve(rhs);
    // Walk towards it until the first bound blocks.
    double step = 1.0;
    int blocking = -1;
    for (int a = 0; a < n; ++a) {
      const int j = free[a];
      const double move = target[a] - x[j];
      if (move < 0 && target[a] < lower[j]) {
        const double limit = (lower[j] - x[j]) / move;
        if (limit < step) step = limit, blocking = j;
      } else if (move > 0 && target[a] > upper[j]) {
        const double limit = (upper[j] - x[j]) / move;
        if (limit < step) step = limit, blocking = j;
      }
    }
    for (int a = 0; a < n; ++a) x[free[a]] += step * (target[a] - x[free[a]]);
    if (blocking >= 0) {
      const bool low = target[std::find(free.begin(), free.end(), blocking) - free.begin()] < lower[blocking];
      state[blocking] = low ? at_lower : at_upper;
      x[blocking] = low ? lower[blocking] : upper[blocking];
      continue;
    }
    // At the free minimum: release the bound unknown whose gradient points most into the box.
    const Vector58 gradient = H * x + g;
    int release = -1;
    double most = 1e-12;
    for (int j = 0; j < kUnknowns; ++j) {
      const double pull = state[j] == at_lower ? -gradient[j] : state[j] == at_upper ? gradient[j] : 0.0;
      if (pull > most) most = pull, release = j;
    }
    if (release < 0) break;
    state[release] = free_unknown;
  }
  return x;
}

Eigen::Matrix3d rotation_of_vector(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity() + cross_matrix(omega);
  return Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
}

double rms_error(const Points& points, const FacePoints3d& face, const HeadPose& pose) {
  double sum = 0.0;
  for (int i = 0; i < kDlibPointCount; ++i) {
    const Eigen::Vector3d q = pose.rotation * face.row(i).transpose();
    const Eigen::Vector2d projected(pose.scale * q.x() + pose.translation.x(), -pose.scale * q.y() + pose.translation.y());
    sum += (projected - points.row(i).transpose()).squaredNorm();
  }
  return std::sqrt(sum / kDlibPointCount);
}

// Gauss-Newton on the problem in the header; `fit_weights` false holds w (the neutral's pose alone).
ArkitFit gauss_newton(const Points& points, const FacePoints3d& actor_neutral, ArkitFit fit, double regularization,
                      bool fit_weights) {
  const ArkitBasis& basis = arkit_basis();
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (int step = 0; step < kMaxGaussNewtonSteps; ++step) {
    const FacePoints3d face = actor_neutral + (basis.shape(fit.weights) - basis.neutral);
    const HeadPose& pose = fit.pose;
    Matrix58 H = Matrix58::Zero();
    Vector58 g = Vector58::Zero();
    Eigen::Matrix<double, 2, kUnknowns> J;
    for (int i = 0; i < kDlibPointCount; ++i) {
      const Eigen::Vector3d X = face.row(i).transpose();
      const Eigen::Vector3d q = pose.rotation * X;
      Eigen::Matrix<double, 2, 3> projector;  // s Π R
      projector.row(0) = pose.scale * pose.rotation.row(0);
      projector.row(1) = -pose.scale * pose.rotation.row(1);
      const Eigen::Vector2d residual(pose.scale * q.x() + pose.translation.x() - points(i, 0),
                                     -pose.scale * q.y() + pose.translation.y() - points(i, 1));
      J.leftCols<3>() = -projector * cross_matrix(X);
      J.col(3) = Eigen::Vector2d(q.x(), -q.y());
      J.middleCols<2>(4).setIdentity();
      for (int k = 0; k < kArkitShapeCount; ++k)
        J.col(kPoseUnknowns + k) = fit_weights ? Eigen::Vector2d(projector * basis.offsets[k].row(i).transpose())
                                               : Eigen::Vector2d::Zero();
      const double c = point_weight(i);
      H.noalias() += c * J.transpose() * J;
      g.noalias() += c * J.transpose() * residual;
    }
    const double prior = pose.scale * pose.scale * regularization;
    Vector58 lower, upper;
    for (int j = 0; j < kPoseUnknowns; ++j) lower[j] = -inf, upper[j] = inf;
    for (int k = 0; k < kArkitShapeCount; ++k) {
      const int j = kPoseUnknowns + k;
      H(j, j) += fit_weights ? prior : 1.0;  // held weights: any positive curvature, g = 0 keeps them
      g[j] += fit_weights ? prior * fit.weights[k] : 0.0;
      lower[j] = fit_weights ? -fit.weights[k] : 0.0;
      upper[j] = fit_weights ? 1.0 - fit.weights[k] : 0.0;
    }
    H.diagonal().head<kPoseUnknowns>() *= 1.0 + 1e-9;  // a turn about the view axis and a shift: keep H definite
    const Vector58 delta = bounded_quadratic_minimum(H, g, lower, upper);
    fit.pose.rotation = pose.rotation * rotation_of_vector(delta.head<3>());
    fit.pose.scale = std::max(pose.scale + delta[3], 1e-9);
    fit.pose.translation += delta.segment<2>(4);
    fit.weights = (fit.weights + delta.tail<kArkitShapeCount>()).cwiseMax(0.0).cwiseMin(1.0);
    const double change = std::max({delta.head<3>().cwiseAbs().maxCoeff(), std::abs(delta[3]) / fit.pose.scale,
                                    delta.tail<kArkitShapeCount>().cwiseAbs().maxCoeff()});
    if (change < kStepTolerance) break;
  }
  // Re-orthonormalise: products of many small rotations drift.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(fit.pose.rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  fit.pose.rotation = svd.matrixU() * svd.matrixV().transpose();
  fit.rms_error = rms_error(points, actor_neutral + (basis.shape(fit.weights) - basis.neutral), fit.pose);
  return fit;
}

}  // namespace

Eigen::Vector3d head_angles(const Eigen::Matrix3d& R) {
  // R = R_y(yaw) R_x(pitch) R_z(roll): row 1 is (cos p sin r, cos p cos r, -sin p).
  const double pitch = std::asin(std::clamp(-R(1, 2), -1.0, 1.0));
  return {std::atan2(R(0, 2), R(2, 2)), pitch, std::atan2(R(1, 0), R(1, 1))};
}

Eigen::Matrix3d head_rotation(const Eigen::Vector3d& angles) {
  return (Eigen::AngleAxisd(angles[0], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(angles[1], Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(angles[2], Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

FacePoints3d lift_actor_neutral(const Points& neutral_points, HeadPose* pose_out) {
  check_dlib68_face(neutral_points, "the actor's neutral points");
  const FacePoints3d& model = arkit_basis().neutral;
  ArkitFit start;
  start.pose = affine_pose(neutral_points, model);
  const HeadPose pose = gauss_newton(neutral_points, model, start, 0.0, false).pose;
  FacePoints3d lifted = model;
  for (int i = 0; i < kDlibPointCount; ++i) {
    const Eigen::Vector3d q = pose.rotation * model.row(i).transpose();
    const Eigen::Vector2d in_plane = (neutral_points.row(i).transpose() - pose.translation) / pose.scale;
    const Eigen::Vector3d difference(in_plane.x() - q.x(), -(in_plane.y() + q.y()), 0.0);  // Πᵀ(p' - Π R N_i)
    lifted.row(i) += (pose.rotation.transpose() * difference).transpose();
  }
  if (pose_out) *pose_out = pose;
  return lifted;
}

const OptionTable<ArkitSolveOptions>& arkit_solve_option_fields() {
  using O = ArkitSolveOptions;
  static const OptionTable<ArkitSolveOptions> table{"the ARKit fit", {
      {"regularization", "Regularization",
       "λ of the weights' ridge term, in cm² (arkit_solver.h): higher holds small weights at 0", OptionType::real, 0,
       10, {}, "", [](const O& o) { return o.regularization; }, [](O& o, double v) { o.regularization = v; }},
  }};
  return table;
}

ArkitFit fit_arkit_frame(const Points& points, const FacePoints3d& actor_neutral, const std::optional<ArkitFit>& start,
                         double regularization) {
  check_dlib68_face(points, "the frame's points");
  check_option(arkit_solve_option_fields(), "regularization", regularization);
  ArkitFit fit;
  if (start) {
    fit = *start;
  } else {
    fit.pose = affine_pose(points, actor_neutral);
  }
  return gauss_newton(points, actor_neutral, fit, regularization, true);
}

ArkitTrackFit solve_arkit_track(const FaceTrack& track, const ArkitSolveOptions& options,
                                const ProgressCallback& progress) {
  ArkitTrackFit result;
  const FacePoints3d actor =
      lift_actor_neutral(actor_neutral_points(track, options.actor_neutral_frame), &result.neutral_pose);
  std::vector<std::optional<ArkitFit>>& fits = result.frames;
  fits.resize(track.frames.size());
  std::optional<ArkitFit> previous;
  for (std::size_t f = 0; f < track.frames.size(); ++f) {
    const TrackedFrame& frame = track.frames[f];
    if (frame.points) {
      try {
        fits[f] = fit_arkit_frame(*frame.points, actor, previous, options.regularization);
      } catch (const InvalidArgument& problem) {
        throw InvalidArgument("frame " + std::to_string(frame.frame) + ": " + problem.what());
      }
      previous = fits[f];
    }
    if (progress && (f % 64 == 0 || f + 1 == track.frames.size()))
      progress(double(f + 1) / track.frames.size(), "solving ARKit weights");
  }
  return result;
}

}  // namespace facesynth
