#include <facesynth/errors.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/face_layout.h>
#include <facesynth/model.h>

#include <opencv2/imgproc.hpp>

#include "sample_model.h"
#include "test_support.h"

namespace facesynth {
namespace {

TEST(LevelContributions, SumToTheImageExactly) {
  cv::Mat gray;
  cv::cvtColor(read_image(testing::sample_faces()[2]).pixels, gray, cv::COLOR_RGB2GRAY);
  for (const cv::Size size : {cv::Size(720, 576), cv::Size(301, 257)}) {
    const cv::Mat image = gray(cv::Rect(cv::Point(0, 0), size)).clone();
    const PyramidLayout layout{size, 3, 4};
    std::vector<cv::Mat> layers;
    level_contributions(image, layout, layers);
    ASSERT_EQ(layers.size(), 5u);
    cv::Mat sum = cv::Mat::zeros(size, CV_32FC1), full;
    for (int g = 0; g < 5; ++g) {
      EXPECT_EQ(layers[size_t(g)].size(), layout.layer_size(g));
      upsample_layer(layers[size_t(g)], layout, g, full);
      sum += full;
    }
    EXPECT_LT(testing::max_abs_difference(sum, image), 1e-4) << size;
    // And each layer is what collapsing only that level's bands gives.
    const SteerablePyramid pyramid(image);
    SteerablePyramid only_level_one(pyramid.layout());
    for (int k = 0; k < 4; ++k) only_level_one.band(1, k) = pyramid.band(1, k).clone();
    upsample_layer(layers[2], layout, 2, full);
    EXPECT_LT(testing::max_abs_difference(full, only_level_one.reconstruct()), 1e-4) << size;
  }
}

TEST(Analysis, KeepsEveryPrototypeExactlyAsItsLayers) {
  const Model& model = testing::small_model();
  ASSERT_EQ(model.prototypes.size(), 4u);
  EXPECT_EQ(model.channels, 3);
  EXPECT_EQ(model.prototypes[size_t(model.neutral_index)].name, "franck_01829");
  // The neutral is stored unresampled, so its layers give back the photo's luminance (to float16 precision)
  // and, with the half-size chroma, its colours up to that chroma's resolution.
  const cv::Mat neutral = testing::small_set().neutral().image;
  std::vector<cv::Mat> planes, reassembled;
  cv::split(neutral, planes);
  for (int c = 0; c < 3; ++c) {
    reassembled.push_back(model.reassemble(model.neutral_index, c));
    const cv::Mat difference = cv::abs(reassembled.back() - planes[size_t(c)]);
    EXPECT_LT(cv::mean(difference)[0], 0.005) << c;
    EXPECT_LT(testing::max_abs_difference(reassembled.back(), planes[size_t(c)]), 0.08) << c;  // at colour edges
  }
  cv::Mat rgb;
  cv::merge(reassembled, rgb);
  EXPECT_LT(testing::max_abs_difference(luminance(rgb), luminance(neutral)), 2e-3);
}

TEST(Analysis, StaysWithinTheMemoryBudget) {
  const Model& model = testing::small_model();
  EXPECT_EQ(model.prototype_bytes, 4LL * 360 * 288 * 3);
  const double ratio = double(model.resident_bytes()) / double(model.prototype_bytes);
  RecordProperty("memory_ratio", std::to_string(ratio));
  EXPECT_LE(ratio, 8.0);
}

TEST(Analysis, SegmentsTheFaceIntoRegionsWithControllingPoints) {
  const Model& model = testing::small_model();
  EXPECT_GE(model.segmentation.region_count, 2);
  for (const auto& points : model.segmentation.region_points) EXPECT_GE(points.size(), 3u);
  EXPECT_EQ(model.segmentation.cell_labels.size(), cv::Size(32, 32));
  // Head-motion-free points of the neutral are its own points.
  const ModelPrototype& neutral = model.prototypes[size_t(model.neutral_index)];
  EXPECT_EQ(neutral.aligned_points, neutral.points);
  for (const ModelPrototype& p : model.prototypes) {
    EXPECT_EQ(p.sigma.size(), 16u);
    EXPECT_EQ(p.layers.size(), 5u);  // of the luminance: high-pass, 3 levels, lowpass
    ASSERT_EQ(p.chroma.size(), 2u);
    for (const cv::Mat& plane : p.chroma) EXPECT_EQ(plane.size(), cv::Size(180, 144));
  }
}

TEST(Analysis, ReportsProgressMonotonicallyToOne) {
  std::vector<double> fractions;
  std::vector<std::string> stages;
  AnalysisOptions options;
  options.segmentation.grid = 16;
  options.segmentation.regions = 2;
  analyze(testing::small_set(), options, [&](double fraction, const std::string& stage) {
    fractions.push_back(fraction);
    stages.push_back(stage);
  });
  ASSERT_FALSE(fractions.empty());
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_EQ(fractions.back(), 1.0);
  EXPECT_NE(std::find(stages.begin(), stages.end(), "segment"), stages.end());
}

TEST(Analysis, IsDeterministic) {
  AnalysisOptions options;
  options.segmentation.grid = 32;
  const Model again = analyze(testing::small_set(), options);
  const Model& model = testing::small_model();
  EXPECT_EQ(cv::norm(again.segmentation.cell_labels, model.segmentation.cell_labels, cv::NORM_INF), 0.0);
  for (size_t i = 0; i < model.prototypes.size(); ++i)
    for (size_t g = 0; g < model.prototypes[i].layers.size(); ++g) {
      cv::Mat a, b;
      again.prototypes[i].layers[g].convertTo(a, CV_32F);
      model.prototypes[i].layers[g].convertTo(b, CV_32F);
      EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
    }
}

TEST(Model, ShownPointNamesComeFromTheSetThenTheLayoutThenTheIndex) {
  Model model;
  model.neutral_points = Points::Zero(kDlibPointCount, 2);
  EXPECT_EQ(model.shown_point_names(), dlib68_point_names());
  model.neutral_points = Points::Zero(3, 2);
  EXPECT_EQ(model.shown_point_names(), (std::vector<std::string>{"point_0", "point_1", "point_2"}));
  model.point_names = {"a", "b", "c"};
  EXPECT_EQ(model.shown_point_names(), model.point_names);
}

}  // namespace
}  // namespace facesynth
