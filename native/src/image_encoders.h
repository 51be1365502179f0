// The encoders behind write_image (private to the core), over libpng, libjpeg, libtiff and OpenEXR directly.
// Each writes `pixels` (H by W by 1 or 3, gray or RGB order, any row stride) to `path` — write_image hands
// them the temporary of an atomic write — and throws std::runtime_error saying what failed, which the atomic
// write turns into a FileError naming the file the user asked for, not the temporary.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>

namespace facesynth::detail {

// 8- or 16-bit samples, zlib level 1 (lossless; the fastest level, for baked sequences).
void encode_png(const cv::Mat& pixels, const std::filesystem::path& path);
// 8-bit samples, quality 95.
void encode_jpeg(const cv::Mat& pixels, const std::filesystem::path& path);
// 8- or 16-bit unsigned (LZW) or 32-bit float samples (uncompressed, exact).
void encode_tiff(const cv::Mat& pixels, const std::filesystem::path& path);
// 32-bit float samples, channels R, G, B or Y, ZIP compression (lossless).
void encode_exr(const cv::Mat& pixels, const std::filesystem::path& path);

}  // namespace facesynth::detail
