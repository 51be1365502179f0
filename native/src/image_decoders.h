// Strict, quiet decoders behind read_image (private to the core). OpenCV's codecs print libpng/libjpeg
// messages to stderr and decode a truncated or corrupt JPEG into a gray-filled image without failing; these
// decoders make every warning about damaged data an error, print nothing, and check the header's size
// against the pixel limit before allocating.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string_view>

namespace facesynth::detail {

enum class ImageFormat { kPng, kJpeg, kTiff, kExr, kUnknown };

// The format named by the file's first bytes (its signature), whatever its extension says.
ImageFormat sniff_image_format(std::string_view bytes);

// PNG and JPEG from memory into an 8- or 16-bit cv::Mat (H by W by 1 or 3, gray or RGB order; alpha dropped,
// palettes expanded). FileError naming `path` for a truncated file, a bad checksum, corrupt data or a header
// over `max_pixels`.
cv::Mat decode_png(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);
cv::Mat decode_jpeg(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);

// Checks what an OpenEXR file's header declares before OpenEXR decodes it: the data window against
// `max_pixels`, and for single-part scan-line files that every chunk the offset table lists lies inside the
// file (a truncated EXR otherwise surfaces as an unnamed exception deep inside the codec).
void check_exr_header(std::string_view bytes, const std::filesystem::path& path, long long max_pixels);

}  // namespace facesynth::detail
