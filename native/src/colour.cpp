#include <facesynth/colour.h>
#include <facesynth/errors.h>

#include <opencv2/imgproc.hpp>

namespace facesynth {

cv::Mat luminance(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  if (image.channels() != 3 || image.depth() != CV_32F)
    throw InvalidArgument("luminance: image must be float32 with 1 or 3 channels");
  cv::Mat y;
  cv::transform(image, y, cv::Matx13f(kLuminanceWeights[0], kLuminanceWeights[1], kLuminanceWeights[2]));
  return y;
}

cv::Mat as_rgb(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  if (image.channels() != 1) throw InvalidArgument("as_rgb: image must have 1 or 3 channels");
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

}  // namespace facesynth
