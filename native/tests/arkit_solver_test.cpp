#include <facesynth/arkit_solver.h>
#include <facesynth/errors.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "arkit_test_support.h"

namespace facesynth {
namespace {

TEST(HeadAngles, InvertHeadRotationAndFollowArkitsAxes) {
  const Eigen::Vector3d angles(0.3, -0.2, 0.1);
  EXPECT_LT((head_angles(head_rotation(angles)) - angles).norm(), 1e-12);
  // yaw > 0 turns the face (+z) towards its own left (+x).
  EXPECT_GT((head_rotation({0.2, 0, 0}) * Eigen::Vector3d::UnitZ()).x(), 0.1);
  // pitch > 0 brings the top of the head (+y) towards the camera (+z).
  EXPECT_GT((head_rotation({0, 0.2, 0}) * Eigen::Vector3d::UnitY()).z(), 0.1);
}

TEST(LiftActorNeutral, ReproducesTheNeutralFramesPoints) {
  const SyntheticTake take = synthetic_take(1, 7);
  HeadPose pose;
  const FacePoints3d lifted = lift_actor_neutral(take.points[0], &pose);
  const ArkitFit fit = fit_arkit_frame(take.points[0], lifted);
  EXPECT_LT(fit.rms_error, 1e-6);
  EXPECT_LT(fit.weights.maxCoeff(), 1e-6);
  EXPECT_LT((fit.pose.rotation - pose.rotation).norm(), 1e-6);
}

// The measure the header's claim rests on: ICT-like faces of another identity, 3-6 shapes at random weights,
// the head turning ±6°, and the points a tracker's error away.
TEST(FitArkitFrame, RecoversWeightsOfAnotherIdentityThroughHeadMotion) {
  const SyntheticTake take = synthetic_take(300, 11, /*noise_px=*/0.0);
  HeadPose neutral_pose;
  const FacePoints3d actor = lift_actor_neutral(take.points[0], &neutral_pose);
  std::optional<ArkitFit> previous;
  std::vector<ArkitWeights> solved;
  std::vector<double> angle_errors;
  for (std::size_t f = 0; f < take.points.size(); ++f) {
    previous = fit_arkit_frame(take.points[f], actor, previous);
    solved.push_back(previous->weights);
    const Eigen::Matrix3d turn = previous->pose.rotation * neutral_pose.rotation.transpose();
    angle_errors.push_back((head_angles(turn) - take.angles[f]).cwiseAbs().maxCoeff() * 180 / M_PI);
  }
  const WeightErrors errors = weight_errors(take.weights, solved);
  print_weight_errors("noise-free", errors);
  std::sort(angle_errors.begin(), angle_errors.end());
  std::printf("head angle error: median %.2f, 95th percentile %.2f, largest %.2f degrees\n",
              angle_errors[angle_errors.size() / 2], angle_errors[angle_errors.size() * 95 / 100], angle_errors.back());
  EXPECT_LT(angle_errors.back(), 1.5);
  EXPECT_LT(errors.mean_absolute, 0.05);
  // The points see these well; eyeLookUp, mouthFrown and mouthPress (0.3-0.5 cm) mix with their neighbours.
  for (int k : observable_shapes(0.5)) EXPECT_GE(errors.correlation[k], 0.9) << arkit_basis().names[k];
  for (int k : observable_shapes(0.3)) EXPECT_GE(errors.correlation[k], 0.8) << arkit_basis().names[k];
}

TEST(FitArkitFrame, StaysCloseWithTrackerNoise) {
  const SyntheticTake take = synthetic_take(300, 12, /*noise_px=*/0.5);
  const FacePoints3d actor = lift_actor_neutral(take.points[0]);
  std::optional<ArkitFit> previous;
  std::vector<ArkitWeights> solved;
  for (const Points& points : take.points) {
    previous = fit_arkit_frame(points, actor, previous);
    solved.push_back(previous->weights);
  }
  const WeightErrors errors = weight_errors(take.weights, solved);
  print_weight_errors("0.5 px noise", errors);
  EXPECT_LT(errors.mean_absolute, 0.08);
}

TEST(FitArkitFrame, RejectsBadPointsAndRegularization) {
  const FacePoints3d actor = arkit_basis().neutral;
  EXPECT_THROW(fit_arkit_frame(Points::Zero(5, 2), actor), InvalidArgument);
  Points points = synthetic_take(1, 3).points[0];
  EXPECT_THROW(fit_arkit_frame(points, actor, std::nullopt, -1.0), InvalidArgument);
  points(4, 1) = NAN;
  EXPECT_THROW(fit_arkit_frame(points, actor), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
