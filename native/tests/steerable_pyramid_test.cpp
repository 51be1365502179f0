#include <facesynth/errors.h>
#include <facesynth/steerable_pyramid.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "test_support.h"

namespace facesynth {
namespace {

cv::Mat luminance_of(const std::filesystem::path& path) {
  cv::Mat gray;
  cv::cvtColor(read_image(path).pixels, gray, cv::COLOR_RGB2GRAY);
  return gray;
}

double range_of(const cv::Mat& image) {
  double low, high;
  cv::minMaxLoc(image, &low, &high);
  return high - low;
}

double energy(const cv::Mat& band) { return cv::norm(band, cv::NORM_L2SQR) / band.total(); }

TEST(SteerablePyramid, ReconstructsRealPhotosExactly) {
  for (const auto& path : testing::sample_faces()) {
    const cv::Mat image = luminance_of(path);
    const cv::Mat reconstructed = SteerablePyramid(image).reconstruct();
    EXPECT_LE(testing::max_abs_difference(reconstructed, image), 1e-4 * range_of(image)) << path;
  }
}

TEST(SteerablePyramid, ReconstructsOddAndNonSquareSizesForEveryOrientationCount) {
  const cv::Mat photo = luminance_of(testing::sample_faces().front());
  const std::vector<cv::Size> sizes = {{301, 257}, {255, 511}, {97, 130}, {128, 128}, {720, 33}, {64, 65}};
  for (const cv::Size size : sizes) {
    const cv::Mat image = photo(cv::Rect(cv::Point(0, 0), size)).clone();
    for (int orientations : {1, 2, 3, 4, 6}) {
      const int levels = std::min(3, PyramidLayout::max_levels(size));
      const SteerablePyramid pyramid(image, levels, orientations);
      EXPECT_LE(testing::max_abs_difference(pyramid.reconstruct(), image), 1e-4 * range_of(image))
          << size << " K=" << orientations;
    }
  }
}

TEST(SteerablePyramid, BandSizesFollowTheDocumentedLayout) {
  const cv::Mat image(243, 320, CV_32FC1, cv::Scalar(0.5));
  const SteerablePyramid pyramid(image, 3, 4);
  const PyramidLayout& layout = pyramid.layout();
  EXPECT_EQ(layout.subband_count(), 17);
  const std::vector<cv::Size> expected = {{320, 243}, {160, 122}, {80, 61}, {40, 31}};
  for (int j = 0; j <= 3; ++j) EXPECT_EQ(layout.level_size(j), expected[j]);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(pyramid.highpass_band(k).size(), expected[0]);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(pyramid.band(j, k).size(), expected[j]);
  }
  EXPECT_EQ(pyramid.lowpass().size(), expected[3]);
  EXPECT_EQ(&pyramid.subband(0), &pyramid.highpass_band(0));
  EXPECT_EQ(&pyramid.subband(4 + 5), &pyramid.band(1, 1));
  EXPECT_EQ(&pyramid.subband(16), &pyramid.lowpass());
}

TEST(SteerablePyramid, ConstantImageHasOnlyALowpass) {
  const cv::Mat image(100, 140, CV_32FC1, cv::Scalar(0.25));
  const SteerablePyramid pyramid(image);
  for (int f = 0; f + 1 < pyramid.layout().subband_count(); ++f) EXPECT_LT(cv::norm(pyramid.subband(f), cv::NORM_INF), 1e-6);
  EXPECT_NEAR(cv::mean(pyramid.lowpass())[0], 0.25, 1e-6);
  EXPECT_LT(cv::norm(pyramid.lowpass() - 0.25, cv::NORM_INF), 1e-6);
}

// A grating whose wave vector points at angle θ (from +x towards +y) at `frequency` cycles per pixel.
cv::Mat grating(cv::Size size, double angle, double frequency) {
  cv::Mat image(size, CV_32FC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      image.at<float>(y, x) = float(std::cos(2 * CV_PI * frequency * (x * std::cos(angle) + y * std::sin(angle))));
  return image;
}

TEST(SteerablePyramid, GratingEnergyLandsInTheBandTunedToItsAngle) {
  const int K = 4;
  // 0.125 cycles/pixel is the centre of level 1 (r = 0.25: B_1 = 1, L_1 = 0, B_0 = 0); 0.4 cycles/pixel lies
  // in the high-pass (r = 0.8).
  for (const cv::Size size : {cv::Size(256, 256), cv::Size(300, 200)}) {
    for (int k = 0; k < K; ++k) {
      const double angle = CV_PI * k / K;
      const SteerablePyramid low(grating(size, angle, 0.125), 3, K);
      const SteerablePyramid high(grating(size, angle, 0.4), 3, K);
      int best_band = -1, best_highpass = -1;
      double best_band_energy = -1, best_highpass_energy = -1;
      for (int o = 0; o < K; ++o) {
        if (energy(low.band(1, o)) > best_band_energy) best_band_energy = energy(low.band(1, o)), best_band = o;
        if (energy(high.highpass_band(o)) > best_highpass_energy)
          best_highpass_energy = energy(high.highpass_band(o)), best_highpass = o;
      }
      EXPECT_EQ(best_band, k) << size << " angle " << angle;
      EXPECT_EQ(best_highpass, k) << size << " angle " << angle;
      // The grating's level is where its energy is: far more than in the neighbouring levels.
      EXPECT_GT(best_band_energy, 10 * energy(low.band(0, k)));
      EXPECT_GT(best_band_energy, 10 * energy(low.band(2, k)));
    }
  }
}

TEST(SteerablePyramid, EditedBandsCollapseLinearly) {
  // Collapse is linear: collapsing (a + b) equals collapse(a) + collapse(b) for edited bands too.
  const cv::Mat image = luminance_of(testing::sample_faces()[3])(cv::Rect(0, 0, 256, 200)).clone();
  SteerablePyramid a(image), b(image);
  cv::Mat noise(a.band(1, 2).size(), CV_32FC1);
  cv::randn(noise, 0, 0.1);
  a.band(1, 2) += noise;
  const cv::Mat delta = a.reconstruct() - b.reconstruct();
  SteerablePyramid only_noise(a.layout());
  only_noise.band(1, 2) = noise.clone();
  EXPECT_LT(testing::max_abs_difference(delta, only_noise.reconstruct()), 1e-5);
}

TEST(SteerablePyramid, RefusesImpossibleArgumentsStatingTheLimit) {
  const cv::Mat image(40, 50, CV_32FC1, cv::Scalar(0));
  try {
    SteerablePyramid pyramid(image, 4, 4);
    FAIL() << "4 levels on 40 by 50 must be refused";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("[1, 3]"), std::string::npos) << error.what();
  }
  EXPECT_THROW(SteerablePyramid(image, 0, 4), InvalidArgument);
  EXPECT_THROW(SteerablePyramid(image, 2, 0), InvalidArgument);
  EXPECT_THROW(SteerablePyramid(image, 2, 17), InvalidArgument);
  EXPECT_THROW(SteerablePyramid(cv::Mat(40, 50, CV_8UC1, cv::Scalar(0))), InvalidArgument);
  EXPECT_THROW(SteerablePyramid(cv::Mat(40, 50, CV_32FC3, cv::Scalar(0))), InvalidArgument);
  const SteerablePyramid pyramid(image, 2, 4);
  EXPECT_THROW(pyramid.band(2, 0), InvalidArgument);
  EXPECT_THROW(pyramid.band(0, 4), InvalidArgument);
  EXPECT_THROW(pyramid.highpass_band(-1), InvalidArgument);
  EXPECT_THROW(pyramid.subband(pyramid.layout().subband_count()), InvalidArgument);
  SteerablePyramid rebuilt(image, 2, 4);
  EXPECT_THROW(rebuilt.build(cv::Mat(41, 50, CV_32FC1, cv::Scalar(0))), InvalidArgument);
}

TEST(SteerablePyramid, IsDeterministicAcrossThreads) {
  const cv::Mat image = luminance_of(testing::sample_faces()[5]);
  const cv::Mat serial = SteerablePyramid(image).reconstruct();
  const cv::Mat serial_band = SteerablePyramid(image).band(0, 1).clone();
  std::vector<cv::Mat> results(4), bands(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      const SteerablePyramid pyramid(image);
      results[t] = pyramid.reconstruct();
      bands[t] = pyramid.band(0, 1).clone();
    });
  for (auto& thread : threads) thread.join();
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(cv::norm(results[t], serial, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(bands[t], serial_band, cv::NORM_INF), 0.0);
  }
}

TEST(AddUpsampledTwice, MatchesTheExactFftUpsamplingOfRealLayers) {
  // The collapse synthesis runs: lowpass (quarter) doubled, plus the level-2 layer (half), doubled again.
  const cv::Mat photo = luminance_of(testing::sample_faces().front());  // 720 by 576: halves stay even
  const PyramidLayout layout{photo.size(), 3, 4};
  std::vector<cv::Mat> layers;
  level_contributions(photo, layout, layers);
  const int lowpass = layout.layer_count() - 1, level2 = layout.layer_count() - 2;
  ASSERT_EQ(layout.layer_size(level2), cv::Size(360, 288));
  ASSERT_EQ(layout.layer_size(lowpass), cv::Size(180, 144));
  cv::Mat half = layers[size_t(level2)].clone(), fast = cv::Mat::zeros(photo.size(), CV_32FC1);
  add_upsampled_twice(layers[size_t(lowpass)], half);
  add_upsampled_twice(half, fast);
  cv::Mat exact, part;
  upsample_layer(layers[size_t(lowpass)], layout, lowpass, exact);
  upsample_layer(layers[size_t(level2)], layout, level2, part);
  exact += part;
  double range = 0;
  cv::minMaxLoc(cv::abs(exact), nullptr, &range);
  const double error = testing::max_abs_difference(fast, exact);
  RecordProperty("max_error_relative", std::to_string(error / range));
  EXPECT_LT(error, 1e-3 * range);
  // The level-2 layer alone (a band-pass signal, where an interpolator errs most) doubled once.
  cv::Mat band = cv::Mat::zeros(photo.size(), CV_32FC1);
  add_upsampled_twice(layers[size_t(level2)], band);
  cv::minMaxLoc(cv::abs(part), nullptr, &range);
  EXPECT_LT(testing::max_abs_difference(band, part), 2e-3 * range);
  EXPECT_THROW(add_upsampled_twice(half, half), InvalidArgument);
}

TEST(SteerablePyramid, RebuildMatchesFreshConstruction) {
  const auto faces = testing::sample_faces();
  SteerablePyramid reused(luminance_of(faces[0]));
  const cv::Mat second = luminance_of(faces[1]);
  reused.build(second);
  const SteerablePyramid fresh(second);
  for (int f = 0; f < fresh.layout().subband_count(); ++f)
    EXPECT_EQ(cv::norm(reused.subband(f), fresh.subband(f), cv::NORM_INF), 0.0) << f;
}

}  // namespace
}  // namespace facesynth
