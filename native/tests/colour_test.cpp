#include <facesynth/colour.h>
#include <facesynth/errors.h>

#include "test_support.h"

namespace facesynth {
namespace {

TEST(Colour, LuminanceUsesRec709Weights) {
  cv::Mat rgb(2, 2, CV_32FC3, cv::Scalar(1.0, 0.0, 0.0));
  EXPECT_NEAR(luminance(rgb).at<float>(0, 0), 0.2126f, 1e-6);
  rgb.setTo(cv::Scalar(0.2, 0.4, 0.8));
  EXPECT_NEAR(luminance(rgb).at<float>(1, 1), 0.2126 * 0.2 + 0.7152 * 0.4 + 0.0722 * 0.8, 1e-6);
  const cv::Mat gray(2, 2, CV_32FC1, cv::Scalar(0.3));
  EXPECT_EQ(luminance(gray).data, gray.data);  // one channel: itself, no copy
  EXPECT_THROW(luminance(cv::Mat(2, 2, CV_32FC2)), InvalidArgument);
}

TEST(Colour, AsRgbRepeatsGray) {
  const cv::Mat gray(2, 3, CV_32FC1, cv::Scalar(0.25));
  const cv::Mat rgb = as_rgb(gray);
  ASSERT_EQ(rgb.type(), CV_32FC3);
  EXPECT_EQ(rgb.at<cv::Vec3f>(1, 2), cv::Vec3f(0.25f, 0.25f, 0.25f));
  EXPECT_EQ(as_rgb(rgb).data, rgb.data);
  EXPECT_THROW(as_rgb(cv::Mat(2, 2, CV_32FC2)), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
