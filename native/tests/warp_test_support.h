// Point sets and map measures shared by the warp's tests (thin_plate_spline_test, warp_map_test,
// lanczos_remap_test).
#pragma once

#include <facesynth/alignment.h>
#include <facesynth/face_layout.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/warp.h>

#include <algorithm>
#include <opencv2/core.hpp>
#include <vector>

#include "test_support.h"

namespace facesynth::testing {

inline Points scattered_points(int count, cv::Size size, unsigned seed) {
  cv::RNG rng(seed);
  Points points(count, 2);
  for (int i = 0; i < count; ++i) points.row(i) << rng.uniform(0.1, 0.9) * size.width, rng.uniform(0.1, 0.9) * size.height;
  return points;
}

inline Points jittered(const Points& points, double sigma, unsigned seed) {
  cv::RNG rng(seed);
  Points moved = points;
  for (Eigen::Index i = 0; i < moved.rows(); ++i) moved.row(i) += Eigen::RowVector2d(rng.gaussian(sigma), rng.gaussian(sigma));
  return moved;
}

// The smallest Jacobian determinant of a map, by central differences (<= 0: the warp folds).
inline double smallest_jacobian(const cv::Mat& map) {
  double smallest = 1e300;
  for (int y = 1; y + 1 < map.rows; ++y)
    for (int x = 1; x + 1 < map.cols; ++x) {
      const cv::Vec2f dx = (map.at<cv::Vec2f>(y, x + 1) - map.at<cv::Vec2f>(y, x - 1)) * 0.5f;
      const cv::Vec2f dy = (map.at<cv::Vec2f>(y + 1, x) - map.at<cv::Vec2f>(y - 1, x)) * 0.5f;
      smallest = std::min(smallest, double(dx[0] * dy[1] - dx[1] * dy[0]));
    }
  return smallest;
}

}  // namespace facesynth::testing
