#include <facesynth/errors.h>
#include <facesynth/alignment.h>
#include <facesynth/face_layout.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/warp.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <functional>
#include <limits>

#include "test_support.h"

namespace facesynth {
namespace {

Points scattered_points(int count, cv::Size size, unsigned seed) {
  cv::RNG rng(seed);
  Points points(count, 2);
  for (int i = 0; i < count; ++i) points.row(i) << rng.uniform(0.1, 0.9) * size.width, rng.uniform(0.1, 0.9) * size.height;
  return points;
}

Points jittered(const Points& points, double sigma, unsigned seed) {
  cv::RNG rng(seed);
  Points moved = points;
  for (Eigen::Index i = 0; i < moved.rows(); ++i) moved.row(i) += Eigen::RowVector2d(rng.gaussian(sigma), rng.gaussian(sigma));
  return moved;
}

// Energy of the difference-of-Gaussians band (σ 0.5 minus σ 2): the fine detail a warp can blur.
double detail_energy(const cv::Mat& image, const cv::Rect& inside) {
  cv::Mat fine, coarse;
  cv::GaussianBlur(image, fine, cv::Size(0, 0), 0.5);
  cv::GaussianBlur(image, coarse, cv::Size(0, 0), 2.0);
  const cv::Mat band = (fine - coarse)(inside);
  return cv::norm(band, cv::NORM_L2SQR);
}

TEST(ThinPlateSpline, InterpolatesThePointsExactly) {
  const Points from = scattered_points(40, {800, 600}, 1);
  const Points to = jittered(from, 15, 2);
  const ThinPlateSpline spline(from, to);
  EXPECT_LT((spline(from) - to).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(ThinPlateSpline, ReproducesAffineMapsEverywhere) {
  const Points from = scattered_points(20, {500, 500}, 3);
  Eigen::Matrix2d linear;
  linear << 1.1, 0.2, -0.15, 0.9;
  const Eigen::RowVector2d shift(12.5, -7.0);
  const Points to = (from * linear.transpose()).rowwise() + shift;
  const ThinPlateSpline spline(from, to);
  const Points probes = scattered_points(100, {900, 900}, 4).array() - 200;  // far outside the points too
  const Points expected = (probes * linear.transpose()).rowwise() + shift;
  EXPECT_LT((spline(probes) - expected).cwiseAbs().maxCoeff(), 1e-6);
}

// The spline's own log (warp.cpp) against a textbook TPS: the dense system solved with std::log, evaluated
// term by term (in kilopixels: in pixels the system is too badly conditioned for a plain LU).
TEST(ThinPlateSpline, MatchesATextbookSolveWithTheStandardLog) {
  const Points from = scattered_points(70, {1024, 1024}, 5) / 1000, to = jittered(from * 1000, 12, 6) / 1000;
  const auto kernel = [](double r2) { return r2 > 0 ? r2 * std::log(r2) : 0.0; };
  const Eigen::Index n = from.rows();
  Eigen::MatrixXd system = Eigen::MatrixXd::Zero(n + 3, n + 3), rhs = Eigen::MatrixXd::Zero(n + 3, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) system(i, j) = kernel((from.row(i) - from.row(j)).squaredNorm());
    system.block(i, n, 1, 3) << 1, from(i, 0), from(i, 1);
    system.block(n, i, 3, 1) << 1, from(i, 0), from(i, 1);
  }
  rhs.topRows(n) = to;
  const Eigen::MatrixXd solution = system.fullPivLu().solve(rhs);
  const ThinPlateSpline spline(from, to);
  const Points probes = (scattered_points(500, {1400, 1400}, 7).array() - 200) / 1000;
  double worst = 0;
  for (Eigen::Index p = 0; p < probes.rows(); ++p) {
    Eigen::RowVector2d value = solution.row(n) + probes(p, 0) * solution.row(n + 1) + probes(p, 1) * solution.row(n + 2);
    for (Eigen::Index i = 0; i < n; ++i) value += kernel((probes.row(p) - from.row(i)).squaredNorm()) * solution.row(i);
    worst = std::max(worst, (spline(Eigen::Vector2d(probes.row(p).transpose())).transpose() - value).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst * 1000, 1e-7);  // pixels
}

TEST(ThinPlateSpline, RefusesDegeneratePointSets) {
  Points collinear(5, 2);
  for (int i = 0; i < 5; ++i) collinear.row(i) << i, 2 * i;
  EXPECT_THROW(ThinPlateSpline(collinear, collinear), InvalidArgument);
  Points conflicting = scattered_points(6, {100, 100}, 5);
  conflicting.row(5) = conflicting.row(0);
  Points targets = conflicting;
  targets(5, 0) += 10;
  EXPECT_THROW(ThinPlateSpline(conflicting, targets), InvalidArgument);
  EXPECT_NO_THROW(ThinPlateSpline(conflicting, conflicting));  // duplicated but consistent
  Points with_nan = scattered_points(6, {100, 100}, 6);
  with_nan(2, 1) = std::nan("");
  EXPECT_THROW(ThinPlateSpline(with_nan, with_nan), InvalidArgument);
  EXPECT_THROW(ThinPlateSpline(scattered_points(2, {100, 100}, 7), scattered_points(2, {100, 100}, 7)), InvalidArgument);
}

double worst_map_difference(const Points& target, const Points& source, cv::Size size, double merge = 0) {
  WarpOptions direct, coarse;
  direct.grid_step = 1;
  direct.merge_distance = coarse.merge_distance = merge;
  cv::Mat exact, fast, difference;
  warp_map(target, source, size, direct, exact);
  warp_map(target, source, size, coarse, fast);
  cv::absdiff(exact, fast, difference);
  return cv::norm(difference, cv::NORM_INF);
}

// Alignment's point pairs for every other sample frame against the first (landmarks, forehead points, the
// frame pinned to the head-motion similarity), with alignment's merge distance: real face motion.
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
    FacePairs pair;
    pair.target.resize(75 + frame.rows(), 2), pair.source.resize(75 + frame.rows(), 2);
    pair.target << with_forehead_points(neutral), frame;
    pair.source << with_forehead_points(other), apply_similarity(invert_similarity(fit_similarity(other, neutral)), frame);
    pair.options.merge_distance = 0.02 * (neutral.colwise().maxCoeff() - neutral.colwise().minCoeff()).norm();
    pairs.push_back(pair);
  }
  return pairs;
}

TEST(WarpMap, CoarseGridMatchesDirectEvaluationOnRealFaceMotion) {
  cv::Size size;
  double worst = 0;
  for (const FacePairs& pair : real_face_pairs(size))
    worst = std::max(worst, worst_map_difference(pair.target, pair.source, size, pair.options.merge_distance));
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

// The smallest Jacobian determinant of a map, by central differences (<= 0: the warp folds).
double smallest_jacobian(const cv::Mat& map) {
  double smallest = 1e300;
  for (int y = 1; y + 1 < map.rows; ++y)
    for (int x = 1; x + 1 < map.cols; ++x) {
      const cv::Vec2f dx = (map.at<cv::Vec2f>(y, x + 1) - map.at<cv::Vec2f>(y, x - 1)) * 0.5f;
      const cv::Vec2f dy = (map.at<cv::Vec2f>(y + 1, x) - map.at<cv::Vec2f>(y - 1, x)) * 0.5f;
      smallest = std::min(smallest, double(dx[0] * dy[1] - dx[1] * dy[0]));
    }
  return smallest;
}

TEST(MergeClosePoints, KeepsAClosedMouthOpeningFromFoldingTheWarp) {
  // Inner lips 1.4 px apart in one face, 22 px apart in the other: without merging the TPS folds.
  const cv::Size size(200, 200);
  Points target = border_points(size, 4), source = target;
  Points mouth_target(4, 2), mouth_source(4, 2);
  mouth_target << 80, 100, 120, 100, 100, 99.3, 100, 100.7;
  mouth_source << 80, 100, 120, 100, 100, 89, 100, 111;
  Points all_target(target.rows() + 4, 2), all_source(target.rows() + 4, 2);
  all_target << target, mouth_target;
  all_source << source, mouth_source;
  WarpOptions plain, merged;
  plain.fold_guard = merged.fold_guard = false;  // this test is about merging alone
  merged.merge_distance = 4;
  cv::Mat folded, smooth;
  warp_map(all_target, all_source, size, plain, folded);
  warp_map(all_target, all_source, size, merged, smooth);
  EXPECT_LT(smallest_jacobian(folded), 0.0);
  EXPECT_GT(smallest_jacobian(smooth), 0.0);
  Points t, s;
  merge_close_points(all_target, all_source, 4, 3, t, s);
  ASSERT_EQ(t.rows(), all_target.rows() - 1);
  EXPECT_NEAR(t(t.rows() - 1, 1), 100.0, 1e-9);  // the merged pair sits at its mean, on both sides
  EXPECT_NEAR(s(s.rows() - 1, 1), 100.0, 1e-9);
  // Close pairs that keep their distance are left alone.
  merge_close_points(all_target, all_target.array() + 5.0, 4, 3, t, s);
  EXPECT_EQ(t.rows(), all_target.rows());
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

TEST(RemapImage, LanczosKeepsFarMoreDetailThanBilinearOverAWarpAndBack) {
  const cv::Mat image = read_image(testing::sample_faces()[4]).pixels;
  const cv::Size size = image.size();
  const Points target = scattered_points(40, size, 11);
  const Points source = jittered(target, 6, 12);
  cv::Mat forward_map, backward_map;
  warp_map(target, source, size, {}, forward_map);
  warp_map(source, target, size, {}, backward_map);
  cv::Mat there, back, there_linear, back_linear;
  remap_image(image, forward_map, there);
  remap_image(there, backward_map, back);
  cv::remap(image, there_linear, forward_map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(there_linear, back_linear, backward_map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const cv::Rect inside(size.width / 4, size.height / 4, size.width / 2, size.height / 2);
  const double original = detail_energy(image, inside);
  const double lanczos = detail_energy(back, inside) / original;
  const double bilinear = detail_energy(back_linear, inside) / original;
  RecordProperty("lanczos_detail_kept", std::to_string(lanczos));
  RecordProperty("bilinear_detail_kept", std::to_string(bilinear));
  EXPECT_GT(lanczos, 0.85);
  EXPECT_GT(lanczos, bilinear + 0.1);
}

// Lanczos-4 evaluated directly, in double: the weights sinc(d) sinc(d / 4) at the 8 taps around x, normalised
// to sum to one, at x's sub-pixel phase rounded to 1/1024 (remap_image's table), taps mirrored at the edges.
double reference_lanczos(const cv::Mat& plane, double x, double y) {
  const auto weights = [](double coordinate, int& first, double w[8]) {
    const double whole = std::floor(coordinate);
    const double phase = std::floor((coordinate - whole) * 1024 + 0.5) / 1024;
    first = int(whole) - 3;
    double total = 0;
    for (int k = 0; k < 8; ++k) {
      const double d = phase + 3 - k;
      w[k] = std::abs(d) < 1e-12 ? 1.0 : 4 * std::sin(CV_PI * d) * std::sin(CV_PI * d / 4) / (CV_PI * CV_PI * d * d);
      total += w[k];
    }
    for (int k = 0; k < 8; ++k) w[k] /= total;
  };
  int first_x = 0, first_y = 0;
  double wx[8], wy[8];
  weights(x, first_x, wx);
  weights(y, first_y, wy);
  double sum = 0;
  for (int r = 0; r < 8; ++r)
    for (int k = 0; k < 8; ++k)
      sum += wy[r] * wx[k] *
             plane.at<float>(cv::borderInterpolate(first_y + r, plane.rows, cv::BORDER_REFLECT_101),
                             cv::borderInterpolate(first_x + k, plane.cols, cv::BORDER_REFLECT_101));
  return sum;
}

TEST(RemapImage, MatchesADirectLanczosSumInsideAndAtMirroredEdges) {
  // A rotated, zoomed map whose corners leave the source (mirrored taps), on a real face; 1 and 3 planes.
  const cv::Mat image = read_image(testing::sample_faces()[2]).pixels;
  const cv::Size size(157, 131);  // odd: rows end mid-batch
  cv::Mat source_image;
  cv::resize(image, source_image, size, 0, 0, cv::INTER_AREA);
  cv::Mat map(size, CV_32FC2);
  const double c = 1.07 * std::cos(0.2), s = 1.07 * std::sin(0.2);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double dx = x - 70.3, dy = y - 60.8;
      map.at<cv::Vec2f>(y, x) = cv::Vec2f(float(75 + c * dx - s * dy), float(62 + s * dx + c * dy));
    }
  std::vector<cv::Mat> channels;
  cv::split(source_image, channels);
  for (const int planes : {1, 3}) {
    cv::Mat resampled;
    if (planes == 1) remap_image(channels[1], map, resampled);
    else remap_image(source_image, map, resampled);
    double worst = 0;
    int mirrored = 0;
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const cv::Vec2f p = map.at<cv::Vec2f>(y, x);
        mirrored += p[0] < 3 || p[1] < 3 || p[0] > size.width - 5 || p[1] > size.height - 5;
        // Positions outside the source read the edge fill (checked below).
        if (p[0] < 0 || p[1] < 0 || p[0] > size.width - 1 || p[1] > size.height - 1) continue;
        for (int ch = 0; ch < planes; ++ch) {
          const double expected = reference_lanczos(channels[size_t(planes == 1 ? 1 : ch)], p[0], p[1]);
          worst = std::max(worst, std::abs(resampled.ptr<float>(y)[x * planes + ch] - expected));
        }
      }
    EXPECT_GT(mirrored, size.area() / 10) << planes;
    EXPECT_LT(worst, 2e-5) << planes << " plane(s)";  // float sums of 64 products of values in [0, 1]
  }
  // Outside (a head moved 60 px down uncovers the frame's top): the nearest edge line averaged over a window
  // as wide on each side as the position is far out — not a mirror image of what lies 60 px inside (hair,
  // in a portrait), nor each edge pixel repeated as a streak — faded in over the first 4 px; never a crash
  // for NaN or huge coordinates.
  const cv::Mat& plane = channels[0];
  // Mean of the line `value(j)`, j < n, over [a, b] clipped to [-0.5, n - 0.5], pixel j covering [j - 0.5, j + 0.5].
  const auto line_mean = [](const std::function<double(int)>& value, int n, double a, double b) {
    a = std::max(a, -0.5), b = std::min(b, n - 0.5);
    double sum = 0;
    for (int j = 0; j < n; ++j) sum += value(j) * std::max(0.0, std::min(b, j + 0.5) - std::max(a, j - 0.5));
    return sum / (b - a);
  };
  const auto top = [&](int j) { return double(plane.at<float>(0, j)); };
  const auto right = [&](int j) { return double(plane.at<float>(j, size.width - 1)); };
  const auto bottom = [&](int j) { return double(plane.at<float>(size.height - 1, j)); };
  const auto left = [&](int j) { return double(plane.at<float>(j, 0)); };
  cv::Mat far(1, 5, CV_32FC2), edge;
  far.at<cv::Vec2f>(0, 0) = cv::Vec2f(40.0f, -60.0f);
  far.at<cv::Vec2f>(0, 1) = cv::Vec2f(size.width + 1e9f, 30.0f);
  far.at<cv::Vec2f>(0, 2) = cv::Vec2f(std::numeric_limits<float>::quiet_NaN(), -1e30f);
  far.at<cv::Vec2f>(0, 3) = cv::Vec2f(-5.0f, size.height + 12.0f);
  far.at<cv::Vec2f>(0, 4) = cv::Vec2f(70.0f, -2.0f);  // within the fade
  remap_image(plane, far, edge);
  EXPECT_NEAR(edge.at<float>(0, 0), line_mean(top, size.width, 40 - 60, 40 + 60), 1e-5);
  EXPECT_NEAR(edge.at<float>(0, 1), line_mean(right, size.height, 30 - 1e9, 30 + 1e9), 1e-5);
  EXPECT_NEAR(edge.at<float>(0, 2), plane.at<float>(0, 0), 1e-6);
  const double row_share = 13.0 / 18.0;  // 13 px below the last row, 5 px left of the first column
  EXPECT_NEAR(edge.at<float>(0, 3),
              row_share * line_mean(bottom, size.width, -13, 13) +
                  (1 - row_share) * line_mean(left, size.height, size.height - 14, size.height + 12), 1e-5);
  EXPECT_NEAR(edge.at<float>(0, 4),
              0.5 * reference_lanczos(plane, 70, 0) + 0.5 * line_mean(top, size.width, 70 - 2, 70 + 2), 1e-5);
}

TEST(BandedWarpMap, GivesWarpMapsRowsAndRemapToTheBit) {
  // Any row range (here ones that start and end mid-cell), and the banded remap, against the whole map.
  const cv::Mat image = read_image(testing::sample_faces()[5]).pixels;
  const cv::Size size = image.size();
  const Points target = scattered_points(40, size, 21), source = jittered(target, 8, 22);
  cv::Mat whole;
  warp_map(target, source, size, {}, whole);
  const BandedWarpMap bands(target, source, size, {});
  ASSERT_EQ(bands.size(), size);
  for (const auto& [y0, y1] : {std::pair{0, 8}, std::pair{5, 23}, std::pair{size.height - 13, size.height}}) {
    cv::Mat rows;
    bands.rows(y0, y1, rows);
    EXPECT_EQ(cv::norm(rows, whole.rowRange(y0, y1), cv::NORM_INF), 0.0) << y0 << ".." << y1;
  }
  std::vector<cv::Mat> planes;
  cv::split(image, planes);
  cv::Mat through_whole, through_bands;
  remap_planes(planes, whole, through_whole);
  remap_planes(planes, bands, through_bands);
  EXPECT_EQ(cv::norm(through_whole, through_bands, cv::NORM_INF), 0.0);
  cv::Mat rows;
  EXPECT_THROW(bands.rows(3, 3, rows), InvalidArgument);
  EXPECT_THROW(bands.rows(0, size.height + 1, rows), InvalidArgument);
}

TEST(BandedWarpMap, ResamplesHalfSizePlanesAtTheMeansOfTheMapsBlocks) {
  // Odd sizes, so the last half row and column take one full row or column; a grid step of 5 makes bands
  // of 5 rows, whose half rows straddle two bands.
  const cv::Mat image = read_image(testing::sample_faces()[5]).pixels;
  for (const int step : {8, 5}) {
    const cv::Size size(301, 203), half((size.width + 1) / 2, (size.height + 1) / 2);
    const Points target = scattered_points(30, size, 31), source = jittered(target, 6, 32);
    WarpOptions options;
    options.grid_step = step;
    cv::Mat whole, source_image;
    warp_map(target, source, size, options, whole);
    cv::resize(image, source_image, size);
    std::vector<cv::Mat> planes, half_planes(2);
    cv::split(source_image, planes);
    for (int k = 0; k < 2; ++k) cv::resize(planes[size_t(k)], half_planes[size_t(k)], half, 0, 0, cv::INTER_AREA);
    // The expected half map, written out: the 2 by 2 means of the whole map, in half-size coordinates.
    cv::Mat half_map(half, CV_32FC2);
    for (int j = 0; j < half.height; ++j)
      for (int i = 0; i < half.width; ++i) {
        const int x0 = 2 * i, x1 = std::min(2 * i + 1, size.width - 1), y0 = 2 * j, y1 = std::min(2 * j + 1, size.height - 1);
        const cv::Vec2f mean = 0.25f * ((whole.at<cv::Vec2f>(y0, x0) + whole.at<cv::Vec2f>(y0, x1)) +
                                        (whole.at<cv::Vec2f>(y1, x0) + whole.at<cv::Vec2f>(y1, x1)));
        half_map.at<cv::Vec2f>(j, i) = cv::Vec2f(0.5f * mean[0] - 0.25f, 0.5f * mean[1] - 0.25f);
      }
    const BandedWarpMap bands(target, source, size, options);
    cv::Mat full_out, expected_full;
    std::vector<cv::Mat> half_out;
    remap_planes(planes, half_planes, bands, full_out, half_out);
    remap_planes(planes, whole, expected_full);
    EXPECT_EQ(cv::norm(full_out, expected_full, cv::NORM_INF), 0.0) << step;
    ASSERT_EQ(half_out.size(), 2u);
    for (int k = 0; k < 2; ++k) {
      cv::Mat expected;
      remap_planes({half_planes[size_t(k)]}, half_map, expected);
      ASSERT_EQ(half_out[size_t(k)].size(), half);
      EXPECT_EQ(cv::norm(half_out[size_t(k)], expected, cv::NORM_INF), 0.0) << step << " plane " << k;
    }
    EXPECT_THROW(remap_planes(planes, {planes[0]}, bands, full_out, half_out), InvalidArgument);  // not half size
  }
}

TEST(BandedWarpMap, ExtendsTheFrameEdgesItIsGivenPastTheSource) {
  // A map that reads 40 px below each pixel: the bottom rows read past the source, and extend the edges
  // given instead of the planes' own; every position inside reads the same pixels.
  const cv::Mat image = read_image(testing::sample_faces()[5]).pixels;
  const cv::Size size(300, 200), half((size.width + 1) / 2, (size.height + 1) / 2);
  const Points target = scattered_points(30, size, 41);
  const Points source = target.rowwise() + Eigen::RowVector2d(0, 40);
  const BandedWarpMap bands(target, source, size, WarpOptions{});
  cv::Mat source_image;
  cv::resize(image, source_image, size);
  std::vector<cv::Mat> planes, half_planes(2);
  cv::split(source_image, planes);
  for (int k = 0; k < 2; ++k) cv::resize(planes[size_t(k)], half_planes[size_t(k)], half, 0, 0, cv::INTER_AREA);
  cv::Mat own, given, own_edges;
  std::vector<cv::Mat> own_half, given_half;
  remap_planes(planes, half_planes, bands, own, own_half);
  remap_planes(planes, half_planes, bands, frame_edges(planes), frame_edges(half_planes), own_edges, own_half);
  EXPECT_EQ(cv::norm(own, own_edges, cv::NORM_INF), 0.0);  // its own edges: the default, to the bit
  const std::vector<cv::Mat> grey(planes.size(), cv::Mat(size, CV_32FC1, cv::Scalar(0.5))),
      half_grey(2, cv::Mat(half, CV_32FC1, cv::Scalar(0.5)));
  remap_planes(planes, half_planes, bands, frame_edges(grey), frame_edges(half_grey), given, given_half);
  const cv::Rect inside(0, 0, size.width, size.height - 40 - 8), beyond(0, size.height - 40 + 8, size.width, 40 - 8);
  EXPECT_EQ(cv::norm(own(inside), given(inside), cv::NORM_INF), 0.0);
  EXPECT_LT(cv::norm(given(beyond) - cv::Scalar::all(0.5), cv::NORM_INF), 1e-6);
  EXPECT_GT(cv::norm(own(beyond) - cv::Scalar::all(0.5), cv::NORM_INF), 0.05);
  EXPECT_THROW(remap_planes(planes, half_planes, bands, frame_edges(half_planes), frame_edges(half_planes), given,
                            given_half),
               InvalidArgument);  // edges of another size
  FrameEdges short_line = frame_edges(planes);
  short_line.lines[2].pop_back();
  EXPECT_THROW(remap_planes(planes, half_planes, bands, short_line, frame_edges(half_planes), given, given_half),
               InvalidArgument);  // a left column one pixel short
  EXPECT_THROW(frame_edges({cv::Mat(size, CV_8UC1, cv::Scalar(0))}), InvalidArgument);  // not float
  EXPECT_THROW(frame_edges({}), InvalidArgument);
}

TEST(RemapImage, OnePlaneGivesEachChannelOfThreeToTheBit) {
  // One plane is resampled four pixels per kernel call, several planes one pixel per call: the same
  // operations per output value, inside the frame and where the taps mirror at its edges.
  const cv::Mat image = read_image(testing::sample_faces()[3]).pixels;
  const cv::Size size(301, 203);  // odd widths: rows end mid-batch
  const Points target = border_points(size, 3);
  Points source = target;
  source.col(0) = source.col(0).array() * 1.1 - 12.0;  // pulls the frame's edge inside: mirrored taps
  source.col(1) = source.col(1).array() * 0.95 + 7.3;
  cv::Mat map, colour, source_image;
  cv::resize(image, source_image, size);
  warp_map(target, source, size, {}, map);
  remap_image(source_image, map, colour);
  std::vector<cv::Mat> channels;
  cv::split(source_image, channels);
  std::vector<cv::Mat> resampled;
  cv::split(colour, resampled);
  for (int c = 0; c < 3; ++c) {
    cv::Mat alone;
    remap_image(channels[size_t(c)], map, alone);
    ASSERT_EQ(alone.type(), CV_32FC1);
    EXPECT_EQ(cv::norm(alone, resampled[size_t(c)], cv::NORM_INF), 0.0) << "channel " << c;
  }
}

TEST(BorderPoints, CoverTheFrameCornersOnce) {
  const Points points = border_points({101, 51}, 4);
  ASSERT_EQ(points.rows(), 16);
  int corners = 0;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const bool x_edge = points(i, 0) == 0 || points(i, 0) == 100, y_edge = points(i, 1) == 0 || points(i, 1) == 50;
    EXPECT_TRUE(x_edge || y_edge);
    corners += x_edge && y_edge;
  }
  EXPECT_EQ(corners, 4);
  EXPECT_THROW(border_points({10, 10}, 1), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
