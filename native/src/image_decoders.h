// Strict, quiet decoders behind read_image (private to the core), over libpng, libjpeg, libtiff and OpenEXR
// directly (OpenCV's imgcodecs would bring GDAL, poppler and a hundred more libraries into the module, and
// prints codec messages to stderr). Every warning about damaged data is an error, nothing is printed, and
// the header's size is checked against the pixel limit before allocating. Every decoder returns gray or RGB
// order.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string_view>

namespace facesynth::detail {

enum class ImageFormat { kPng, kJpeg, kTiff, kExr, kUnknown };

// FileError naming `path` unless a `width` by `height` image is non-empty and has at most `max_pixels`.
void check_pixel_count(long long width, long long height, const std::filesystem::path& path, long long max_pixels);

// The format named by the file's first bytes (its signature), whatever its extension says.
ImageFormat sniff_image_format(std::string_view bytes);

// PNG and JPEG from memory into an 8- or 16-bit cv::Mat (H by W by 1 or 3, gray or RGB order; alpha dropped,
// palettes expanded). FileError naming `path` for a truncated file, a bad checksum, corrupt data or a header
// over `max_pixels`.
cv::Mat decode_png(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);
cv::Mat decode_jpeg(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);

// TIFF from memory: 8- or 16-bit unsigned or 32-bit float samples, 1 to 4 per pixel (H by W by C, gray, gray
// + alpha, RGB or RGBA), strips or tiles; any other layout libtiff can convert (palette, YCbCr, bilevel,
// CMYK) as 8-bit RGBA. FileError naming `path` for anything libtiff reports and a header over `max_pixels`.
cv::Mat decode_tiff(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);

// OpenEXR from memory as 32-bit float: H by W by 3 (R, G, B) or H by W by 1 (Y, or the only channel), any
// compression, half or float samples; call check_exr_header first. FileError naming `path` otherwise.
cv::Mat decode_exr(std::string_view bytes, const std::filesystem::path& path);

// Checks what an OpenEXR file's header declares before OpenEXR decodes it: the data window against
// `max_pixels`, and for single-part scan-line files that every chunk the offset table lists lies inside the
// file (a truncated EXR otherwise surfaces as an unnamed exception deep inside the codec).
void check_exr_header(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);

}  // namespace facesynth::detail
