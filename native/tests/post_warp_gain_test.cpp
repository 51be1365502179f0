#include <facesynth/errors.h>
#include <facesynth/post_warp_gain.h>

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

cv::Mat noise(cv::Size size, double blur_sigma) {
  cv::Mat patch(size, CV_32F);
  cv::RNG random(7);
  random.fill(patch, cv::RNG::NORMAL, 0.0, 1.0);
  if (blur_sigma > 0) cv::GaussianBlur(patch, patch, cv::Size(0, 0), blur_sigma);
  return patch;
}

// When the finest layer is the whole patch, E(g) = g² a, so the gain is 1 / sqrt(a) exactly.
TEST(PostWarpGain, GivesBackWhatTheResamplingTakesOfTheFinestBand) {
  const cv::Mat patch = noise({64, 48}, 0.0);
  const PostWarpGain gain(patch, patch);
  const PostWarpGain::Terms& whole = gain.terms(0.0, 0.0);
  EXPECT_NEAR(whole.a, 1.0, 1e-6);
  EXPECT_DOUBLE_EQ(PostWarpGain::gain(whole, 2.0), 1.0);
  const PostWarpGain::Terms& half = gain.terms(0.5, 0.5);
  EXPECT_LT(half.a, 0.8);
  EXPECT_NEAR(half.b, half.a, 1e-9);
  EXPECT_NEAR(half.c, half.a, 1e-9);
  EXPECT_NEAR(PostWarpGain::gain(half, 2.0), 1 / std::sqrt(half.a), 1e-9);
  EXPECT_DOUBLE_EQ(PostWarpGain::gain(half, 1.05), 1.05);  // capped
  // Phases fold by the kernel's symmetry and wrap by whole pixels.
  EXPECT_EQ(&gain.terms(0.75, 0.25), &gain.terms(0.25, 0.25));
  EXPECT_EQ(&gain.terms(3.25, -0.75), &gain.terms(0.25, 0.25));
  // A smoother patch has less in the band the kernel attenuates, so it loses less and needs less gain.
  const cv::Mat smooth = noise({64, 48}, 1.0);
  const PostWarpGain smoother(smooth, smooth);
  EXPECT_GT(smoother.terms(0.5, 0.5).a, half.a);
  EXPECT_LT(PostWarpGain::gain(smoother.terms(0.5, 0.5), 2.0), PostWarpGain::gain(half, 2.0));
  // A finest layer that is only part of the image needs more gain than the whole would.
  cv::Mat finest;
  cv::GaussianBlur(patch, finest, cv::Size(0, 0), 1.0);
  finest = patch - finest;
  EXPECT_GT(PostWarpGain::gain(PostWarpGain(patch, finest).terms(0.5, 0.5), 2.0), PostWarpGain::gain(half, 2.0));
}

TEST(PostWarpGain, IsOneForTheDefaultAndAFlatPatchAndRefusesBadPatches) {
  EXPECT_DOUBLE_EQ(PostWarpGain::gain(PostWarpGain().terms(0.5, 0.5), 2.0), 1.0);
  const cv::Mat flat(16, 16, CV_32F, cv::Scalar(0.5));
  EXPECT_DOUBLE_EQ(PostWarpGain::gain(PostWarpGain(flat, cv::Mat::zeros(16, 16, CV_32F)).terms(0.5, 0.5), 2.0), 1.0);
  EXPECT_THROW(PostWarpGain(cv::Mat::zeros(4, 16, CV_32F), cv::Mat::zeros(4, 16, CV_32F)), InvalidArgument);
  EXPECT_THROW(PostWarpGain(cv::Mat::zeros(16, 16, CV_32F), cv::Mat::zeros(16, 15, CV_32F)), InvalidArgument);
  EXPECT_THROW(PostWarpGain(cv::Mat::zeros(16, 16, CV_64F), cv::Mat::zeros(16, 16, CV_64F)), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
