#include <facesynth/errors.h>
#include <facesynth/warp.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <functional>
#include <limits>

#include "warp_test_support.h"

namespace facesynth {
namespace {

using testing::jittered;
using testing::scattered_points;
using testing::smallest_jacobian;

double worst_map_difference(const Points& target, const Points& source, cv::Size size) {
  WarpOptions direct, coarse;
  direct.grid_step = 1;
  cv::Mat exact, fast, difference;
  warp_map(target, source, size, direct, exact);
  warp_map(target, source, size, coarse, fast);
  cv::absdiff(exact, fast, difference);
  return cv::norm(difference, cv::NORM_INF);
}

// Alignment's point pairs for every other sample frame against the first (landmarks, forehead points, the
// frame pinned to the head-motion similarity), merged as alignment merges them: real face motion.
struct FacePairs {
  Points target, source;
  WarpOptions options;
};
std::vector<FacePairs> real_face_pairs(cv::Size& size) {
  const auto faces = testing::sample_faces();
  const LandmarkDetector detector;
  const cv::Mat first = read_image(faces[0]).pixels;
  size = first.size();
  const Points neutral = detector.detect(first, "first");
  const Points frame = border_points(first.size(), 6);
  std::vector<FacePairs> pairs;
  for (size_t i = 1; i < faces.size(); i += 2) {
    const Points other = detector.detect(read_image(faces[i]).pixels, faces[i].string());
    Points target(75 + frame.rows(), 2), source(75 + frame.rows(), 2);
    target << with_forehead_points(neutral), frame;
    source << with_forehead_points(other), apply_similarity(invert_similarity(fit_similarity(other, neutral)), frame);
    const AlignmentOptions alignment;
    FacePairs pair;
    merge_close_points(target, source,
                       alignment.merge_fraction * (neutral.colwise().maxCoeff() - neutral.colwise().minCoeff()).norm(),
                       alignment.merge_stretch, pair.target, pair.source);
    pairs.push_back(pair);
  }
  return pairs;
}


}  // namespace

namespace {

TEST(WarpMap, CoarseGridMatchesDirectEvaluationOnRealFaceMotion) {
  cv::Size size;
  double worst = 0;
  for (const FacePairs& pair : real_face_pairs(size))
    worst = std::max(worst, worst_map_difference(pair.target, pair.source, size));
  RecordProperty("worst_map_error_px", std::to_string(worst));
  EXPECT_LT(worst, 0.1);  // pixels, over the whole frame including its border
}

// |f(map(y)) - y| over every pixel y of a map (how far the map is from f's inverse): mean, 99.9th
// percentile, largest.
struct RoundTrip {
  double mean, p999, largest;
};
RoundTrip round_trip_error(const BandedWarpMap& f, const cv::Mat& map) {
  Points found(map.total(), 2);
  for (int y = 0; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x) {
      const cv::Vec2f at = map.at<cv::Vec2f>(y, x);
      found.row(Eigen::Index(y) * map.cols + x) << at[0], at[1];
    }
  const Points back = f.spline_at(found);
  std::vector<double> errors;
  for (int y = 0; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x) errors.push_back((back.row(Eigen::Index(y) * map.cols + x) - Eigen::RowVector2d(x, y)).norm());
  std::sort(errors.begin(), errors.end());
  double sum = 0;
  for (const double e : errors) sum += e;
  return {sum / double(errors.size()), errors[errors.size() * 999 / 1000], errors.back()};
}

TEST(BandedWarpMapInverse, InvertsRealFaceWarpsWhereATpsFittedTheOtherWayIsPixelsOff) {
  // The post-warp's case: alignment's map f for real face motion, and its inverse, against the exact f.
  cv::Size size;
  RoundTrip worst{0, 0, 0}, reversed_worst{0, 0, 0};
  for (const FacePairs& pair : real_face_pairs(size)) {
    const BandedWarpMap forward(pair.target, pair.source, size, pair.options);
    const BandedWarpMap inverse = BandedWarpMap::inverse(pair.target, pair.source, size, pair.options);
    cv::Mat map, reversed;
    inverse.all_rows(map);
    warp_map(pair.source, pair.target, size, pair.options, reversed);  // a TPS fitted the other way
    const RoundTrip error = round_trip_error(forward, map), other = round_trip_error(forward, reversed);
    worst = {std::max(worst.mean, error.mean), std::max(worst.p999, error.p999), std::max(worst.largest, error.largest)};
    reversed_worst = {std::max(reversed_worst.mean, other.mean), std::max(reversed_worst.p999, other.p999),
                      std::max(reversed_worst.largest, other.largest)};
  }
  RecordProperty("worst_inverse_error_px", std::to_string(worst.largest));
  std::printf("round trip through the inverse, worst frame: mean %.4f, 99.9th percentile %.3f, largest %.3f px; "
              "through a TPS fitted the other way: %.3f, %.3f, %.3f px\n", worst.mean, worst.p999, worst.largest,
              reversed_worst.mean, reversed_worst.p999, reversed_worst.largest);
  EXPECT_LT(worst.mean, 0.01);
  EXPECT_LT(worst.p999, 0.5);  // near the points of the most stretched frame (a laugh)
  EXPECT_LT(worst.largest, 2.5);
  EXPECT_GT(reversed_worst.mean, 1.0);  // what the inverse replaces
}

TEST(BandedWarpMapInverse, ItsSplineHitsThePointsAndItsMapTakesThemBack) {
  // A smooth random warp f (target -> source): f at the target points is the source points, the inverse's
  // map at the source points is the target points, and between the points the inverse inverts f.
  const cv::Size size(320, 240);
  const Points target = scattered_points(20, size, 3);
  Points source = target;
  for (Eigen::Index i = 0; i < source.rows(); ++i)
    source.row(i) += Eigen::RowVector2d(4.0 * std::sin(0.05 * target(i, 1)), 3.0 * std::cos(0.04 * target(i, 0)));
  const WarpOptions options;
  const BandedWarpMap forward(target, source, size, options);
  const BandedWarpMap inverse = BandedWarpMap::inverse(target, source, size, options);
  EXPECT_LT((forward.spline_at(target) - source).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((inverse.spline_at(target) - source).cwiseAbs().maxCoeff(), 1e-6);  // the same spline
  cv::Mat map;
  inverse.all_rows(map);
  double worst = 0;  // the inverse's positions, bilinearly, at the source points
  for (Eigen::Index i = 0; i < source.rows(); ++i) {
    const int x = int(source(i, 0)), y = int(source(i, 1));
    const float fx = float(source(i, 0) - x), fy = float(source(i, 1) - y);
    const cv::Vec2f back = (1 - fy) * ((1 - fx) * map.at<cv::Vec2f>(y, x) + fx * map.at<cv::Vec2f>(y, x + 1)) +
                           fy * ((1 - fx) * map.at<cv::Vec2f>(y + 1, x) + fx * map.at<cv::Vec2f>(y + 1, x + 1));
    worst = std::max(worst, std::hypot(back[0] - target(i, 0), back[1] - target(i, 1)));
  }
  EXPECT_LT(worst, 0.05);  // bilinear reading of a smooth map between pixels
  EXPECT_LT(round_trip_error(forward, map).largest, 0.01);
  Points bad = target;
  bad(0, 0) = std::nan("");
  EXPECT_THROW(forward.spline_at(bad), InvalidArgument);
}

TEST(WarpMap, CoarseGridMatchesDirectEvaluationOnSmoothRandomWarps) {
  const cv::Size size(640, 480);
  const Points target = scattered_points(30, size, 8);
  EXPECT_LT(worst_map_difference(target, jittered(target, 2, 9), size), 0.1);
}

TEST(WarpMap, FoldGuardUnfoldsCrossingPointsAndLeavesOtherWarpsAlone) {
  // Two points dragged past each other (as an animator can drag empties): the interpolating spline folds.
  const cv::Size size(240, 200);
  Points target(border_points(size, 4).rows() + 3, 2), source(target.rows(), 2);
  Points moving(3, 2), moved(3, 2);
  moving << 90, 100, 150, 100, 120, 140;
  moved << 150, 104, 90, 96, 120, 140;
  target << border_points(size, 4), moving;
  source << border_points(size, 4), moved;
  WarpOptions unguarded, guarded;
  unguarded.fold_guard = false;
  cv::Mat folded, unfolded;
  warp_map(target, source, size, unguarded, folded);
  warp_map(target, source, size, guarded, unfolded);
  EXPECT_LT(smallest_jacobian(folded), 0.0);
  EXPECT_GT(smallest_jacobian(unfolded), 0.0);
  // A warp that does not fold is computed exactly as without the guard.
  Points gentle = source;
  gentle.bottomRows(3) = moving.array() + 4.0;
  cv::Mat a, b;
  warp_map(target, gentle, size, unguarded, a);
  warp_map(target, gentle, size, guarded, b);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

TEST(WarpMap, IdentityPointsGiveTheIdentityWarp) {
  const cv::Mat image = read_image(testing::sample_faces()[2]).pixels;
  const Points points = scattered_points(30, image.size(), 10);
  cv::Mat map, warped;
  warp_map(points, points, image.size(), {}, map);
  remap_image(image, map, warped);
  EXPECT_LT(testing::max_abs_difference(warped, image), 1e-4);
}


}  // namespace
}  // namespace facesynth
