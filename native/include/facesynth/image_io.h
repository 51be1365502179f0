// Image files in and out. Inside facesynth an image is a cv::Mat of float32, H by W by C with C = 1 (gray or a
// displacement map) or C = 3 (RGB order, not OpenCV's BGR). 8- and 16-bit files are scaled to [0, 1]; float
// files (EXR, 32-bit TIFF) keep their values unchanged.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>

namespace facesynth {

// Largest image accepted (width * height); larger headers are refused before the pixels are decoded.
constexpr long long kMaxImagePixels = 1LL << 28;  // 268 M pixels, e.g. 16384 by 16384

struct ImageFile {
  cv::Mat pixels;     // H by W by C, CV_32FC1 or CV_32FC3
  int source_depth;   // CV_8U, CV_16U or CV_32F: what the file held
};

// Reads PNG, JPEG, TIFF or EXR. Alpha is dropped; gray stays one channel. Throws FileError naming the file
// when it is missing, not an image, truncated, or too large.
ImageFile read_image(const std::filesystem::path& path);

// Writes `pixels` (H by W by 1 or 3, CV_32F) in the format of the path's extension, atomically:
// .png 8-bit (or 16-bit when `depth` is CV_16U), .jpg/.jpeg 8-bit, .tif/.tiff 8/16-bit or float (CV_32F),
// .exr float. Values of integer formats are clamped to [0, 1] and rounded; float formats keep them.
void write_image(const std::filesystem::path& path, const cv::Mat& pixels, int depth = CV_8U);

// The depth write_image uses for `path` when the caller has no preference: CV_32F for .exr, else CV_8U.
int default_depth_for(const std::filesystem::path& path);

}  // namespace facesynth
