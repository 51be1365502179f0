#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <tiffio.h>
#include <tuple>
#include <vector>
#include <zlib.h>

#include "test_support.h"

namespace facesynth {
namespace {

cv::Mat ramp(cv::Size size, int channels, float low, float high) {
  cv::Mat image(size, CV_32FC(channels));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      for (int c = 0; c < channels; ++c)
        image.ptr<float>(y)[x * channels + c] = low + (high - low) * float(x + y * c) / float(size.width + size.height * c);
  return image;
}

TEST(ImageIo, RoundTripsEveryFormatAtItsPrecision) {
  testing::TemporaryFolder folder;
  const cv::Mat rgb = ramp({37, 23}, 3, 0, 1), gray = ramp({37, 23}, 1, 0, 1);
  struct Case { const char* name; int depth; double tolerance; };
  for (const Case& c : {Case{"a.png", CV_8U, 0.5 / 255}, Case{"b.png", CV_16U, 0.5 / 65535},
                        Case{"c.tif", CV_16U, 0.5 / 65535}, Case{"d.tif", CV_32F, 0}, Case{"e.exr", CV_32F, 0}}) {
    for (const cv::Mat& image : {rgb, gray}) {
      const auto path = folder.path() / c.name;
      write_image(path, image, c.depth);
      const ImageFile file = read_image(path);
      EXPECT_EQ(file.source_depth, c.depth) << c.name;
      ASSERT_EQ(file.pixels.channels(), image.channels()) << c.name;
      EXPECT_LE(testing::max_abs_difference(file.pixels, image), c.tolerance + 1e-7) << c.name;
    }
  }
  write_image(folder.path() / "f.jpg", rgb);
  EXPECT_LT(testing::max_abs_difference(read_image(folder.path() / "f.jpg").pixels, rgb), 0.1);
}

TEST(ImageIo, FloatFormatsKeepValuesOutsideTheUnitRange) {
  testing::TemporaryFolder folder;
  const cv::Mat displacement = ramp({16, 16}, 1, -3.5f, 12.25f);
  write_image(folder.path() / "d.exr", displacement, CV_32F);
  write_image(folder.path() / "d.tif", displacement, CV_32F);
  EXPECT_EQ(testing::max_abs_difference(read_image(folder.path() / "d.exr").pixels, displacement), 0.0);
  EXPECT_EQ(testing::max_abs_difference(read_image(folder.path() / "d.tif").pixels, displacement), 0.0);
}

TEST(ImageIo, ReadsTheSampleFacesAsRgb) {
  const ImageFile file = read_image(testing::sample_faces().front());
  EXPECT_EQ(file.pixels.size(), cv::Size(720, 576));
  EXPECT_EQ(file.pixels.type(), CV_32FC3);
  EXPECT_EQ(file.source_depth, CV_8U);
}

// read_image must refuse `path` with a FileError naming the file and saying `problem`.
void expect_file_error(const std::filesystem::path& path, const std::string& problem) {
  try {
    read_image(path);
    ADD_FAILURE() << "read " << path;
  } catch (const FileError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(problem), std::string::npos) << message << " (expected: " << problem << ")";
  }
}

void put_big_endian(std::string& bytes, size_t at, uint32_t value, int count) {
  for (int i = 0; i < count; ++i) bytes[at + i] = static_cast<char>(value >> 8 * (count - 1 - i));
}
void put_little_endian(std::string& bytes, size_t at, uint32_t value, int count) {
  for (int i = 0; i < count; ++i) bytes[at + i] = static_cast<char>(value >> 8 * i);
}

// Damages a file in place: the first `count` bytes from `at` inverted.
std::string flipped(std::string bytes, size_t at, size_t count) {
  for (size_t i = at; i < at + count && i < bytes.size(); ++i) bytes[i] = static_cast<char>(~bytes[i]);
  return bytes;
}

TEST(ImageIo, NamesTheFileForMissingTruncatedCorruptAndHugeImages) {
  testing::TemporaryFolder folder;
  const auto file = [&](const std::string& name, const std::string& bytes) {
    write_file_atomically(folder.path() / name, bytes);
    return folder.path() / name;
  };
  const cv::Mat image = ramp({64, 48}, 3, 0, 1);
  std::string png, jpeg, exr, tiff;
  for (auto [name, bytes, depth] : {std::tuple{"a.png", &png, CV_8U}, std::tuple{"a.jpg", &jpeg, CV_8U},
                                    std::tuple{"a.exr", &exr, CV_32F}, std::tuple{"a.tif", &tiff, CV_8U}}) {
    write_image(folder.path() / name, image, depth);
    *bytes = read_file(folder.path() / name, 1 << 24);
  }
  const std::string photo = read_file(testing::sample_faces().front(), 1 << 24);

  expect_file_error(folder.path() / "missing.png", "no such file");
  expect_file_error(folder.path(), "not a regular file");
  expect_file_error(file("empty.png", ""), "empty file");
  expect_file_error(file("text.png", "this is not a picture"), "not a PNG, JPEG, TIFF or EXR image");
  // Truncated: libjpeg alone would fill the missing rows with gray and succeed.
  expect_file_error(file("cut.jpg", photo.substr(0, photo.size() / 2)), "Premature end of JPEG file");
  expect_file_error(file("cut-header.jpg", photo.substr(0, 200)), "corrupt JPEG");
  expect_file_error(file("cut.png", png.substr(0, png.size() / 2)), "truncated");
  expect_file_error(file("cut.exr", exr.substr(0, exr.size() - 10)), "truncated EXR");
  expect_file_error(file("cut-header.exr", exr.substr(0, 40)), "truncated EXR");
  // Corrupt: checksums (zlib and CRC in PNG) or the entropy-coded data (JPEG) give it away.
  expect_file_error(file("bad.png", flipped(png, png.size() / 2, 16)), "corrupt PNG");
  expect_file_error(file("bad.jpg", flipped(photo, photo.size() / 2, 64)), "corrupt JPEG");

  // Headers declaring 100000 by 100000 pixels: refused from the header, before 30 GB are allocated.
  std::string huge_png = png;
  put_big_endian(huge_png, 16, 100000, 4);
  put_big_endian(huge_png, 20, 100000, 4);
  const uLong crc = crc32(crc32(0, nullptr, 0), reinterpret_cast<const Bytef*>(huge_png.data() + 12), 17);
  put_big_endian(huge_png, 29, static_cast<uint32_t>(crc), 4);  // a valid IHDR, so only the size is wrong
  expect_file_error(file("huge.png", huge_png), "header declares 100000 by 100000 pixels");
  std::string huge_jpeg = jpeg;
  const size_t sof = huge_jpeg.find("\xff\xc0");
  ASSERT_NE(sof, std::string::npos);
  put_big_endian(huge_jpeg, sof + 5, 60000, 2);
  put_big_endian(huge_jpeg, sof + 7, 60000, 2);
  expect_file_error(file("huge.jpg", huge_jpeg), "header declares 60000 by 60000 pixels");
  std::string huge_exr = exr;
  const size_t window = huge_exr.find("dataWindow");
  ASSERT_NE(window, std::string::npos);
  put_little_endian(huge_exr, window + 11 + 6 + 4 + 8, 99999, 4);   // xMax
  put_little_endian(huge_exr, window + 11 + 6 + 4 + 12, 99999, 4);  // yMax
  expect_file_error(file("huge.exr", huge_exr), "header declares 100000 by 100000 pixels");
  // TIFF: libtiff reads the header, facesynth checks the same limit.
  write_image(folder.path() / "big.tif", cv::Mat(2, 70000, CV_32FC1, 0.5f), CV_8U);
  std::string huge_tiff = read_file(folder.path() / "big.tif", 1 << 24);
  const std::string width_tag("\x00\x01\x04\x00", 4);  // ImageWidth, type LONG (little-endian file)
  const std::string height_tag("\x01\x01\x03\x00", 4);  // ImageLength, type SHORT
  const size_t height_at = huge_tiff.find(height_tag);
  ASSERT_NE(height_at, std::string::npos);
  huge_tiff[height_at + 2] = 4;  // now LONG
  put_little_endian(huge_tiff, height_at + 8, 70000, 4);
  ASSERT_NE(huge_tiff.find(width_tag), std::string::npos);
  expect_file_error(file("huge.tif", huge_tiff), "header declares 70000 by 70000 pixels, over the limit of 268435456");
  expect_file_error(file("cut.tif", tiff.substr(0, tiff.size() / 2)), "corrupt TIFF");
  expect_file_error(file("cut-header.tif", tiff.substr(0, 6)), "corrupt TIFF");
}

// TIFFs as other programs write them, through libtiff itself: 16-bit RGB in tiles, a palette, CMYK.
TEST(ImageIo, ReadsTiledPalettedAndCmykTiffs) {
  testing::TemporaryFolder folder;
  const auto write = [&](const std::string& name, uint16_t photometric, uint16_t channels, uint16_t bits,
                         bool tiled, const std::vector<unsigned char>& bytes) {
    const auto path = folder.path() / name;
    TIFF* tiff = TIFFOpen(path.string().c_str(), "w");
    TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, 20u);
    TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, 18u);
    TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, channels);
    TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, bits);
    TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, photometric);
    TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    std::vector<uint16_t> map(256, 0);
    for (int i = 0; i < 256; ++i) map[i] = static_cast<uint16_t>(257 * (255 - i));
    if (photometric == PHOTOMETRIC_PALETTE) TIFFSetField(tiff, TIFFTAG_COLORMAP, map.data(), map.data(), map.data());
    const size_t row_bytes = 20 * channels * bits / 8;
    if (tiled) {  // 16 by 16 tiles: the right and bottom ones are partly outside the image
      TIFFSetField(tiff, TIFFTAG_TILEWIDTH, 16u);
      TIFFSetField(tiff, TIFFTAG_TILELENGTH, 16u);
      std::vector<unsigned char> tile(TIFFTileSize(tiff));
      const size_t pixel_bytes = channels * bits / 8;
      for (uint32_t y0 = 0; y0 < 18; y0 += 16)
        for (uint32_t x0 = 0; x0 < 20; x0 += 16) {
          std::fill(tile.begin(), tile.end(), 0);
          for (uint32_t y = y0; y < std::min(18u, y0 + 16); ++y)
            for (uint32_t x = x0; x < std::min(20u, x0 + 16); ++x)
              std::copy_n(&bytes[y * row_bytes + x * pixel_bytes], pixel_bytes,
                          &tile[((y - y0) * 16 + (x - x0)) * pixel_bytes]);
          TIFFWriteTile(tiff, tile.data(), x0, y0, 0, 0);
        }
    } else {
      for (uint32_t y = 0; y < 18; ++y) TIFFWriteScanline(tiff, const_cast<unsigned char*>(&bytes[y * row_bytes]), y, 0);
    }
    TIFFClose(tiff);
    return read_image(path);
  };
  std::vector<unsigned char> rgb16(18 * 20 * 6);
  for (size_t i = 0; i < rgb16.size() / 2; ++i) {
    const uint16_t value = static_cast<uint16_t>(i * 97);
    std::memcpy(&rgb16[2 * i], &value, 2);
  }
  const ImageFile tiled = write("tiled.tif", PHOTOMETRIC_RGB, 3, 16, true, rgb16);
  ASSERT_EQ(tiled.source_depth, CV_16U);
  ASSERT_EQ(tiled.pixels.size(), cv::Size(20, 18));
  for (int y : {0, 17})
    for (int x : {0, 15, 16, 19})
      for (int c = 0; c < 3; ++c)
        EXPECT_FLOAT_EQ(tiled.pixels.at<cv::Vec3f>(y, x)[c], static_cast<uint16_t>(((y * 20 + x) * 3 + c) * 97) / 65535.0f);
  std::vector<unsigned char> indices(18 * 20);
  for (size_t i = 0; i < indices.size(); ++i) indices[i] = static_cast<unsigned char>(i % 200);
  const ImageFile palette = write("palette.tif", PHOTOMETRIC_PALETTE, 1, 8, false, indices);
  ASSERT_EQ(palette.pixels.channels(), 3);
  EXPECT_FLOAT_EQ(palette.pixels.at<cv::Vec3f>(2, 5)[1], (255 - (2 * 20 + 5)) / 255.0f);
  const std::vector<unsigned char> cmyk(18 * 20 * 4, 0);  // no ink: white
  const ImageFile separated = write("cmyk.tif", PHOTOMETRIC_SEPARATED, 4, 8, false, cmyk);
  EXPECT_FLOAT_EQ(separated.pixels.at<cv::Vec3f>(3, 3)[0], 1.0f);
}

TEST(ImageIo, ReadsPalettedAndGrayAlphaPngs) {
  // Hand-made 2 by 1 PNGs, as other programs write them: a palette image and gray + alpha.
  testing::TemporaryFolder folder;
  auto chunk = [](const std::string& type, const std::string& data) {
    std::string out(4, '\0');
    put_big_endian(out, 0, static_cast<uint32_t>(data.size()), 4);
    out += type + data + std::string(4, '\0');
    const uLong crc = crc32(crc32(0, nullptr, 0), reinterpret_cast<const Bytef*>(out.data() + 4), 4 + data.size());
    put_big_endian(out, out.size() - 4, static_cast<uint32_t>(crc), 4);
    return out;
  };
  auto png = [&](int color_type, const std::string& extra, const std::string& row) {
    std::string header(13, '\0');
    put_big_endian(header, 0, 2, 4);
    put_big_endian(header, 4, 1, 4);
    header[8] = 8;
    header[9] = static_cast<char>(color_type);
    std::string raw = std::string(1, '\0') + row;  // filter type 0
    uLongf size = compressBound(raw.size());
    std::string packed(size, '\0');
    compress(reinterpret_cast<Bytef*>(packed.data()), &size, reinterpret_cast<const Bytef*>(raw.data()), raw.size());
    packed.resize(size);
    return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", header) + extra + chunk("IDAT", packed) +
           chunk("IEND", "");
  };
  write_file_atomically(folder.path() / "palette.png",
                        png(3, chunk("PLTE", std::string("\xff\x00\x00\x00\x00\xff", 6)), std::string("\x01\x00", 2)));
  const ImageFile palette = read_image(folder.path() / "palette.png");
  ASSERT_EQ(palette.pixels.type(), CV_32FC3);
  EXPECT_EQ(palette.pixels.at<cv::Vec3f>(0, 0), cv::Vec3f(0, 0, 1));  // RGB order
  EXPECT_EQ(palette.pixels.at<cv::Vec3f>(0, 1), cv::Vec3f(1, 0, 0));
  write_file_atomically(folder.path() / "gray-alpha.png", png(4, "", std::string("\x33\xff\xcc\x00", 4)));
  const ImageFile gray = read_image(folder.path() / "gray-alpha.png");
  ASSERT_EQ(gray.pixels.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(gray.pixels.at<float>(0, 0), 0x33 / 255.0f);
  EXPECT_FLOAT_EQ(gray.pixels.at<float>(0, 1), 0xcc / 255.0f);
}

TEST(ImageIo, RefusesUnwritableRequests) {
  testing::TemporaryFolder folder;
  const cv::Mat image = ramp({8, 8}, 3, 0, 1);
  EXPECT_THROW(write_image(folder.path() / "x.bmp", image), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "x.exr", image, CV_8U), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "x.png", image, CV_32F), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "missing" / "x.png", image), FileError);
  EXPECT_THROW(write_image(folder.path() / "x.png", cv::Mat(4, 4, CV_8UC3)), InvalidArgument);
  // An encoder's failure (libjpeg's largest side is 65500) names the file asked for, not the atomic write's
  // temporary, and leaves nothing behind.
  try {
    write_image(folder.path() / "wide.jpg", cv::Mat(1, 70000, CV_32FC1, 0.5f));
    ADD_FAILURE() << "a 70000-wide JPEG was written";
  } catch (const FileError& failure) {
    EXPECT_EQ(failure.path(), folder.path() / "wide.jpg");
    EXPECT_NE(std::string(failure.what()).find("JPEG encoder"), std::string::npos) << failure.what();
    EXPECT_EQ(std::string(failure.what()).find(".facesynth-"), std::string::npos) << failure.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(folder.path()));
}

}  // namespace
}  // namespace facesynth
