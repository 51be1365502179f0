#include "image_decoders.h"

#include <facesynth/errors.h>

#include "jpeg_errors.h"

#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <jpeglib.h>
#include <png.h>
#include <string>

namespace facesynth::detail {
namespace {

// --- PNG ---------------------------------------------------------------------------------------------------
// libpng reports errors through a callback that must not return; it longjmps back to decode_png. Only plain
// data lives in the frames it jumps over.
struct PngSource {
  const unsigned char* data;
  size_t size;
  size_t position;
  char message[256];
};

void png_on_error(png_structp png, png_const_charp message) {
  auto* source = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(source->message, sizeof source->message, "%s", message);
  png_longjmp(png, 1);
}

void png_on_warning(png_structp, png_const_charp) {}  // benign (e.g. an unknown ancillary chunk): stay quiet

void png_on_read(png_structp png, png_bytep out, size_t count) {
  auto* source = static_cast<PngSource*>(png_get_io_ptr(png));
  if (count > source->size - source->position) png_error(png, "truncated (the file ends inside the image data)");
  std::memcpy(out, source->data + source->position, count);
  source->position += count;
}

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngReader() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

// --- JPEG --------------------------------------------------------------------------------------------------
// Level -1 is libjpeg's "corrupt data" warning (premature end of file, bad Huffman code...): libjpeg would fill
// the rest with gray and carry on; a damaged prototype must be refused instead. Trace levels are ignored.
void jpeg_on_message(j_common_ptr info, int level) {
  if (level < 0) jpeg_on_error(info);
}

struct JpegReader {
  jpeg_decompress_struct info{};
  ~JpegReader() { jpeg_destroy_decompress(&info); }
};

// --- EXR ---------------------------------------------------------------------------------------------------
uint32_t little_u32(const unsigned char* p) { return p[0] | p[1] << 8 | p[2] << 16 | uint32_t(p[3]) << 24; }
int32_t little_i32(const unsigned char* p) { return static_cast<int32_t>(little_u32(p)); }
uint64_t little_u64(const unsigned char* p) { return little_u32(p) | uint64_t(little_u32(p + 4)) << 32; }

std::string size_text(long long width, long long height) {
  return std::to_string(width) + " by " + std::to_string(height);
}

}  // namespace

void check_pixel_count(long long width, long long height, const std::filesystem::path& path, long long max_pixels) {
  if (width <= 0 || height <= 0)
    throw FileError(path, "header declares an empty image (" + size_text(width, height) + ")");
  if (width > max_pixels / height)
    throw FileError(path, "header declares " + size_text(width, height) + " pixels, over the limit of " +
                              std::to_string(max_pixels) + " pixels (refused before decoding)");
}

ImageFormat sniff_image_format(std::string_view bytes) {
  auto starts = [&](std::string_view signature) { return bytes.substr(0, signature.size()) == signature; };
  if (starts("\x89PNG\r\n\x1a\n")) return ImageFormat::kPng;
  if (starts("\xff\xd8\xff")) return ImageFormat::kJpeg;
  if (starts(std::string_view("II*\0", 4)) || starts(std::string_view("MM\0*", 4))) return ImageFormat::kTiff;
  if (starts("\x76\x2f\x31\x01")) return ImageFormat::kExr;
  return ImageFormat::kUnknown;
}

cv::Mat decode_png(std::string_view bytes, const std::filesystem::path& path, long long max_pixels) {
  PngSource source{reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), 0, {}};
  PngReader reader;
  reader.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &source, png_on_error, png_on_warning);
  if (reader.png) reader.info = png_create_info_struct(reader.png);
  if (!reader.png || !reader.info) throw FileError(path, "out of memory starting the PNG decoder");
  cv::Mat pixels;  // outlives the jump target, so a longjmp never skips its destructor
  if (setjmp(png_jmpbuf(reader.png))) throw FileError(path, std::string("corrupt PNG: ") + source.message);
  png_set_read_fn(reader.png, &source, png_on_read);
  png_set_user_limits(reader.png, 0x7fffffff, 0x7fffffff);  // our own pixel limit below is the binding one
  png_read_info(reader.png, reader.info);
  const png_uint_32 width = png_get_image_width(reader.png, reader.info);
  const png_uint_32 height = png_get_image_height(reader.png, reader.info);
  check_pixel_count(width, height, path, max_pixels);
  const int color = png_get_color_type(reader.png, reader.info);
  const int bit_depth = png_get_bit_depth(reader.png, reader.info);
  png_set_expand(reader.png);  // palette -> RGB, gray below 8 bits -> 8 bits, tRNS -> alpha
  png_set_strip_alpha(reader.png);
  if (bit_depth == 16) png_set_swap(reader.png);  // PNG is big-endian, cv::Mat native
  png_read_update_info(reader.png, reader.info);
  const int channels = png_get_channels(reader.png, reader.info);
  const int depth = png_get_bit_depth(reader.png, reader.info) == 16 ? CV_16U : CV_8U;
  if (channels != 1 && channels != 3)
    throw FileError(path, "unsupported PNG colour type " + std::to_string(color));
  pixels.create(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(depth, channels));
  for (int pass = png_set_interlace_handling(reader.png); pass > 0; --pass)
    for (int y = 0; y < pixels.rows; ++y) png_read_row(reader.png, pixels.ptr<png_byte>(y), nullptr);
  png_read_end(reader.png, nullptr);  // checks the rest of the stream, through IEND
  return pixels;
}

cv::Mat decode_jpeg(std::string_view bytes, const std::filesystem::path& path, long long max_pixels) {
  JpegErrors errors{};
  JpegReader reader;
  reader.info.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = jpeg_on_error;
  errors.manager.emit_message = jpeg_on_message;
  cv::Mat pixels;  // outlives the jump target
  if (setjmp(errors.jump)) throw FileError(path, std::string("corrupt JPEG: ") + errors.message);
  jpeg_create_decompress(&reader.info);
  jpeg_mem_src(&reader.info, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&reader.info, TRUE);
  check_pixel_count(reader.info.image_width, reader.info.image_height, path, max_pixels);
  const bool gray = reader.info.jpeg_color_space == JCS_GRAYSCALE;
  if (!gray && reader.info.jpeg_color_space != JCS_YCbCr && reader.info.jpeg_color_space != JCS_RGB)
    throw FileError(path, "unsupported JPEG colour space (CMYK or YCCK); save it as RGB");
  reader.info.out_color_space = gray ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_start_decompress(&reader.info);
  pixels.create(static_cast<int>(reader.info.output_height), static_cast<int>(reader.info.output_width),
                gray ? CV_8UC1 : CV_8UC3);
  while (reader.info.output_scanline < reader.info.output_height) {
    JSAMPROW row = pixels.ptr<JSAMPLE>(static_cast<int>(reader.info.output_scanline));
    jpeg_read_scanlines(&reader.info, &row, 1);
  }
  jpeg_finish_decompress(&reader.info);  // reads through EOI: a file cut after the last scan line still fails
  return pixels;
}

void check_exr_header(std::string_view bytes, const std::filesystem::path& path, long long max_pixels) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t size = bytes.size();
  auto truncated = [&](const std::string& where) { return FileError(path, "truncated EXR (ends inside " + where + ")"); };
  if (size < 8) throw truncated("the header");
  const uint32_t flags = little_u32(data + 4);
  const bool single_part_scanlines = (flags & 0x1e00) == 0;  // not tiled, deep or multi-part
  size_t position = 8;
  bool have_window = false;
  long long width = 0, height = 0;
  int compression = 0;
  while (true) {
    if (position >= size) throw truncated("the header");
    if (data[position] == 0) { ++position; break; }  // the header's terminating empty name
    const void* name_end = std::memchr(data + position, 0, size - position);
    if (!name_end) throw truncated("the header");
    const std::string name(reinterpret_cast<const char*>(data + position));
    position = static_cast<const unsigned char*>(name_end) - data + 1;
    const void* type_end = std::memchr(data + position, 0, size - position);
    if (!type_end) throw truncated("the header");
    position = static_cast<const unsigned char*>(type_end) - data + 1;
    if (size - position < 4) throw truncated("the header");
    const uint32_t length = little_u32(data + position);
    position += 4;
    if (length > size - position) throw truncated("attribute '" + name + "'");
    if (name == "dataWindow" && length == 16) {
      const long long x0 = little_i32(data + position), y0 = little_i32(data + position + 4);
      const long long x1 = little_i32(data + position + 8), y1 = little_i32(data + position + 12);
      width = x1 - x0 + 1;
      height = y1 - y0 + 1;
      have_window = true;
    } else if (name == "compression" && length == 1) {
      compression = data[position];
    }
    position += length;
  }
  if (!have_window) throw FileError(path, "EXR header has no dataWindow");
  check_pixel_count(width, height, path, max_pixels);
  if (!single_part_scanlines) return;
  static const int kLinesPerChunk[] = {1, 1, 1, 16, 32, 16, 32, 32, 32, 256};
  if (compression < 0 || compression > 9) throw FileError(path, "unknown EXR compression " + std::to_string(compression));
  const long long chunks = (height + kLinesPerChunk[compression] - 1) / kLinesPerChunk[compression];
  if (static_cast<unsigned long long>(chunks) > (size - position) / 8) throw truncated("the offset table");
  for (long long i = 0; i < chunks; ++i) {
    const uint64_t offset = little_u64(data + position + 8 * i);
    if (offset > size || size - offset < 8) throw truncated("the pixel data");
    const uint64_t chunk_bytes = little_u32(data + offset + 4);
    if (chunk_bytes > size - offset - 8) throw truncated("the pixel data");
  }
}

}  // namespace facesynth::detail
