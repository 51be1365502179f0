// PNG and JPEG encoders over libpng and libjpeg (TIFF and EXR: tiff_codec.cpp, exr_codec.cpp). Both codecs
// report errors through callbacks that must not return; they longjmp back here, over plain data only.
#include "image_encoders.h"

#include "jpeg_errors.h"

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <jpeglib.h>
#include <memory>
#include <png.h>
#include <stdexcept>
#include <string>

namespace facesynth::detail {
namespace {

struct FileClose {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using File = std::unique_ptr<std::FILE, FileClose>;

File open_for_writing(const std::filesystem::path& path) {
  File file(std::fopen(path.string().c_str(), "wb"));
  if (!file) throw std::runtime_error(std::string("cannot create the file: ") + std::strerror(errno));
  return file;
}

// Flushes and closes, so a full disk surfaces here rather than as a silently short file.
void close_checked(File file) {
  const bool written = std::fflush(file.get()) == 0 && !std::ferror(file.get());
  if (std::fclose(file.release()) != 0 || !written)
    throw std::runtime_error("the file could not be written whole (disk full?)");
}

struct PngErrors {
  char message[256];
};

void png_on_error(png_structp png, png_const_charp message) {
  auto* errors = static_cast<PngErrors*>(png_get_error_ptr(png));
  std::snprintf(errors->message, sizeof errors->message, "%s", message);
  png_longjmp(png, 1);
}

void png_on_warning(png_structp, png_const_charp) {}

struct PngWriter {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWriter() { png_destroy_write_struct(&png, info ? &info : nullptr); }
};

void jpeg_on_message(j_common_ptr, int) {}

struct JpegWriter {
  jpeg_compress_struct info{};
  ~JpegWriter() { jpeg_destroy_compress(&info); }
};

}  // namespace

void encode_png(const cv::Mat& pixels, const std::filesystem::path& path) {
  File file = open_for_writing(path);
  PngErrors errors{};
  PngWriter writer;
  writer.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &errors, png_on_error, png_on_warning);
  if (writer.png) writer.info = png_create_info_struct(writer.png);
  if (!writer.png || !writer.info) throw std::runtime_error("out of memory starting the PNG encoder");
  if (setjmp(png_jmpbuf(writer.png))) throw std::runtime_error(std::string("PNG encoder: ") + errors.message);
  png_init_io(writer.png, file.get());
  png_set_compression_level(writer.png, 1);
  png_set_IHDR(writer.png, writer.info, static_cast<png_uint_32>(pixels.cols), static_cast<png_uint_32>(pixels.rows),
               pixels.depth() == CV_16U ? 16 : 8, pixels.channels() == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(writer.png, writer.info);
  if (pixels.depth() == CV_16U) png_set_swap(writer.png);  // cv::Mat is native-endian, PNG big-endian
  for (int y = 0; y < pixels.rows; ++y) png_write_row(writer.png, pixels.ptr<png_byte>(y));
  png_write_end(writer.png, nullptr);
  close_checked(std::move(file));
}

void encode_jpeg(const cv::Mat& pixels, const std::filesystem::path& path) {
  File file = open_for_writing(path);
  JpegErrors errors{};
  JpegWriter writer;
  writer.info.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = jpeg_on_error;
  errors.manager.emit_message = jpeg_on_message;
  if (setjmp(errors.jump)) throw std::runtime_error(std::string("JPEG encoder: ") + errors.message);
  jpeg_create_compress(&writer.info);
  jpeg_stdio_dest(&writer.info, file.get());
  writer.info.image_width = static_cast<JDIMENSION>(pixels.cols);
  writer.info.image_height = static_cast<JDIMENSION>(pixels.rows);
  writer.info.input_components = pixels.channels();
  writer.info.in_color_space = pixels.channels() == 3 ? JCS_RGB : JCS_GRAYSCALE;
  jpeg_set_defaults(&writer.info);
  jpeg_set_quality(&writer.info, 95, TRUE);
  jpeg_start_compress(&writer.info, TRUE);
  while (writer.info.next_scanline < writer.info.image_height) {
    JSAMPROW row = const_cast<JSAMPLE*>(pixels.ptr<JSAMPLE>(static_cast<int>(writer.info.next_scanline)));
    jpeg_write_scanlines(&writer.info, &row, 1);
  }
  jpeg_finish_compress(&writer.info);
  close_checked(std::move(file));
}

}  // namespace facesynth::detail
