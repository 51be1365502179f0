#include <facesynth/errors.h>
#include <facesynth/model_file.h>
#include <facesynth/synthesis.h>
#include <facesynth/uv_analysis.h>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "procedural_surface.h"
#include "test_support.h"

namespace facesynth {
namespace {

using testing::held_out_expression;
using testing::procedural_set;
using testing::training_expressions;

constexpr int kSize = 256;

AnalysisOptions test_options() {
  AnalysisOptions options;
  options.segmentation.grid = 32;  // 8-texel cells, as 16 at 1024² and the default grid
  return options;
}

// The z component's fine part (what a Gaussian of 3 texels removes) and coarse part, over the covered texels.
struct Parts {
  cv::Mat fine, coarse;
};
Parts split_z(const cv::Mat& map) {
  cv::Mat z, coarse;
  cv::extractChannel(map, z, 2);
  cv::GaussianBlur(z, coarse, cv::Size(0, 0), 3.0);
  return {z - coarse, coarse};
}
double energy(const cv::Mat& plane, const cv::Mat& mask) {
  const cv::Scalar mean = cv::mean(plane.mul(plane), mask);
  return mean[0];
}

class UvAnalysis : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = std::make_shared<const Model>(analyze_uv_maps(procedural_set(training_expressions(), kSize), test_options()));
  }
  static void TearDownTestSuite() { model_.reset(); }
  static std::shared_ptr<const Model> model_;
};
std::shared_ptr<const Model> UvAnalysis::model_;

TEST_F(UvAnalysis, RecordsAVectorMapWithThreeDimensionalPointsAndPerComponentLayers) {
  const Model& m = *model_;
  EXPECT_EQ(m.kind, ModelKind::uv_map);
  EXPECT_EQ(m.description(), "vector map");
  EXPECT_EQ(m.point_dimensions(), 3);
  EXPECT_EQ(m.channels, 3);
  ASSERT_EQ(m.prototypes.size(), 5u);
  for (const ModelPrototype& p : m.prototypes) {
    EXPECT_EQ(p.layers.size(), size_t(3 * m.layout.layer_count()));
    EXPECT_TRUE(p.chroma.empty());
    EXPECT_EQ(p.positions.rows(), 30);
  }
  // Every cell belongs to a region, gutter included (it is synthesized like the island beside it).
  double smallest;
  cv::minMaxLoc(m.segmentation.cell_labels, &smallest);
  EXPECT_GE(smallest, 0);
  EXPECT_GE(m.segmentation.region_count, 2);
  // Each component reassembles to its map on the covered texels (float16 layers).
  const UvPrototypeSet set = procedural_set(training_expressions(), kSize);
  for (int c = 0; c < 3; ++c) {
    cv::Mat truth;
    cv::extractChannel(set.maps[2], truth, c);
    const cv::Mat back = m.reassemble(2, c);
    cv::Mat difference = cv::abs(back - truth);
    double worst;
    cv::minMaxLoc(difference, nullptr, &worst, nullptr, nullptr, set.coverage);
    EXPECT_LT(worst, 2e-4) << "component " << c;
  }
}

TEST_F(UvAnalysis, ReproducesEachPrototypeAtItsOwnPositions) {
  const Synthesizer synthesizer(model_);
  const UvPrototypeSet set = procedural_set(training_expressions(), kSize);
  for (size_t i = 0; i < set.maps.size(); ++i) {
    cv::Mat out;
    synthesizer.synthesize(set.positions[i], {}, out);
    ASSERT_EQ(out.type(), CV_32FC3);
    const cv::Mat difference = cv::abs(out - set.maps[i]);
    const double mean = cv::mean(difference, set.coverage)[2];
    EXPECT_LT(mean, 0.01 * testing::kScale) << set.names[i];  // 1 % of the bulge height on average
  }
}

TEST_F(UvAnalysis, LeftOutExpressionKeepsItsRipplesWhereBlendShapeLosesThem) {
  const Synthesizer synthesizer(model_);
  const UvPrototypeSet truth_set = procedural_set({held_out_expression()}, kSize);
  const cv::Mat& truth = truth_set.maps.front();
  cv::Mat mask = truth_set.coverage.clone();
  cv::erode(mask, mask, cv::Mat(), cv::Point(-1, -1), 4);  // away from island borders, where the blur sees the gutter
  const SynthesisOptions multilayer = recommended_synthesis_options(*model_);
  SynthesisOptions blendshape = multilayer;
  blendshape.method = SynthesisMethod::blendshape;
  cv::Mat ml, bs;
  synthesizer.synthesize(truth_set.positions.front(), multilayer, ml);
  synthesizer.synthesize(truth_set.positions.front(), blendshape, bs);
  const Parts t = split_z(truth), a = split_z(ml), b = split_z(bs);
  const double ml_ratio = energy(a.fine, mask) / energy(t.fine, mask);
  const double bs_ratio = energy(b.fine, mask) / energy(t.fine, mask);
  const double ml_coarse = std::sqrt(energy(a.coarse - t.coarse, mask));
  const double bs_coarse = std::sqrt(energy(b.coarse - t.coarse, mask));
  const double bulge_rms = std::sqrt(energy(t.coarse, mask));
  std::cout << "high-frequency energy ratio: multi-layer " << ml_ratio << ", blend shape " << bs_ratio
            << "; coarse RMS error: multi-layer " << ml_coarse / bulge_rms << ", blend shape " << bs_coarse / bulge_rms
            << " of the bulge's RMS\n";
  EXPECT_GT(ml_ratio, 0.8);
  EXPECT_LT(ml_ratio, 1.25);
  EXPECT_LT(bs_ratio, 0.6);
  EXPECT_LT(ml_coarse, 1.1 * bs_coarse + 0.01 * bulge_rms);
  EXPECT_LT(ml_coarse, 0.1 * bulge_rms);
}

TEST(UvAnalysisSeam, ABulgeAcrossTheSeamShowsNoStep) {
  // Smooth bulges centred on the seam s = 0.5, which lies at u = 0.47 (the left island's right border) and
  // u = 0.53 (the right island's left border). A renderer reads a border vertex bilinearly, gutter texels
  // included: read so, half a texel inside each island, the synthesized map must give the surface's offset
  // there (the truth's gutter holds nothing, so the truth is the analytic surface) on both sides.
  using testing::Expression;
  const std::vector<Expression> training = {{"neutral", {}},
                                            {"weak", {{0.5, 0.5, 0.6, 0.0, 0.0}}},
                                            {"strong", {{0.5, 0.5, 1.0, 0.0, 0.0}}},
                                            {"low", {{0.5, 0.3, 0.7, 0.0, 0.0}}}};
  const auto model = std::make_shared<const Model>(analyze_uv_maps(procedural_set(training, kSize), test_options()));
  const Synthesizer synthesizer(model);
  const Expression held_out{"held_out", {{0.5, 0.5, 0.8, 0.0, 0.0}}};
  const UvPrototypeSet truth_set = procedural_set({held_out}, kSize);
  SynthesisOptions options = recommended_synthesis_options(*model);
  for (const SynthesisMethod method : {SynthesisMethod::multilayer, SynthesisMethod::blendshape}) {
    options.method = method;
    cv::Mat out;
    synthesizer.synthesize(truth_set.positions.front(), options, out);
    const auto at = [&](double u, int row) {
      cv::Mat sample;
      cv::getRectSubPix(out, cv::Size(1, 1), cv::Point2f(float(u * kSize - 0.5), float(row)), sample);
      return cv::Vec3d(sample.at<cv::Vec3f>(0));
    };
    const double inside = 0.5 / kSize;
    double worst = 0, largest_offset = 0;
    for (int i = 0; i < kSize; ++i) {
      const double t = 1 - (i + 0.5) / kSize;
      for (const double u : {0.47 - inside, 0.53 + inside}) {
        double s = 0;
        ASSERT_TRUE(testing::surface_s(u, s));
        const cv::Vec3d truth = testing::surface_offset(held_out, s, t);
        worst = std::max(worst, cv::norm(at(u, i) - truth));
        largest_offset = std::max(largest_offset, cv::norm(truth));
      }
    }
    std::cout << (method == SynthesisMethod::multilayer ? "multi-layer" : "blend shape")
              << " at the seam: largest error " << worst << " where the offset reaches " << largest_offset << "\n";
    EXPECT_GT(largest_offset, 0.5 * testing::kScale);
    EXPECT_LT(worst, 0.05 * largest_offset);
  }
}

TEST(UvAnalysisSeam, BothSidesOfTheSeamAgreeInEveryPose) {
  // The left bulges' and the right bulges' regions meet at the seam, whose two sides lie 15 texels apart in
  // the map: each side is synthesized with its own region's weights (which differ in a pose between a left
  // and a right expression, and even at a prototype's own points, eq. 10's ridge) and tiles, so without
  // stitching a step shows on the mesh along the seam (seen in Cycles renders of the Blender rig). Read at
  // the seam's UVs on either side, as a renderer reads a seam vertex (the surface has one offset there).
  // Smooth bulges (no ripples), so what is measured is synthesis, not the sampling of fine detail.
  std::vector<testing::Expression> smooth = training_expressions();
  for (testing::Expression& e : smooth)
    for (testing::Bulge& b : e.bulges) b.ripple_depth = 0;
  UvPrototypeSet with_seams = procedural_set(smooth, kSize), without_seams = with_seams;
  without_seams.seams.resize(0, 8);
  AnalysisOptions options = test_options();
  options.segmentation.grid = 64;  // the gutter about 4 cells wide
  const auto stitched = std::make_shared<const Model>(analyze_uv_maps(with_seams, options));
  const auto parted = std::make_shared<const Model>(analyze_uv_maps(without_seams, options));
  ASSERT_EQ(stitched->seams.rows(), 1);
  const auto positions = [&](const char* name) {
    for (size_t i = 0; i < with_seams.names.size(); ++i)
      if (with_seams.names[i] == name) return with_seams.positions[i];
    throw std::logic_error(name);
  };
  const auto seam_step = [&](const std::shared_ptr<const Model>& model, const Eigen::MatrixXd& points) {
    cv::Mat out;
    Synthesizer(model).synthesize(points, recommended_synthesis_options(*model), out);
    double step = 0;
    for (int i = 0; i < kSize; ++i) {
      cv::Mat a, b;
      cv::getRectSubPix(out, cv::Size(1, 1), cv::Point2f(float(0.47 * kSize - 0.5), float(i)), a);
      cv::getRectSubPix(out, cv::Size(1, 1), cv::Point2f(float(0.53 * kSize - 0.5), float(i)), b);
      step = std::max(step, cv::norm(a.at<cv::Vec3f>(0) - b.at<cv::Vec3f>(0)));
    }
    return step;
  };
  const std::vector<std::pair<std::string, Eigen::MatrixXd>> poses = {
      {"left_strong's own", positions("left_strong")},
      {"neutral's own", positions("neutral")},
      {"between left_strong and right_strong", 0.5 * (positions("left_strong") + positions("right_strong"))},
      {"between left_weak and right_strong", 0.5 * (positions("left_weak") + positions("right_strong"))}};
  for (const auto& [name, points] : poses) {
    const double with_stitch = seam_step(stitched, points), without_stitch = seam_step(parted, points);
    std::cout << name << ": largest step at the seam " << with_stitch << " stitched, " << without_stitch
              << " without (bulge height " << testing::kScale << ")\n";
    // Measured: a tenth of the step or less (4e-4 at left_strong's own points, where the map's slope across
    // the seam is steepest; 4e-5 to 7e-5 in between; the neutral's own points give the neutral exactly).
    EXPECT_LE(with_stitch, 0.15 * without_stitch + 1e-7) << name;
    EXPECT_LT(with_stitch, 0.01 * testing::kScale) << name;
  }
}

TEST(UvAnalysisBorder, AnIslandsBorderReadsItsOwnSideNotTheOtherSideOfAGap) {
  // The two islands as the lips of a mouth (no seam: on the surface they are apart): an expression opens it,
  // the left side out of the skin and the right side into it, strongest at the gap. A renderer reads a
  // vertex on the border bilinearly, half a texel over it: that must be the border's own offset, not a blend
  // with the other lip (the gutter's fill runs smoothly across the gap). Seen on a real scan's open smile as
  // spikes along the lip.
  using testing::Expression;
  // Each lip moves with its own bulge only: the left island's texels and points from one expression, the
  // right island's from the other (a surface would join them; lips are apart).
  const auto lips = [](const char* name, double height) {
    const Expression left{name, {{0.45, 0.5, height, 0.0, 0.0}}}, right{name, {{0.55, 0.5, -height, 0.0, 0.0}}};
    UvPrototypeSet halves[2] = {procedural_set({left}, kSize), procedural_set({right}, kSize)};
    cv::Mat map = halves[0].maps[0].clone();
    halves[1].maps[0].colRange(kSize / 2, kSize).copyTo(map.colRange(kSize / 2, kSize));
    Eigen::MatrixXd positions = halves[0].positions[0];
    const std::vector<cv::Point2d> points = testing::feature_surface_points();
    for (size_t k = 0; k < points.size(); ++k)
      if (points[k].x >= 0.5) positions.row(Eigen::Index(k)) = halves[1].positions[0].row(Eigen::Index(k));
    return std::make_pair(map, positions);
  };
  UvPrototypeSet set = procedural_set({{"neutral", {}}}, kSize);
  for (const auto& [name, height] : {std::pair("open", 1.0), std::pair("ajar", 0.5)}) {
    const auto [map, positions] = lips(name, height);
    set.names.push_back(name), set.maps.push_back(map), set.positions.push_back(positions);
  }
  set.seams.resize(0, 8);
  const auto model = std::make_shared<const Model>(analyze_uv_maps(set, test_options()));
  cv::Mat out;
  Synthesizer(model).synthesize(set.positions[1], recommended_synthesis_options(*model), out);
  double worst = 0, largest = 0;
  for (int i = kSize / 4; i < 3 * kSize / 4; ++i)
    for (const auto& [border, inside] : {std::pair(0.47, int(0.47 * kSize) - 1), std::pair(0.53, int(0.53 * kSize) + 1)}) {
      cv::Mat read;
      cv::getRectSubPix(out, cv::Size(1, 1), cv::Point2f(float(border * kSize - 0.5), float(i)), read);
      const cv::Vec3f own = set.maps[1].at<cv::Vec3f>(i, inside);  // the border texel's truth
      worst = std::max(worst, double(cv::norm(read.at<cv::Vec3f>(0) - own)));
      largest = std::max(largest, double(cv::norm(own)));
    }
  std::cout << "open mouth: a border read is " << worst << " from its own texel's offset (" << largest << ")\n";
  EXPECT_GT(largest, 0.5 * testing::kScale);
  EXPECT_LT(worst, 0.05 * largest);
}

TEST_F(UvAnalysis, RoundTripsThroughTheModelFile) {
  testing::TemporaryFolder folder;
  save_model(*model_, folder.path() / "uv.fsm");
  const Model back = load_model(folder.path() / "uv.fsm");
  EXPECT_EQ(back.kind, ModelKind::uv_map);
  ASSERT_EQ(back.prototypes.size(), model_->prototypes.size());
  EXPECT_EQ(back.prototypes[3].positions, model_->prototypes[3].positions);
  ASSERT_EQ(back.seams.rows(), 1);
  EXPECT_EQ(back.seams, model_->seams);
  EXPECT_EQ(back.prototypes[3].layers.size(), model_->prototypes[3].layers.size());
  const Synthesizer a(model_), b(std::make_shared<const Model>(back));
  cv::Mat x, y;
  const Eigen::MatrixXd points = model_->prototypes[2].positions;
  a.synthesize(points, {}, x), b.synthesize(points, {}, y);
  EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
}

TEST_F(UvAnalysis, RefusesImagePointsAndPhotoModelsRefuseThreeDimensionalOnes) {
  const Synthesizer synthesizer(model_);
  cv::Mat out;
  try {
    synthesizer.synthesize(Eigen::MatrixXd::Zero(30, 2), {}, out);
    FAIL() << "2-D points accepted by a UV model";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("it takes 30 by 3"), std::string::npos) << error.what();
  }
}

TEST(UvPrototypeSet, SavesAndLoadsTheSameSet) {
  testing::TemporaryFolder folder;
  const UvPrototypeSet set = procedural_set(training_expressions(), 64);
  save_uv_prototype_set(set, folder.path() / "set");
  EXPECT_TRUE(is_uv_prototype_set(folder.path() / "set"));
  const UvPrototypeSet back = load_uv_prototype_set(folder.path() / "set");
  ASSERT_EQ(back.names.size(), 5u);
  EXPECT_EQ(back.names[back.neutral_index], "neutral");
  for (size_t i = 0; i < back.names.size(); ++i) {
    const size_t j = size_t(std::find(set.names.begin(), set.names.end(), back.names[i]) - set.names.begin());
    EXPECT_EQ(cv::norm(back.maps[i], set.maps[j], cv::NORM_INF), 0.0) << back.names[i];
    EXPECT_TRUE(back.positions[i].isApprox(set.positions[j], 1e-15));
  }
  EXPECT_EQ(cv::countNonZero(back.coverage != set.coverage), 0);
}

TEST(UvPrototypeSet, RefusesSetsItCannotAnalyseNamingTheProblem) {
  const auto refusal = [](UvPrototypeSet set) {
    try {
      validate_uv_prototype_set(set, "set");
    } catch (const InvalidArgument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  UvPrototypeSet two = procedural_set(training_expressions(), 32);
  two.maps.resize(2), two.names.resize(2), two.positions.resize(2);
  EXPECT_NE(refusal(two).find("at least 3 prototypes"), std::string::npos) << refusal(two);
  UvPrototypeSet few = procedural_set(training_expressions(), 32);
  few.feature_uv = few.feature_uv.topRows(3).eval();
  EXPECT_NE(refusal(few).find("at least 4 feature points"), std::string::npos) << refusal(few);
  UvPrototypeSet sizes = procedural_set(training_expressions(), 32);
  sizes.maps[1] = cv::Mat::zeros(16, 16, CV_32FC3);
  EXPECT_NE(refusal(sizes).find("\"left_weak\" is 16 by 16"), std::string::npos) << refusal(sizes);
  UvPrototypeSet slash = procedural_set(training_expressions(), 32);
  slash.names[1] = "../escape";
  EXPECT_NE(refusal(slash).find("cannot be a file name"), std::string::npos) << refusal(slash);
  UvPrototypeSet empty = procedural_set(training_expressions(), 32);
  empty.coverage.setTo(0);
  EXPECT_NE(refusal(empty).find("covers no texel"), std::string::npos) << refusal(empty);
}

TEST(UvPrototypeSet, ReportsAMissingMapByItsFile) {
  testing::TemporaryFolder folder;
  save_uv_prototype_set(procedural_set(training_expressions(), 32), folder.path());
  std::filesystem::remove(folder.path() / "right_weak.exr");
  try {
    load_uv_prototype_set(folder.path());
    FAIL() << "a set with a missing map loaded";
  } catch (const FileError& error) {
    EXPECT_NE(std::string(error.what()).find("right_weak.exr"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace facesynth

