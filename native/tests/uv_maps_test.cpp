#include <facesynth/errors.h>
#include <facesynth/uv_maps.h>

#include <gtest/gtest.h>

#include <cmath>

namespace facesynth {
namespace {

// The triangles of a rows by columns grid of quads over [u0, u1] by [v0, v1], corner values from `f`.
template <typename F>
void grid(int rows, int columns, double u0, double u1, double v0, double v1, F f, Eigen::MatrixX2d& uvs,
          Eigen::MatrixXd& values, int channels) {
  const Eigen::Index first = uvs.rows();
  uvs.conservativeResize(first + 6 * rows * columns, 2);
  values.conservativeResize(first + 6 * rows * columns, channels);
  Eigen::Index r = first;
  auto corner = [&](int i, int j) {
    const double u = u0 + (u1 - u0) * j / columns, v = v0 + (v1 - v0) * i / rows;
    uvs.row(r) << u, v;
    values.row(r) = f(u, v);
    ++r;
  };
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < columns; ++j) {
      corner(i, j), corner(i, j + 1), corner(i + 1, j + 1);
      corner(i, j), corner(i + 1, j + 1), corner(i + 1, j);
    }
}

Eigen::RowVectorXd linear(double u, double v) {
  Eigen::RowVectorXd value(2);
  value << 2 * u + 3 * v, u - v;
  return value;
}

TEST(RasterizeUv, CoversAGridOnceWithExactLinearValuesAtTexelCentres) {
  Eigen::MatrixX2d uvs(0, 2);
  Eigen::MatrixXd values(0, 2);
  grid(7, 9, 0, 1, 0, 1, linear, uvs, values, 2);  // shared edges everywhere, some through texel centres
  cv::Mat map, coverage;
  std::vector<std::pair<int, int>> overlaps;
  rasterize_uv(uvs, values, {48, 32}, map, coverage, overlaps);
  EXPECT_EQ(cv::countNonZero(coverage), 48 * 32);
  EXPECT_TRUE(overlaps.empty()) << overlaps.size() << " overlaps, first " << overlaps[0].first << " "
                                << overlaps[0].second;
  double worst = 0;
  for (int i = 0; i < 32; ++i)
    for (int j = 0; j < 48; ++j) {
      const double u = (j + 0.5) / 48, v = 1 - (i + 0.5) / 32;
      const cv::Vec2f texel = map.at<cv::Vec2f>(i, j);
      worst = std::max({worst, std::abs(texel[0] - (2 * u + 3 * v)), std::abs(texel[1] - (u - v))});
    }
  EXPECT_LT(worst, 1e-5);
}

TEST(RasterizeUv, LeavesTheSpaceBetweenIslandsEmptyAndReportsFoldedLayouts) {
  Eigen::MatrixX2d uvs(0, 2);
  Eigen::MatrixXd values(0, 1);
  const auto one = [](double, double) { return Eigen::RowVectorXd::Constant(1, 1.0); };
  grid(2, 2, 0.05, 0.45, 0.1, 0.9, one, uvs, values, 1);
  grid(2, 2, 0.55, 0.95, 0.1, 0.9, one, uvs, values, 1);
  cv::Mat map, coverage;
  std::vector<std::pair<int, int>> overlaps;
  rasterize_uv(uvs, values, {64, 64}, map, coverage, overlaps);
  EXPECT_TRUE(overlaps.empty());
  EXPECT_EQ(coverage.at<uchar>(32, 32), 0);   // between the islands
  EXPECT_EQ(coverage.at<uchar>(32, 16), 255);  // inside the first
  EXPECT_EQ(map.at<float>(32, 32), 0.0f);
  // A third island laid over the first: the layout folds, and the triangles that share texels are named.
  grid(1, 1, 0.1, 0.3, 0.2, 0.4, one, uvs, values, 1);
  rasterize_uv(uvs, values, {64, 64}, map, coverage, overlaps);
  ASSERT_FALSE(overlaps.empty());
  for (const auto& [s, t] : overlaps) {
    EXPECT_LT(s, 8);   // one of the first island's 8 triangles
    EXPECT_GE(t, 16);  // and one of the folded island's
  }
}

TEST(RasterizeUv, RefusesBadInput) {
  Eigen::MatrixX2d uvs(4, 2);
  uvs.setZero();
  Eigen::MatrixXd values = Eigen::MatrixXd::Zero(4, 3);
  cv::Mat map, coverage;
  std::vector<std::pair<int, int>> overlaps;
  EXPECT_THROW(rasterize_uv(uvs, values, {8, 8}, map, coverage, overlaps), InvalidArgument);  // 4 corners
  uvs.resize(3, 2);
  uvs << 0, 0, 1, 0, 0, 1;
  values = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_THROW(rasterize_uv(uvs, values, {0, 8}, map, coverage, overlaps), InvalidArgument);
  values(1, 2) = std::nan("");
  EXPECT_THROW(rasterize_uv(uvs, values, {8, 8}, map, coverage, overlaps), InvalidArgument);
  values = Eigen::MatrixXd::Zero(3, 5);
  EXPECT_THROW(rasterize_uv(uvs, values, {8, 8}, map, coverage, overlaps), InvalidArgument);
}

TEST(UvSeams, FindsTheEdgesWhereTheLayoutIsCutAndOnlyThose) {
  // Two quads side by side (vertices 0-1-4-3 and 1-2-5-4), two triangles each: the quads' inner diagonals
  // share UVs, the edge 1-4 between the quads is cut (each quad is its own island) in the first layout only.
  Eigen::VectorXi vertices(12);
  vertices << 0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4;
  Eigen::MatrixX2d joined(12, 2), cut(12, 2);
  joined << 0, 0, 0.5, 0, 0.5, 1, 0, 0, 0.5, 1, 0, 1, 0.5, 0, 1, 0, 1, 1, 0.5, 0, 1, 1, 0.5, 1;
  cut = joined;
  cut.bottomRows(6).col(0).array() = cut.bottomRows(6).col(0).array() * 0.4 + 0.6;  // the right quad moved
  EXPECT_EQ(uv_seams(joined, vertices).rows(), 0);
  const Eigen::MatrixXd seams = uv_seams(cut, vertices);
  ASSERT_EQ(seams.rows(), 1);
  // Vertex 1 first on both sides: (0.5, 0) in the left quad, (0.8, 0) in the moved right one.
  Eigen::Matrix<double, 1, 8> expected;
  expected << 0.5, 0, 0.5, 1, 0.8, 0, 0.8, 1;
  EXPECT_TRUE(seams.row(0).isApprox(expected, 1e-12)) << seams;
  EXPECT_THROW(uv_seams(cut, vertices.head(9)), InvalidArgument);
}

TEST(GutterPadding, ExtendsEachIslandsBorderIntoItsMarginAndLeavesTheRest) {
  cv::Mat coverage = cv::Mat::zeros(16, 32, CV_8U);
  coverage.colRange(0, 10).setTo(255), coverage.colRange(20, 32).setTo(255);
  cv::Mat map(16, 32, CV_32FC2, cv::Scalar(-7, -7));
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x)
      if (coverage.at<uint8_t>(y, x)) map.at<cv::Vec2f>(y, x) = cv::Vec2f(float(x), float(y));
  const cv::Mat before = map.clone();
  GutterPadding(coverage, 3).pad(map);
  for (int y = 0; y < 16; ++y) {
    for (int x = 10; x < 13; ++x) EXPECT_EQ(map.at<cv::Vec2f>(y, x), cv::Vec2f(9, float(y))) << x;   // left border
    for (int x = 17; x < 20; ++x) EXPECT_EQ(map.at<cv::Vec2f>(y, x), cv::Vec2f(20, float(y))) << x;  // right border
    for (int x = 13; x < 17; ++x) EXPECT_EQ(map.at<cv::Vec2f>(y, x), cv::Vec2f(-7, -7)) << x;       // beyond 3
  }
  cv::Mat covered_after, covered_before;
  map.colRange(0, 10).copyTo(covered_after), before.colRange(0, 10).copyTo(covered_before);
  EXPECT_EQ(cv::norm(covered_after, covered_before, cv::NORM_INF), 0.0);
  EXPECT_THROW(GutterPadding(coverage, 0), InvalidArgument);
}

TEST(SeamStitcher, MeetsTheTwoSidesHalfwayAndLeavesTexelsBeyondItsRadiusAlone) {
  // Two islands, columns 0-19 and 40-63 of a 64 by 64 map; the seam is the left island's right border
  // (u = 20/64) and the right island's left border (u = 40/64), top to bottom. The left holds 1, the right 3.
  cv::Mat coverage = cv::Mat::zeros(64, 64, CV_8U);
  coverage.colRange(0, 20).setTo(255), coverage.colRange(40, 64).setTo(255);
  cv::Mat map(64, 64, CV_32FC1, cv::Scalar(0));
  map.colRange(0, 21).setTo(1), map.colRange(39, 64).setTo(3);  // a texel of gutter filled on each side
  Eigen::MatrixXd seams(1, 8);
  seams << 20 / 64.0, 0, 20 / 64.0, 1, 40 / 64.0, 0, 40 / 64.0, 1;
  const cv::Mat before = map.clone();
  SeamStitcher(seams, coverage, 4).stitch(map);
  for (int y = 8; y < 56; ++y) {  // away from the seam's ends
    const float left = 0.5f * (map.at<float>(y, 19) + map.at<float>(y, 20));
    const float right = 0.5f * (map.at<float>(y, 39) + map.at<float>(y, 40));
    EXPECT_NEAR(left, 2.0f, 0.05f) << y;
    EXPECT_NEAR(right, 2.0f, 0.05f) << y;
    EXPECT_EQ(map.at<float>(y, 14), before.at<float>(y, 14));  // beyond the radius
    EXPECT_GT(map.at<float>(y, 17), map.at<float>(y, 16));      // fading in towards the seam
  }
  EXPECT_THROW(SeamStitcher(seams, coverage, 0.5), InvalidArgument);
  cv::Mat small(32, 32, CV_32FC1, cv::Scalar(0));
  EXPECT_THROW(SeamStitcher(seams, coverage, 4).stitch(small), InvalidArgument);
}

TEST(PushPullFill, FillsGapsSmoothlyWithinTheCoveredRangeAndKeepsCoveredTexels) {
  cv::Mat map(40, 60, CV_32FC1, cv::Scalar(0)), coverage(40, 60, CV_8U, cv::Scalar(0));
  map(cv::Rect(0, 0, 20, 40)).setTo(1.0f);
  coverage(cv::Rect(0, 0, 20, 40)).setTo(255);
  map(cv::Rect(40, 0, 20, 40)).setTo(3.0f);
  coverage(cv::Rect(40, 0, 20, 40)).setTo(255);
  const cv::Mat before = map.clone();
  push_pull_fill(map, coverage);
  cv::Mat difference;
  cv::absdiff(map, before, difference);
  cv::Mat changed_covered = cv::Mat::zeros(difference.size(), difference.type());
  difference.copyTo(changed_covered, coverage);
  EXPECT_EQ(cv::countNonZero(changed_covered), 0);  // covered texels exactly as they were
  for (int x = 20; x < 40; ++x) {
    const float value = map.at<float>(20, x);
    EXPECT_GE(value, 1.0f);
    EXPECT_LE(value, 3.0f);
    EXPECT_GE(value + 1e-5f, map.at<float>(20, x - 1)) << x;  // rises from one island to the other
  }
  // Nothing covered or everything covered: the map is left alone.
  cv::Mat none = before.clone();
  push_pull_fill(none, cv::Mat::zeros(40, 60, CV_8U));
  EXPECT_EQ(cv::norm(none, before, cv::NORM_INF), 0);
  EXPECT_THROW(push_pull_fill(none, cv::Mat::zeros(4, 6, CV_8U)), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
