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

// Energy of the difference-of-Gaussians band (σ 0.5 minus σ 2): the fine detail a warp can blur.
double detail_energy(const cv::Mat& image, const cv::Rect& inside) {
  cv::Mat fine, coarse;
  cv::GaussianBlur(image, fine, cv::Size(0, 0), 0.5);
  cv::GaussianBlur(image, coarse, cv::Size(0, 0), 2.0);
  const cv::Mat band = (fine - coarse)(inside);
  return cv::norm(band, cv::NORM_L2SQR);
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

TEST(LanczosEnergyResponse, IsOneAtWholePixelsAndFallsTowardsNyquistHalfWayBetween) {
  for (double f : {0.0, 0.2, 0.45}) {
    EXPECT_NEAR(lanczos_energy_response(0.0, f), 1.0, 1e-9);
    EXPECT_NEAR(lanczos_energy_response(1.0, f), 1.0, 1e-9);
  }
  EXPECT_NEAR(lanczos_energy_response(0.5, 0.0), 1.0, 1e-6);
  EXPECT_LT(lanczos_energy_response(0.5, 0.45), 0.6);
  EXPECT_NEAR(lanczos_energy_response(0.5, 0.5), 0.0, 1e-6);
  EXPECT_NEAR(lanczos_energy_response(0.3, 0.4), lanczos_energy_response(0.7, 0.4), 1e-6);  // symmetric kernel
  EXPECT_THROW(lanczos_energy_response(1.5, 0.1), InvalidArgument);
  EXPECT_THROW(lanczos_energy_response(0.5, 0.6), InvalidArgument);
}

// A stripe pattern at 0.42 cycles per pixel read half a pixel over: Lanczos-4 on the image itself keeps
// under two thirds of its amplitude (the kernel's response there at phase 0.5); from the 2x band-limited
// upsampling nearly all of it. Whole-pixel positions read the samples themselves.
TEST(RemapImageBandLimited, KeepsTheFinestBandWhereLanczosOnTheImageLosesIt) {
  const cv::Size size(96, 80);
  cv::Mat stripes(size, CV_32FC2);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      stripes.at<cv::Vec2f>(y, x) = {float(0.5 + 0.4 * std::cos(2 * M_PI * 0.42 * x)), float(y) / size.height};
  cv::Mat shifted(size, CV_32FC2), identity(size, CV_32FC2);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      shifted.at<cv::Vec2f>(y, x) = {float(x) + 0.5f, float(y)}, identity.at<cv::Vec2f>(y, x) = {float(x), float(y)};
  cv::Mat plain, band_limited, copied;
  remap_image(stripes, shifted, plain);
  remap_image_band_limited(stripes, shifted, band_limited);
  remap_image_band_limited(stripes, identity, copied);
  // The amplitude over the middle (away from the mirrored frame edge), against the ideal half-pixel shift.
  const auto amplitude = [&](const cv::Mat& image) {
    double dot = 0, norm = 0;
    for (int y = 20; y < 60; ++y)
      for (int x = 24; x < 72; ++x) {
        const double ideal = 0.4 * std::cos(2 * M_PI * 0.42 * (x + 0.5));
        dot += (image.at<cv::Vec2f>(y, x)[0] - 0.5) * ideal, norm += ideal * ideal;
      }
    return dot / norm;
  };
  EXPECT_LT(amplitude(plain), 0.7);
  EXPECT_GT(amplitude(band_limited), 0.97);
  EXPECT_LT(amplitude(band_limited), 1.02);
  double worst = 0;
  const cv::Mat difference = cv::abs(copied - stripes);
  cv::minMaxLoc(difference.reshape(1), nullptr, &worst);
  EXPECT_LT(worst, 1e-4);
  EXPECT_THROW(remap_image_band_limited(cv::Mat(), identity, copied), InvalidArgument);
  // Images narrower than the interpolator's 64 taps, down to one pixel, are upsampled and copied too.
  for (const cv::Size tiny : {cv::Size(1, 1), cv::Size(3, 2), cv::Size(17, 40)}) {
    cv::Mat source(tiny, CV_32FC3), map(tiny, CV_32FC2), out;
    cv::randu(source, 0.0, 1.0);
    for (int y = 0; y < tiny.height; ++y)
      for (int x = 0; x < tiny.width; ++x) map.at<cv::Vec2f>(y, x) = {float(x), float(y)};
    remap_image_band_limited(source, map, out);
    ASSERT_EQ(out.size(), tiny);
    EXPECT_LT(cv::norm(out, source, cv::NORM_INF), 1e-5) << tiny;
  }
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
  std::vector<cv::Mat> planes, no_half_targets;
  cv::split(image, planes);
  cv::Mat through_whole, through_bands;
  remap_image(image, whole, through_whole);
  remap_planes(planes, {}, bands, frame_edges(planes), FrameEdges{}, through_bands, no_half_targets);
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
    remap_planes(planes, half_planes, bands, frame_edges(planes), frame_edges(half_planes), full_out, half_out);
    remap_image(source_image, whole, expected_full);
    EXPECT_EQ(cv::norm(full_out, expected_full, cv::NORM_INF), 0.0) << step;
    ASSERT_EQ(half_out.size(), 2u);
    for (int k = 0; k < 2; ++k) {
      cv::Mat expected;
      remap_image(half_planes[size_t(k)], half_map, expected);
      ASSERT_EQ(half_out[size_t(k)].size(), half);
      EXPECT_EQ(cv::norm(half_out[size_t(k)], expected, cv::NORM_INF), 0.0) << step << " plane " << k;
    }
    EXPECT_THROW(remap_planes(planes, {planes[0]}, bands, frame_edges(planes), frame_edges({planes[0]}), full_out, half_out),
                 InvalidArgument);  // not half size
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
  cv::Mat own, given;
  std::vector<cv::Mat> own_half, given_half;
  remap_planes(planes, half_planes, bands, frame_edges(planes), frame_edges(half_planes), own, own_half);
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


}  // namespace
}  // namespace facesynth
