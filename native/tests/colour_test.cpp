#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/image_io.h>

#include <opencv2/imgproc.hpp>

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

TEST(Colour, LumaChromaKeepsLuminanceExactlyAndColourAtHalfSize) {
  // A real photo at an odd size (the last chroma row and column cover one pixel).
  cv::Mat photo;
  cv::resize(read_image(testing::sample_faces()[2]).pixels, photo, cv::Size(301, 203), 0, 0, cv::INTER_AREA);
  cv::Mat luma, back;
  std::vector<cv::Mat> chroma;
  split_luma_chroma(photo, luma, chroma);
  ASSERT_EQ(chroma.size(), 2u);
  EXPECT_EQ(chroma_size(photo.size()), cv::Size(151, 102));
  for (const cv::Mat& plane : chroma) EXPECT_EQ(plane.size(), cv::Size(151, 102));
  // U = B - Y, V = R - Y averaged over each 2 by 2 block (the last column's block is its own column).
  const auto y = [&](int r, int c) { return luma.at<float>(r, c); };
  const auto p = [&](int r, int c, int ch) { return photo.at<cv::Vec3f>(r, c)[ch]; };
  EXPECT_NEAR(chroma[0].at<float>(3, 4),
              0.25 * ((p(6, 8, 2) - y(6, 8)) + (p(6, 9, 2) - y(6, 9)) + (p(7, 8, 2) - y(7, 8)) + (p(7, 9, 2) - y(7, 9))), 1e-6);
  EXPECT_NEAR(chroma[1].at<float>(3, 150), 0.5 * ((p(6, 300, 0) - y(6, 300)) + (p(7, 300, 0) - y(7, 300))), 1e-6);
  merge_luma_chroma(luma, chroma, back);
  ASSERT_EQ(back.size(), photo.size());
  ASSERT_EQ(back.type(), CV_32FC3);
  EXPECT_LT(testing::max_abs_difference(luminance(back), luma), 1e-5);  // the inverse is exact in Y
  cv::Mat error = cv::abs(back - photo);
  const cv::Scalar mean_error = cv::mean(error);
  for (int c = 0; c < 3; ++c) EXPECT_LT(mean_error[c], 0.01) << c;  // colour detail finer than 2 px only
  // A flat colour comes back as it was, edges included.
  const cv::Mat flat(7, 9, CV_32FC3, cv::Scalar(0.8, 0.3, 0.1));
  split_luma_chroma(flat, luma, chroma);
  merge_luma_chroma(luma, chroma, back);
  EXPECT_LT(testing::max_abs_difference(back, flat), 1e-6);
  // Written in place when preallocated; bad shapes refused.
  const uchar* storage = back.data;
  merge_luma_chroma(luma, chroma, back);
  EXPECT_EQ(back.data, storage);
  EXPECT_THROW(split_luma_chroma(cv::Mat(4, 4, CV_32FC1), luma, chroma), InvalidArgument);
  EXPECT_THROW(merge_luma_chroma(luma, {chroma[0]}, back), InvalidArgument);
  EXPECT_THROW(merge_luma_chroma(luma(cv::Rect(0, 0, 8, 7)).clone(), chroma, back), InvalidArgument);
}

TEST(Colour, SrgbDecodingMatchesTheStandardsPiecesAndItsKnownValues) {
  EXPECT_FLOAT_EQ(srgb_to_linear(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(srgb_to_linear(1.0f), 1.0f);
  EXPECT_NEAR(srgb_to_linear(0.5f), 0.214041f, 1e-6);        // the usual mid-grey figure
  EXPECT_NEAR(srgb_to_linear(0.04045f), 0.04045f / 12.92f, 1e-9);
  EXPECT_LT(srgb_to_linear(-0.1f), 0.0f);
  EXPECT_GT(srgb_to_linear(1.1f), 1.0f);
}

TEST(Colour, BottomUpRgbaFlipsRowsAddsAlphaAndDecodesThroughTheTable) {
  cv::Mat rgb(5, 7, CV_32FC3);
  cv::randu(rgb, -0.05f, 1.05f);  // a little outside [0, 1] too, as synthesis can give
  std::vector<float> rgba(5 * 7 * 4, -1.0f);
  to_bottom_up_rgba(rgb, true, rgba.data());
  double worst = 0;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) {
      const float* out = &rgba[size_t(((4 - y) * 7 + x) * 4)];
      for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(out[c] - srgb_to_linear(rgb.at<cv::Vec3f>(y, x)[c]))));
      EXPECT_EQ(out[3], 1.0f);
    }
  EXPECT_LT(worst, 2e-7);
  cv::Mat grey(3, 2, CV_32FC1, cv::Scalar(0.25f));
  grey.at<float>(0, 1) = 0.75f;
  std::vector<float> packed(3 * 2 * 4);
  to_bottom_up_rgba(grey, false, packed.data());
  const float* top_right = &packed[size_t((2 * 2 + 1) * 4)];  // row 0 lands last
  EXPECT_EQ(top_right[0], 0.75f);
  EXPECT_EQ(top_right[1], 0.75f);
  EXPECT_EQ(top_right[2], 0.75f);
  EXPECT_EQ(packed[0], 0.25f);
  EXPECT_THROW(to_bottom_up_rgba(cv::Mat(2, 2, CV_32FC2), false, packed.data()), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
