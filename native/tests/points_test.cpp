#include <facesynth/errors.h>
#include <facesynth/points.h>

#include "test_support.h"

namespace facesynth {
namespace {

void expect_file_error(const std::string& text, const std::string& fragment) {
  try {
    parse_pts(text, "face.pts");
    FAIL() << "accepted: " << text;
  } catch (const FileError& error) {
    const std::string message = error.what();
    EXPECT_EQ(message.rfind("face.pts: ", 0), 0u) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

TEST(Pts, ParsesTheIbugFormat) {
  const Points p = parse_pts("version: 1\r\nn_points:  3\r\n{\r\n1 2\r\n3.5 -4e1\r\n\r\n+5 6\r\n}\r\n", "x.pts");
  ASSERT_EQ(p.rows(), 3);
  EXPECT_EQ(p(1, 0), 3.5);
  EXPECT_EQ(p(1, 1), -40.0);
  EXPECT_EQ(p(2, 0), 5.0);
}

TEST(Pts, RoundTripsExactly) {
  Points p(4, 2);
  p << 0.1, 1.0 / 3, 1e-7, 12345.678, -2.5, 7, 1e10, 0;
  EXPECT_EQ(parse_pts(format_pts(p), "p.pts"), p);
  testing::TemporaryFolder folder;
  write_pts(folder.path() / "a.pts", p);
  EXPECT_EQ(read_pts(folder.path() / "a.pts"), p);
}

TEST(Pts, RejectsMalformedFilesNamingTheLine) {
  expect_file_error("", "version");
  expect_file_error("version: 2\nn_points: 1\n{\n1 2\n}\n", "version");
  expect_file_error("version: 1\nn_points: x\n{\n1 2\n}\n", "n_points");
  expect_file_error("version: 1\nn_points: 0\n{\n}\n", "n_points");
  expect_file_error("version: 1\nn_points: 99999999\n{\n1 2\n}\n", "n_points");
  expect_file_error("version: 1\nn_points: 2\n{\n1 2\n}\n", "holds 1 point lines");
  expect_file_error("version: 1\nn_points: 1\n{\n1 2\n3 4\n", "'}'");
  expect_file_error("version: 1\nn_points: 1\nx\n1 2\n}\n", "'{'");
  expect_file_error("version: 1\nn_points: 1\n{\n1 2\n", "holds 0 point lines");
  expect_file_error("version: 1\nn_points: 1\n{\n1\n}\n", "line 4");
  expect_file_error("version: 1\nn_points: 1\n{\n1 2 3\n}\n", "two numbers");
  expect_file_error("version: 1\nn_points: 1\n{\nnan 2\n}\n", "finite");
  expect_file_error("version: 1\nn_points: 1\n{\n1 inf\n}\n", "finite");
  expect_file_error("version: 1\nn_points: 1\n{\n1e999 2\n}\n", "two numbers");
}

TEST(Pts, ReportsMissingFilesAndRefusesNonFiniteWrites) {
  EXPECT_THROW(read_pts("/nonexistent/face.pts"), FileError);
  Points p(1, 2);
  p << std::nan(""), 1;
  testing::TemporaryFolder folder;
  EXPECT_THROW(write_pts(folder.path() / "bad.pts", p), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "bad.pts"));
}

}  // namespace
}  // namespace facesynth
