#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/file_io.h>
#include <facesynth/prototype_set.h>

#include "test_support.h"

namespace facesynth {
namespace {

namespace fs = std::filesystem;

Points triangle_points(double shift) {
  Points p(5, 2);
  p << 10 + shift, 10, 50, 12, 30, 40, 20, 30 + shift, 45, 35;
  return p;
}

void add_prototype(const fs::path& folder, const std::string& stem, const Points& points, int channels = 3,
                   int depth = CV_8U, cv::Size size = {64, 48}) {
  write_image(folder / (stem + (depth == CV_32F ? ".exr" : ".png")), cv::Mat(size, CV_32FC(channels), cv::Scalar::all(0.5)), depth);
  if (points.rows() > 0) write_pts(folder / (stem + ".pts"), points);
}

template <typename Error>
void expect_error(const fs::path& folder, const std::string& fragment, const PrototypeSetOptions& options = {}) {
  try {
    load_prototype_set(folder, options);
    FAIL() << "loaded; expected: " << fragment;
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

TEST(PrototypeSet, LoadsSortedWithTheFirstAsNeutral) {
  testing::TemporaryFolder folder;
  add_prototype(folder.path(), "b-smile", triangle_points(1));
  add_prototype(folder.path(), "a-neutral", triangle_points(0));
  add_prototype(folder.path(), "c-frown", triangle_points(2));
  const PrototypeSet set = load_prototype_set(folder.path());
  ASSERT_EQ(set.prototypes.size(), 3u);
  EXPECT_EQ(set.prototypes[0].name, "a-neutral");
  EXPECT_EQ(set.neutral().name, "a-neutral");
  EXPECT_EQ(set.point_count(), 5);
  EXPECT_EQ(set.prototypes[1].points, triangle_points(1));
  EXPECT_FALSE(set.prototypes[1].points_detected);
  PrototypeSetOptions options;
  options.neutral = "c-frown";
  EXPECT_EQ(load_prototype_set(folder.path(), options).neutral().name, "c-frown");
}

TEST(PrototypeSet, ReadsPrototypesJson) {
  testing::TemporaryFolder folder;
  add_prototype(folder.path(), "a", triangle_points(0));
  add_prototype(folder.path(), "b", triangle_points(1));
  write_file_atomically(folder.path() / "prototypes.json",
                        R"({"neutral": "b", "point_names": ["p0","p1","p2","p3","p4"],
                            "symmetric_pairs": [[0, 1], [3, 4]], "feature_lines": [[0, 2, 1]]})");
  const PrototypeSet set = load_prototype_set(folder.path());
  EXPECT_EQ(set.neutral().name, "b");
  EXPECT_EQ(set.metadata.point_names[4], "p4");
  ASSERT_EQ(set.metadata.symmetric_pairs.size(), 2u);
  EXPECT_EQ(set.metadata.symmetric_pairs[1], std::make_pair(3, 4));
  EXPECT_EQ(set.metadata.feature_lines[0], (std::vector<int>{0, 2, 1}));
}

TEST(PrototypeSet, RejectsBadPrototypesJson) {
  const std::pair<const char*, const char*> cases[] = {
      {"{", "not valid JSON"},
      {"[1]", "JSON object"},
      {R"({"neutrall": "a"})", "unknown key 'neutrall'"},
      {R"({"neutral": 3})", "'neutral'"},
      {R"({"neutral": "zzz"})", "'zzz' is not one of"},
      {R"({"point_names": ["x"]})", "5 strings"},
      {R"({"symmetric_pairs": [[0, 5]]})", "[0, 5)"},
      {R"({"symmetric_pairs": [[0, 1], [1, 2]]})", "one pair only"},
      {R"({"symmetric_pairs": [[0, 0]]})", "one pair only"},
      {R"({"feature_lines": [[1]]})", "at least 2"},
      {R"({"feature_lines": [[1, -1]]})", "[0, 5)"},
  };
  for (const auto& [text, fragment] : cases) {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", triangle_points(1));
    write_file_atomically(folder.path() / "prototypes.json", text);
    if (std::string(fragment).find("is not one of") != std::string::npos)
      expect_error<InvalidArgument>(folder.path(), fragment);
    else
      expect_error<FileError>(folder.path(), fragment);
  }
}

TEST(PrototypeSet, RejectsInconsistentSetsNamingTheFile) {
  expect_error<FileError>("/nonexistent-set", "no such folder");
  {
    testing::TemporaryFolder folder;
    expect_error<InvalidArgument>(folder.path(), "found 0");
    add_prototype(folder.path(), "a", triangle_points(0));
    expect_error<InvalidArgument>(folder.path(), "found 1");
  }
  {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", triangle_points(1).topRows(4));
    expect_error<InvalidArgument>(folder.path(), "b.pts: has 4 points, but a has 5");
  }
  {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", triangle_points(1), 1);
    expect_error<InvalidArgument>(folder.path(), "channels");
  }
  {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", triangle_points(1), 3, CV_16U);
    expect_error<InvalidArgument>(folder.path(), "cannot be mixed");
  }
  {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", Points());
    PrototypeSetOptions no_detection;
    no_detection.detect_missing_landmarks = false;
    expect_error<FileError>(folder.path(), "b.pts: missing", no_detection);
  }
  const std::pair<Points, const char*> bad_points[] = {
      {(Points(5, 2) << 1, 1, 2, 2, 3, 3, 4, 4, 5, 5).finished(), "collinear"},
      {(Points(5, 2) << 3, 3, 3, 3, 3, 3, 3, 3, 3, 3).finished(), "same position"},
      {(Points(5, 2) << 1, 1, 900, 1, 3, 9, 4, 4, 5, 1).finished(), "far outside"},
  };
  for (const auto& [points, fragment] : bad_points) {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", points);
    expect_error<InvalidArgument>(folder.path(), fragment);
  }
  {
    testing::TemporaryFolder folder;
    add_prototype(folder.path(), "a", triangle_points(0));
    add_prototype(folder.path(), "b", triangle_points(1));
    write_file_atomically(folder.path() / "b.pts", "version: 1\nn_points: 5\n{\n1 2\n}\n");
    expect_error<FileError>(folder.path(), "b.pts");
  }
}

TEST(PrototypeSet, AcceptsCoincidentPointsAsDlibWritesThem) {
  testing::TemporaryFolder folder;
  add_prototype(folder.path(), "a", triangle_points(0));
  Points closed_mouth = triangle_points(1);
  closed_mouth.row(4) = closed_mouth.row(3);
  add_prototype(folder.path(), "b", closed_mouth);
  EXPECT_EQ(load_prototype_set(folder.path()).prototypes[1].points, closed_mouth);
}

TEST(PrototypeSet, DetectsMissingPointsWithDlibWithoutWritingToTheFolder) {
  testing::TemporaryFolder folder;
  const auto faces = testing::sample_faces();
  fs::copy_file(faces[0], folder.path() / faces[0].filename());
  fs::copy_file(faces[1], folder.path() / faces[1].filename());
  const PrototypeSet set = load_prototype_set(folder.path());
  ASSERT_EQ(set.prototypes.size(), 2u);
  EXPECT_EQ(set.point_count(), 68);
  EXPECT_TRUE(set.prototypes[0].points_detected);
  EXPECT_EQ(set.metadata.symmetric_pairs, dlib68_symmetric_pairs());  // 68-point defaults
  EXPECT_EQ(std::distance(fs::directory_iterator(folder.path()), {}), 2);
}

}  // namespace
}  // namespace facesynth
