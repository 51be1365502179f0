// The pictures the CLI writes for people to look at (align's montage, pyramid's bands): not part of the method.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace facesynth::cli {

// A motion field (H by W CV_32FC2, pixels) as colour: hue = direction, value = magnitude relative to
// `full_scale` pixels. H by W CV_32FC3 RGB in [0, 1].
cv::Mat motion_image(const cv::Mat& motion, double full_scale);

// Rows of thumbnails 240 pixels high, side by side (images of differing sizes keep their aspect), on black.
cv::Mat montage(const std::vector<std::vector<cv::Mat>>& rows);

// A signed band contrast-stretched around 0.5 for viewing: 0.5 + 0.5 band / max |band|.
cv::Mat stretched(const cv::Mat& band);

}  // namespace facesynth::cli
