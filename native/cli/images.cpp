#include "images.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace facesynth::cli {

cv::Mat motion_image(const cv::Mat& motion, double full_scale) {
  cv::Mat hsv(motion.size(), CV_32FC3);
  for (int y = 0; y < motion.rows; ++y)
    for (int x = 0; x < motion.cols; ++x) {
      const cv::Vec2f m = motion.at<cv::Vec2f>(y, x);
      float angle = std::atan2(m[1], m[0]) * 180.0f / float(CV_PI);
      if (angle < 0) angle += 360.0f;
      hsv.at<cv::Vec3f>(y, x) = {angle, 1.0f, std::min(1.0f, float(std::hypot(m[0], m[1]) / full_scale))};
    }
  cv::Mat rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  return rgb;
}

cv::Mat montage(const std::vector<std::vector<cv::Mat>>& rows) {
  constexpr int kHeight = 240;
  std::vector<cv::Mat> stacked;
  for (const auto& row : rows) {
    std::vector<cv::Mat> cells;
    for (const cv::Mat& image : row) {
      cv::Mat cell;
      cv::resize(image, cell, cv::Size(std::max(1, image.cols * kHeight / image.rows), kHeight), 0, 0, cv::INTER_AREA);
      cells.push_back(cell);
    }
    cv::Mat joined;
    cv::hconcat(cells, joined);
    stacked.push_back(joined);
  }
  int width = 0;
  for (const cv::Mat& row : stacked) width = std::max(width, row.cols);
  for (cv::Mat& row : stacked)
    if (row.cols < width)
      cv::copyMakeBorder(row, row, 0, 0, 0, width - row.cols, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::Mat result;
  cv::vconcat(stacked, result);
  return result;
}

cv::Mat stretched(const cv::Mat& band) {
  double low, high;
  cv::minMaxLoc(band, &low, &high);
  const double range = std::max(std::abs(low), std::abs(high));
  cv::Mat shown;
  band.convertTo(shown, CV_32F, range > 0 ? 0.5 / range : 0.0, 0.5);
  return shown;
}

}  // namespace facesynth::cli
