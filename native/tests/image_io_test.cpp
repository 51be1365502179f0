#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>

#include <fstream>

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

void expect_file_error(const std::filesystem::path& path) {
  try {
    read_image(path);
    FAIL() << "read " << path;
  } catch (const FileError& error) {
    EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
  }
}

TEST(ImageIo, NamesTheFileForMissingTruncatedCorruptAndHugeImages) {
  testing::TemporaryFolder folder;
  expect_file_error(folder.path() / "missing.png");
  write_file_atomically(folder.path() / "text.png", "this is not a picture");
  expect_file_error(folder.path() / "text.png");
  const std::string jpeg = read_file(testing::sample_faces().front(), 1 << 24);
  write_file_atomically(folder.path() / "truncated.jpg", jpeg.substr(0, 200));
  expect_file_error(folder.path() / "truncated.jpg");
  // A PNG header declaring 100000 by 100000 pixels: refused from the header, before 30 GB are allocated.
  write_image(folder.path() / "small.png", ramp({8, 8}, 1, 0, 1));
  std::string png = read_file(folder.path() / "small.png", 1 << 20);
  const unsigned char huge[8] = {0x00, 0x01, 0x86, 0xA0, 0x00, 0x01, 0x86, 0xA0};
  png.replace(16, 8, reinterpret_cast<const char*>(huge), 8);
  write_file_atomically(folder.path() / "huge.png", png);
  expect_file_error(folder.path() / "huge.png");
  expect_file_error(folder.path());
}

TEST(ImageIo, RefusesUnwritableRequests) {
  testing::TemporaryFolder folder;
  const cv::Mat image = ramp({8, 8}, 3, 0, 1);
  EXPECT_THROW(write_image(folder.path() / "x.bmp", image), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "x.exr", image, CV_8U), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "x.png", image, CV_32F), InvalidArgument);
  EXPECT_THROW(write_image(folder.path() / "missing" / "x.png", image), FileError);
  EXPECT_THROW(write_image(folder.path() / "x.png", cv::Mat(4, 4, CV_8UC3)), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
