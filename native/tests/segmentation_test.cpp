#include <facesynth/errors.h>
#include <facesynth/segmentation.h>

#include <map>
#include <random>

#include "test_support.h"

namespace facesynth {
namespace {

constexpr int G = 16;

// T prototypes whose cells move by their cluster's random motion (plus a little noise).
std::vector<cv::Mat> planted_motion(const cv::Mat& clusters, int T, unsigned seed, double noise = 0.05) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  double most = 0;
  cv::minMaxLoc(clusters, nullptr, &most);
  std::vector<cv::Mat> motions;
  for (int t = 0; t < T; ++t) {
    std::vector<cv::Vec2f> cluster_motion;
    for (int c = 0; c <= int(most); ++c) cluster_motion.emplace_back(float(3 * normal(random)), float(3 * normal(random)));
    cv::Mat m(G, G, CV_32FC2);
    for (int r = 0; r < G; ++r)
      for (int c = 0; c < G; ++c)
        m.at<cv::Vec2f>(r, c) = cluster_motion[size_t(clusters.at<int>(r, c))] +
                                cv::Vec2f(float(noise * normal(random)), float(noise * normal(random)));
    motions.push_back(m);
  }
  return motions;
}

cv::Mat mirrored(const cv::Mat& motion) {
  cv::Mat out(motion.size(), CV_32FC2);
  for (int r = 0; r < G; ++r)
    for (int c = 0; c < G; ++c) {
      const cv::Vec2f m = motion.at<cv::Vec2f>(r, G - 1 - c);
      out.at<cv::Vec2f>(r, c) = cv::Vec2f(-m[0], m[1]);
    }
  return out;
}

const cv::Mat all_cells(G, G, CV_8UC1, cv::Scalar(255));
const cv::Size frame(320, 320);

Points grid_points() {  // one feature point at the centre of every fourth cell
  Points p(16, 2);
  for (int i = 0; i < 16; ++i) p.row(i) << (4 * (i % 4) + 2.5) * 20, (4 * (i / 4) + 2.5) * 20;
  return p;
}

// True when two labellings are the same partition (labels may be renumbered).
bool same_partition(const cv::Mat& a, const cv::Mat& b) {
  std::map<int, int> forward, backward;
  for (int i = 0; i < G * G; ++i) {
    const int x = a.at<int>(i), y = b.at<int>(i);
    if (forward.emplace(x, y).first->second != y || backward.emplace(y, x).first->second != x) return false;
  }
  return true;
}

cv::Mat halves() {
  cv::Mat clusters(G, G, CV_32S);
  for (int r = 0; r < G; ++r)
    for (int c = 0; c < G; ++c) clusters.at<int>(r, c) = c < G / 2 ? 0 : 1;
  return clusters;
}

TEST(Segmentation, SplitsIndependentHalvesAlongTheirBoundary) {
  const cv::Mat planted = halves();
  const Segmentation s = segment_face(planted_motion(planted, 10, 1), all_cells, grid_points(), frame);
  EXPECT_EQ(s.region_count, 2);
  EXPECT_TRUE(same_partition(s.cell_labels, planted));
  EXPECT_GT(s.mean_within_correlation, 0.95);
  // Controlling points: the left half's points belong to its region only.
  const int left = s.cell_labels.at<int>(0, 0);
  for (int p : s.region_points[size_t(left)]) EXPECT_LT(grid_points()(p, 0), 160 + 20 * 1.71) << p;
  EXPECT_EQ(s.pixel_labels().at<int>(100, 10), left);
}

TEST(Segmentation, RegionCountCriterionFindsThePlantedClusters) {
  for (int planted_count : {3, 4, 6}) {
    cv::Mat planted(G, G, CV_32S);
    for (int r = 0; r < G; ++r)
      for (int c = 0; c < G; ++c) planted.at<int>(r, c) = (r * planted_count / G + c * 7 / G) % planted_count;
    const Segmentation s = segment_face(planted_motion(planted, 12, 2), all_cells, grid_points(), frame);
    EXPECT_EQ(s.region_count, planted_count);
    EXPECT_TRUE(same_partition(s.cell_labels, planted)) << planted_count;
  }
}

TEST(Segmentation, MirroredPrototypesMakeTheRegionsSymmetric) {
  // Left third, middle, right third: the sides move as mirror images of each other plus independent parts.
  cv::Mat planted(G, G, CV_32S);
  for (int r = 0; r < G; ++r)
    for (int c = 0; c < G; ++c) planted.at<int>(r, c) = (c < 5 ? 0 : c < G - 5 ? 1 : 2) + (r < G / 2 ? 0 : 3);
  std::vector<cv::Mat> motions = planted_motion(planted, 8, 3, 0.3);
  const size_t originals = motions.size();
  for (size_t t = 0; t < originals; ++t) motions.push_back(mirrored(motions[t]));
  const Segmentation s = segment_face(motions, all_cells, grid_points(), frame);
  cv::Mat flipped(G, G, CV_32S);
  for (int r = 0; r < G; ++r)
    for (int c = 0; c < G; ++c) flipped.at<int>(r, c) = s.cell_labels.at<int>(r, G - 1 - c);
  EXPECT_GE(s.region_count, 4);  // not trivially symmetric
  EXPECT_TRUE(same_partition(s.cell_labels, flipped));
}

TEST(Segmentation, IsDeterministic) {
  const cv::Mat planted = halves();
  const auto motions = planted_motion(planted, 6, 4, 1.0);  // noisy: k-means has real choices to make
  SegmentationOptions options;
  options.regions = 5;
  const Segmentation a = segment_face(motions, all_cells, grid_points(), frame, options);
  const Segmentation b = segment_face(motions, all_cells, grid_points(), frame, options);
  EXPECT_EQ(cv::norm(a.cell_labels, b.cell_labels, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.region_points, b.region_points);
}

TEST(Segmentation, MergesSpeckleIntoTheSurroundingRegion) {
  cv::Mat planted = halves();
  planted.at<int>(4, 3) = 2;  // a two-cell island moving on its own
  planted.at<int>(4, 4) = 2;
  SegmentationOptions options;
  options.regions = 3;
  const Segmentation s = segment_face(planted_motion(planted, 10, 5), all_cells, grid_points(), frame, options);
  EXPECT_EQ(s.region_count, 2);
  EXPECT_EQ(s.cell_labels.at<int>(4, 3), s.cell_labels.at<int>(0, 0));
}

TEST(Segmentation, OnlyFaceCellsAreLabelled) {
  cv::Mat cells = all_cells.clone();
  cells.rowRange(0, 3).setTo(0);
  const Segmentation s = segment_face(planted_motion(halves(), 6, 6), cells, grid_points(), frame);
  EXPECT_EQ(s.cell_labels.at<int>(1, 5), -1);
  EXPECT_GE(s.cell_labels.at<int>(5, 5), 0);
}

TEST(Segmentation, EveryRegionHasControllingPoints) {
  cv::Mat planted(G, G, CV_32S);
  for (int r = 0; r < G; ++r)
    for (int c = 0; c < G; ++c) planted.at<int>(r, c) = r < 2 ? 1 : 0;  // a thin strip with no point inside
  SegmentationOptions options;
  options.regions = 2;
  const Segmentation s = segment_face(planted_motion(planted, 8, 7), all_cells, grid_points(), frame, options);
  for (const auto& points : s.region_points) EXPECT_GE(points.size(), 3u);
}

TEST(Segmentation, RefusesMotionlessAndMalformedInput) {
  const std::vector<cv::Mat> still(4, cv::Mat(G, G, CV_32FC2, cv::Scalar::all(1.5)));
  try {
    segment_face(still, all_cells, grid_points(), frame);
    FAIL();
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("identical"), std::string::npos) << error.what();
  }
  EXPECT_THROW(segment_face({still[0]}, all_cells, grid_points(), frame), InvalidArgument);
  EXPECT_THROW(segment_face({still[0], cv::Mat(8, 8, CV_32FC2)}, all_cells, grid_points(), frame), InvalidArgument);
  cv::Mat few = cv::Mat::zeros(G, G, CV_8UC1);
  few.at<unsigned char>(3, 3) = 255;
  EXPECT_THROW(segment_face(planted_motion(halves(), 4, 8), few, grid_points(), frame), InvalidArgument);
}

TEST(CellMotion, AveragesEachCellsPixels) {
  cv::Mat motion(40, 60, CV_32FC2, cv::Scalar(1, 2));
  motion(cv::Rect(0, 0, 15, 10)).setTo(cv::Scalar(5, -3));  // exactly cell (0, 0) of a 4 by 4 grid
  const cv::Mat cells = cell_motion(motion, 4);
  EXPECT_EQ(cells.at<cv::Vec2f>(0, 0), cv::Vec2f(5, -3));
  EXPECT_EQ(cells.at<cv::Vec2f>(3, 3), cv::Vec2f(1, 2));
  EXPECT_THROW(cell_motion(motion, 41), InvalidArgument);
  cv::Mat mask = cv::Mat::zeros(40, 60, CV_8UC1);
  mask(cv::Rect(0, 0, 30, 20)).setTo(255);
  const cv::Mat inside = face_cells(mask, 4);
  EXPECT_EQ(cv::countNonZero(inside), 4);
}

}  // namespace
}  // namespace facesynth
