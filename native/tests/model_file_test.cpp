#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/model_file.h>

#include <cstring>

#include "test_support.h"

namespace facesynth {
namespace {

// A small but complete model, built from synthetic motion so the file tests stay fast.
Model tiny_model() {
  Model model;
  model.image_size = {40, 32};
  model.channels = 3;
  model.layout = {model.image_size, 2, 4};
  model.grid = 8;
  model.neutral_points = (Points(4, 2) << 5, 5, 30, 6, 18, 25, 10, 20).finished();
  model.point_names = {"a", "b", "c", "d"};
  model.symmetric_pairs = {{0, 1}};
  model.neutral_index = 0;
  cv::Mat image(model.image_size, CV_32FC3);
  cv::randu(image, 0, 1);
  image.convertTo(model.neutral_image, CV_16F);
  model.face_mask = cv::Mat(model.image_size, CV_8UC1, cv::Scalar(255));
  model.segmentation.grid = 8;
  model.segmentation.image_size = model.image_size;
  model.segmentation.region_count = 2;
  model.segmentation.cell_labels = cv::Mat(8, 8, CV_32S, cv::Scalar(0));
  model.segmentation.cell_labels.colRange(4, 8).setTo(1);
  model.segmentation.region_points = {{0, 3}, {1, 2}};
  model.segmentation.criterion = {{2, 0.3}};
  model.segmentation.mean_within_correlation = 0.7;
  for (int i = 0; i < 2; ++i) {
    ModelPrototype p;
    p.name = "p" + std::to_string(i);
    p.points = model.neutral_points.array() + i;
    p.aligned_points = model.neutral_points;
    p.head_pose << 1, 0, i, 0, 1, 0;
    const auto random_half = [](cv::Size size) {
      cv::Mat plane(size, CV_32FC1), half;
      cv::randn(plane, 0, 0.1);
      plane.convertTo(half, CV_16F);
      return half;
    };
    for (int g = 0; g < model.layout.layer_count(); ++g) p.layers.push_back(random_half(model.layout.layer_size(g)));
    for (int k = 0; k < 2; ++k) p.chroma.push_back(random_half(chroma_size(model.image_size)));
    for (int f = 0; f + 1 < model.layout.subband_count(); ++f) p.sigma.emplace_back(8, 8, CV_32FC1, cv::Scalar(0.01 * f));
    model.prototypes.push_back(p);
  }
  model.prototype_bytes = 2LL * 40 * 32 * 3;
  model.options.segmentation.k1 = 0.0125;
  model.options.segmentation.regions = 2;
  return model;
}

std::string file_bytes(const std::filesystem::path& path) { return read_file(path, 1 << 28); }

void expect_load_error(const std::filesystem::path& path, const std::string& fragment) {
  try {
    load_model(path);
    FAIL() << "loaded; expected: " << fragment;
  } catch (const FileError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

TEST(ModelFile, RoundTripsEveryField) {
  testing::TemporaryFolder folder;
  const Model model = tiny_model();
  save_model(model, folder.path() / "m.fsm");
  const Model back = load_model(folder.path() / "m.fsm");
  EXPECT_EQ(back.image_size, model.image_size);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.layout.levels, 2);
  EXPECT_EQ(back.neutral_points, model.neutral_points);
  EXPECT_EQ(back.point_names, model.point_names);
  EXPECT_EQ(back.symmetric_pairs, model.symmetric_pairs);
  EXPECT_EQ(back.segmentation.region_points, model.segmentation.region_points);
  EXPECT_EQ(back.segmentation.criterion, model.segmentation.criterion);
  EXPECT_EQ(cv::norm(back.segmentation.cell_labels, model.segmentation.cell_labels, cv::NORM_INF), 0.0);
  ASSERT_EQ(back.prototypes.size(), 2u);
  EXPECT_EQ(back.prototypes[1].name, "p1");
  EXPECT_EQ(back.prototypes[1].points, model.prototypes[1].points);
  EXPECT_EQ(back.prototypes[1].head_pose, model.prototypes[1].head_pose);
  for (size_t g = 0; g < model.prototypes[1].layers.size(); ++g)
    EXPECT_EQ(std::memcmp(back.prototypes[1].layers[g].data, model.prototypes[1].layers[g].data,
                          model.prototypes[1].layers[g].total() * 2), 0);
  ASSERT_EQ(back.prototypes[1].chroma.size(), 2u);
  for (size_t k = 0; k < 2; ++k)
    EXPECT_EQ(std::memcmp(back.prototypes[1].chroma[k].data, model.prototypes[1].chroma[k].data,
                          model.prototypes[1].chroma[k].total() * 2), 0);
  EXPECT_EQ(cv::norm(back.prototypes[1].sigma[7], model.prototypes[1].sigma[7], cv::NORM_INF), 0.0);
  EXPECT_EQ(back.resident_bytes(), model.resident_bytes());
  EXPECT_EQ(back.options.segmentation.k1, 0.0125);
  EXPECT_EQ(back.options.segmentation.regions, 2);
  EXPECT_EQ(back.options.alignment.merge_fraction, model.options.alignment.merge_fraction);
}

TEST(ModelFile, RefusesTruncationAtEverySectionBoundaryAndEverywhereElse) {
  testing::TemporaryFolder folder;
  save_model(tiny_model(), folder.path() / "m.fsm");
  const std::string bytes = file_bytes(folder.path() / "m.fsm");
  // Section boundaries from the table, plus a spread of other cut points.
  uint64_t sections;
  std::memcpy(&sections, bytes.data() + 24, 8);
  std::vector<size_t> cuts = {0, 10, 63, 64, 65};
  for (uint64_t i = 0; i < sections; ++i) {
    uint64_t offset;
    std::memcpy(&offset, bytes.data() + 64 + 32 * i + 8, 8);
    cuts.insert(cuts.end(), {size_t(offset) - 1, size_t(offset), size_t(offset) + 1});
  }
  for (size_t cut = 0; cut < bytes.size(); cut += bytes.size() / 37) cuts.push_back(cut);
  for (size_t cut : cuts) {
    if (cut >= bytes.size()) continue;
    write_file_atomically(folder.path() / "cut.fsm", bytes.substr(0, cut));
    EXPECT_THROW(load_model(folder.path() / "cut.fsm"), FileError) << "cut at " << cut;
  }
  write_file_atomically(folder.path() / "cut.fsm", bytes.substr(0, bytes.size() - 1));
  expect_load_error(folder.path() / "cut.fsm", "truncated");
}

TEST(ModelFile, RefusesFlippedBytesAnywhere) {
  testing::TemporaryFolder folder;
  save_model(tiny_model(), folder.path() / "m.fsm");
  const std::string bytes = file_bytes(folder.path() / "m.fsm");
  for (size_t at = 0; at < bytes.size(); at += 1 + bytes.size() / 301) {
    if (at >= 44 && at < 64) continue;  // reserved header bytes carry nothing
    std::string damaged = bytes;
    damaged[at] = char(damaged[at] ^ 0x10);
    write_file_atomically(folder.path() / "bad.fsm", damaged);
    EXPECT_THROW(load_model(folder.path() / "bad.fsm"), FileError) << "flip at " << at;
  }
}

TEST(ModelFile, NamesForeignAndFutureFiles) {
  testing::TemporaryFolder folder;
  write_file_atomically(folder.path() / "photo.fsm", read_file(testing::sample_faces()[0], 1 << 24));
  expect_load_error(folder.path() / "photo.fsm", "not a facesynth model file");
  write_file_atomically(folder.path() / "empty.fsm", "");
  expect_load_error(folder.path() / "empty.fsm", "not a facesynth model file");
  save_model(tiny_model(), folder.path() / "m.fsm");
  std::string bytes = file_bytes(folder.path() / "m.fsm");
  const uint32_t future = kModelFormatVersion + 1;
  std::memcpy(bytes.data() + 16, &future, 4);
  write_file_atomically(folder.path() / "future.fsm", bytes);
  expect_load_error(folder.path() / "future.fsm", "newer than this facesynth");
  // Version 1 kept colour per channel: such a file names what to do rather than being misread.
  const uint32_t first = 1;
  std::memcpy(bytes.data() + 16, &first, 4);
  write_file_atomically(folder.path() / "old.fsm", bytes);
  expect_load_error(folder.path() / "old.fsm", "analyse the prototypes again");
  expect_load_error(folder.path() / "missing.fsm", "no such file");
}

TEST(ModelFile, RefusesAbsurdSizesBeforeAllocating) {
  // A header whose section claims 2^60 bytes: refused from the table, nothing allocated.
  testing::TemporaryFolder folder;
  save_model(tiny_model(), folder.path() / "m.fsm");
  std::string bytes = file_bytes(folder.path() / "m.fsm");
  const uint64_t huge = 1ull << 60;
  std::memcpy(bytes.data() + 64 + 16, &huge, 8);
  write_file_atomically(folder.path() / "huge.fsm", bytes);
  EXPECT_THROW(load_model(folder.path() / "huge.fsm"), FileError);
}

TEST(ModelFile, SavesAtomicallyAndNamesBadFolders) {
  testing::TemporaryFolder folder;
  EXPECT_THROW(save_model(tiny_model(), folder.path() / "missing" / "m.fsm"), FileError);
  save_model(tiny_model(), folder.path() / "m.fsm");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(folder.path()), {}), 1);
}

}  // namespace
}  // namespace facesynth
