// TIFF through libtiff: decode_tiff (image_decoders.h) and encode_tiff (image_encoders.h). Every handle gets
// its own error and warning handlers (libtiff's open options), so nothing is printed and nothing global is
// changed in the host process, which may use libtiff itself (Blender does).
#include "image_decoders.h"
#include "image_encoders.h"

#include <facesynth/errors.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <tiffio.h>
#include <vector>

namespace facesynth::detail {
namespace {

// The first error libtiff reports on a handle; warnings (unknown tags and the like) are benign and dropped.
struct TiffMessages {
  std::string error;
  // libtiff's first error, or `otherwise` when it reported none.
  std::string problem(const char* otherwise) const { return error.empty() ? otherwise : error; }
};

int on_tiff_error(TIFF*, void* user_data, const char* module, const char* format, va_list arguments) {
  auto* messages = static_cast<TiffMessages*>(user_data);
  if (messages->error.empty()) {
    char text[512];
    std::vsnprintf(text, sizeof text, format, arguments);
    messages->error = module && *module ? std::string(module) + ": " + text : std::string(text);
  }
  return 1;  // handled: libtiff's global handler (stderr) is not called
}

int on_tiff_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

using OpenOptions = std::unique_ptr<TIFFOpenOptions, decltype(&TIFFOpenOptionsFree)>;

OpenOptions quiet_options(TiffMessages& messages, tmsize_t max_allocation) {
  OpenOptions options(TIFFOpenOptionsAlloc(), &TIFFOpenOptionsFree);
  TIFFOpenOptionsSetErrorHandlerExtR(options.get(), on_tiff_error, &messages);
  TIFFOpenOptionsSetWarningHandlerExtR(options.get(), on_tiff_warning, &messages);
  if (max_allocation > 0) TIFFOpenOptionsSetMaxSingleMemAlloc(options.get(), max_allocation);
  return options;
}

struct TiffClose {
  void operator()(TIFF* tiff) const { TIFFClose(tiff); }
};
using TiffHandle = std::unique_ptr<TIFF, TiffClose>;

// --- reading from memory -------------------------------------------------------------------------------------
struct MemorySource {
  std::string_view bytes;
  toff_t position = 0;
};

tmsize_t memory_read(thandle_t handle, void* out, tmsize_t count) {
  auto* source = static_cast<MemorySource*>(handle);
  if (count < 0 || source->position >= source->bytes.size()) return 0;
  const auto available = static_cast<tmsize_t>(source->bytes.size() - source->position);
  const tmsize_t copied = std::min(count, available);
  std::memcpy(out, source->bytes.data() + source->position, static_cast<size_t>(copied));
  source->position += static_cast<toff_t>(copied);
  return copied;
}

tmsize_t memory_write(thandle_t, void*, tmsize_t) { return 0; }

toff_t memory_seek(thandle_t handle, toff_t offset, int whence) {
  auto* source = static_cast<MemorySource*>(handle);
  toff_t base = whence == SEEK_CUR ? source->position : whence == SEEK_END ? source->bytes.size() : 0;
  source->position = base + offset;
  return source->position;
}

int memory_close(thandle_t) { return 0; }
toff_t memory_size(thandle_t handle) { return static_cast<MemorySource*>(handle)->bytes.size(); }
int no_map(thandle_t, void**, toff_t*) { return 0; }
void no_unmap(thandle_t, void*, toff_t) {}

template <typename T>
T field(TIFF* tiff, ttag_t tag) {
  T value{};
  TIFFGetFieldDefaulted(tiff, tag, &value);
  return value;
}

// Samples as stored, for the layouts facesynth writes and most tools do: contiguous 8/16-bit unsigned or
// 32-bit float, gray or RGB with or without alpha, in strips or tiles.
cv::Mat read_samples(TIFF* tiff, int width, int height, int channels, int depth, const TiffMessages& messages,
                     const std::filesystem::path& path) {
  cv::Mat pixels(height, width, CV_MAKETYPE(depth, channels));
  auto failed = [&] { return FileError(path, "corrupt TIFF: " + messages.problem("unreadable data")); };
  if (!TIFFIsTiled(tiff)) {
    for (int y = 0; y < height; ++y)
      if (TIFFReadScanline(tiff, pixels.ptr(y), static_cast<uint32_t>(y), 0) < 0) throw failed();
    return pixels;
  }
  const auto tile_width = field<uint32_t>(tiff, TIFFTAG_TILEWIDTH);
  const auto tile_height = field<uint32_t>(tiff, TIFFTAG_TILELENGTH);
  const tmsize_t tile_bytes = TIFFTileSize(tiff);
  if (tile_width == 0 || tile_height == 0 || tile_bytes <= 0) throw failed();
  std::vector<unsigned char> tile(static_cast<size_t>(tile_bytes));
  const size_t pixel_bytes = pixels.elemSize();
  for (uint32_t y0 = 0; y0 < static_cast<uint32_t>(height); y0 += tile_height)
    for (uint32_t x0 = 0; x0 < static_cast<uint32_t>(width); x0 += tile_width) {
      if (TIFFReadTile(tiff, tile.data(), x0, y0, 0, 0) < 0) throw failed();
      const uint32_t rows = std::min(tile_height, height - y0), columns = std::min(tile_width, width - x0);
      for (uint32_t row = 0; row < rows; ++row)
        std::memcpy(pixels.ptr(static_cast<int>(y0 + row)) + x0 * pixel_bytes,
                    tile.data() + row * tile_width * pixel_bytes, columns * pixel_bytes);
    }
  return pixels;
}

// Everything else libtiff can convert (palette, YCbCr, bilevel, CMYK, white-is-zero) as 8-bit RGBA.
cv::Mat read_as_rgba(TIFF* tiff, int width, int height, const TiffMessages& messages,
                     const std::filesystem::path& path) {
  char reason[1024] = "";
  if (!TIFFRGBAImageOK(tiff, reason)) throw FileError(path, std::string("unsupported TIFF layout: ") + reason);
  std::vector<uint32_t> raster(static_cast<size_t>(width) * static_cast<size_t>(height));
  if (!TIFFReadRGBAImageOriented(tiff, static_cast<uint32_t>(width), static_cast<uint32_t>(height), raster.data(),
                                 ORIENTATION_TOPLEFT, 1))
    throw FileError(path, "corrupt TIFF: " + messages.problem("unreadable data"));
  cv::Mat pixels(height, width, CV_8UC4);
  for (int y = 0; y < height; ++y) {
    unsigned char* out = pixels.ptr(y);
    const uint32_t* in = raster.data() + static_cast<size_t>(y) * width;
    for (int x = 0; x < width; ++x, out += 4) {
      out[0] = static_cast<unsigned char>(TIFFGetR(in[x]));
      out[1] = static_cast<unsigned char>(TIFFGetG(in[x]));
      out[2] = static_cast<unsigned char>(TIFFGetB(in[x]));
      out[3] = static_cast<unsigned char>(TIFFGetA(in[x]));
    }
  }
  return pixels;
}

}  // namespace

cv::Mat decode_tiff(std::string_view bytes, const std::filesystem::path& path, long long max_pixels) {
  TiffMessages messages;
  const auto max_allocation = static_cast<tmsize_t>(std::min<long long>(max_pixels * 16, 1LL << 32));
  const OpenOptions options = quiet_options(messages, max_allocation);
  MemorySource source{bytes};
  TiffHandle tiff(TIFFClientOpenExt(path.string().c_str(), "rm", &source, memory_read, memory_write, memory_seek,
                                    memory_close, memory_size, no_map, no_unmap, options.get()));
  if (!tiff) throw FileError(path, "corrupt TIFF: " + messages.problem("unreadable header"));
  const auto width = field<uint32_t>(tiff.get(), TIFFTAG_IMAGEWIDTH);
  const auto height = field<uint32_t>(tiff.get(), TIFFTAG_IMAGELENGTH);
  check_pixel_count(width, height, path, max_pixels);
  const auto channels = field<uint16_t>(tiff.get(), TIFFTAG_SAMPLESPERPIXEL);
  const auto bits = field<uint16_t>(tiff.get(), TIFFTAG_BITSPERSAMPLE);
  const auto format = field<uint16_t>(tiff.get(), TIFFTAG_SAMPLEFORMAT);
  const auto photometric = field<uint16_t>(tiff.get(), TIFFTAG_PHOTOMETRIC);
  const auto planar = field<uint16_t>(tiff.get(), TIFFTAG_PLANARCONFIG);
  const bool gray = photometric == PHOTOMETRIC_MINISBLACK && (channels == 1 || channels == 2);
  const bool rgb = photometric == PHOTOMETRIC_RGB && (channels == 3 || channels == 4);
  int depth = -1;
  if (format == SAMPLEFORMAT_UINT && (bits == 8 || bits == 16)) depth = bits == 8 ? CV_8U : CV_16U;
  if (format == SAMPLEFORMAT_IEEEFP && bits == 32) depth = CV_32F;
  if ((gray || rgb) && planar == PLANARCONFIG_CONTIG && depth >= 0)
    return read_samples(tiff.get(), int(width), int(height), channels, depth, messages, path);
  if (bits > 8 || format == SAMPLEFORMAT_IEEEFP)
    throw FileError(path, "unsupported TIFF layout (" + std::to_string(channels) + " samples of " +
                              std::to_string(bits) + " bits, photometric " + std::to_string(photometric) +
                              ", planar " + std::to_string(planar) + "); save it as contiguous gray or RGB");
  return read_as_rgba(tiff.get(), int(width), int(height), messages, path);
}

void encode_tiff(const cv::Mat& pixels, const std::filesystem::path& path) {
  TiffMessages messages;
  const OpenOptions options = quiet_options(messages, 0);
  TiffHandle tiff(TIFFOpenExt(path.string().c_str(), "w", options.get()));
  auto failed = [&] { return std::runtime_error("TIFF encoder: " + messages.problem("libtiff failed")); };
  if (!tiff) throw failed();
  const bool float_samples = pixels.depth() == CV_32F;
  TIFFSetField(tiff.get(), TIFFTAG_IMAGEWIDTH, static_cast<uint32_t>(pixels.cols));
  TIFFSetField(tiff.get(), TIFFTAG_IMAGELENGTH, static_cast<uint32_t>(pixels.rows));
  TIFFSetField(tiff.get(), TIFFTAG_SAMPLESPERPIXEL, static_cast<uint16_t>(pixels.channels()));
  TIFFSetField(tiff.get(), TIFFTAG_BITSPERSAMPLE, static_cast<uint16_t>(8 * pixels.elemSize1()));
  TIFFSetField(tiff.get(), TIFFTAG_SAMPLEFORMAT, float_samples ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT);
  TIFFSetField(tiff.get(), TIFFTAG_PHOTOMETRIC, pixels.channels() == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tiff.get(), TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(tiff.get(), TIFFTAG_COMPRESSION, float_samples ? COMPRESSION_NONE : COMPRESSION_LZW);
  TIFFSetField(tiff.get(), TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tiff.get(), 0));
  for (int y = 0; y < pixels.rows; ++y)
    if (TIFFWriteScanline(tiff.get(), const_cast<unsigned char*>(pixels.ptr(y)), static_cast<uint32_t>(y), 0) < 0)
      throw failed();
  if (!TIFFFlush(tiff.get())) throw failed();
}

}  // namespace facesynth::detail
