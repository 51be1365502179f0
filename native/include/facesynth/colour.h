// Channel conversions shared by analysis, evaluation and the tools.
#pragma once

#include <opencv2/core.hpp>

namespace facesynth {

// Rec. 709 luminance weights of R, G, B.
inline constexpr float kLuminanceWeights[3] = {0.2126f, 0.7152f, 0.0722f};

// Luminance of an H by W by C image (C = 1: itself; C = 3: Rec. 709 weights), CV_32FC1.
cv::Mat luminance(const cv::Mat& image);

// An H by W by C float image as RGB: C = 3 unchanged, C = 1 repeated into three channels.
cv::Mat as_rgb(const cv::Mat& image);

}  // namespace facesynth
