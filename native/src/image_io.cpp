#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>

#include "image_decoders.h"
#include "image_encoders.h"

#include <algorithm>
#include <cctype>
#include <opencv2/imgproc.hpp>
#include <string>

namespace facesynth {
namespace fs = std::filesystem;
namespace {

std::string lower_extension(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

}  // namespace

ImageFile read_image(const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) throw FileError(path, fs::exists(path) ? "not a regular file" : "no such file");
  // A file cannot hold more than 8 bytes per pixel-channel even uncompressed; the cap keeps a hostile file
  // from being read whole into memory.
  const std::string bytes = read_file(path, static_cast<std::uintmax_t>(kMaxImagePixels) * 16);
  const detail::ImageFormat format = detail::sniff_image_format(bytes);
  cv::Mat raw;
  switch (format) {
    case detail::ImageFormat::kPng: raw = detail::decode_png(bytes, path, kMaxImagePixels); break;
    case detail::ImageFormat::kJpeg: raw = detail::decode_jpeg(bytes, path, kMaxImagePixels); break;
    case detail::ImageFormat::kTiff: raw = detail::decode_tiff(bytes, path, kMaxImagePixels); break;
    case detail::ImageFormat::kExr:
      detail::check_exr_header(bytes, path, kMaxImagePixels);
      raw = detail::decode_exr(bytes, path);
      break;
    case detail::ImageFormat::kUnknown:
      throw FileError(path, bytes.empty() ? "empty file" : "not a PNG, JPEG, TIFF or EXR image (unknown signature)");
  }
  ImageFile file;
  double scale = 1.0;
  switch (raw.depth()) {
    case CV_8U: file.source_depth = CV_8U; scale = 1.0 / 255; break;
    case CV_16U: file.source_depth = CV_16U; scale = 1.0 / 65535; break;
    case CV_32F: case CV_64F: file.source_depth = CV_32F; break;
    default: throw FileError(path, "unsupported pixel type (expected 8/16-bit integer or float samples)");
  }
  cv::Mat converted;
  switch (raw.channels()) {
    case 1: converted = raw; break;
    case 2: cv::extractChannel(raw, converted, 0); break;  // gray + alpha
    case 3: converted = raw; break;
    case 4: cv::cvtColor(raw, converted, cv::COLOR_RGBA2RGB); break;
    default: throw FileError(path, "unsupported channel count " + std::to_string(raw.channels()));
  }
  converted.convertTo(file.pixels, CV_MAKETYPE(CV_32F, converted.channels()), scale);
  return file;
}

int default_depth_for(const fs::path& path) { return lower_extension(path) == ".exr" ? CV_32F : CV_8U; }

void write_image(const fs::path& path, const cv::Mat& pixels, int depth) {
  if (pixels.empty() || pixels.depth() != CV_32F || (pixels.channels() != 1 && pixels.channels() != 3))
    throw InvalidArgument(path.string() + ": write_image takes a non-empty float32 image with 1 or 3 channels");
  const std::string extension = lower_extension(path);
  const bool png = extension == ".png", jpeg = extension == ".jpg" || extension == ".jpeg";
  const bool tiff = extension == ".tif" || extension == ".tiff", exr = extension == ".exr";
  if (!png && !jpeg && !tiff && !exr)
    throw InvalidArgument(path.string() + ": unknown image extension (use .png, .jpg, .tif or .exr)");
  if ((exr && depth != CV_32F) || (jpeg && depth != CV_8U) || (png && depth == CV_32F) ||
      (depth != CV_8U && depth != CV_16U && depth != CV_32F))
    throw InvalidArgument(path.string() + ": that bit depth cannot be written in this format");
  cv::Mat encoded;
  if (depth == CV_32F) encoded = pixels;  // the encoders take any row stride
  else pixels.convertTo(encoded, CV_MAKETYPE(depth, pixels.channels()), depth == CV_8U ? 255.0 : 65535.0);  // saturates
  write_atomically(path, [&](const fs::path& temporary) {
    if (png) detail::encode_png(encoded, temporary);
    else if (jpeg) detail::encode_jpeg(encoded, temporary);
    else if (tiff) detail::encode_tiff(encoded, temporary);
    else detail::encode_exr(encoded, temporary);
  });
}

}  // namespace facesynth
