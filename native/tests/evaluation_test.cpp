#include <facesynth/errors.h>
#include <facesynth/evaluation.h>
#include <facesynth/face_layout.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/segmentation.h>
#include <facesynth/synthesis.h>

#include <map>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "sample_model.h"
#include "test_support.h"

namespace facesynth {
namespace {

// All 11 sample stills, with dlib's points, copied into `folder`.
PrototypeSet sample_stills(const testing::TemporaryFolder& folder) {
  const LandmarkDetector detector;
  for (const auto& face : testing::sample_faces()) {
    std::filesystem::copy_file(face, folder.path() / face.filename());
    write_pts(folder.path() / (face.stem().string() + ".pts"), detector.detect(read_image(face).pixels, face.string()));
  }
  return load_prototype_set(folder.path());
}

// The round trip (issue 17): a model of all 11 sample stills (dlib's points), each prototype synthesised at
// its own points. Its region weights are one-hot there, so the ideal answer is the prototype itself: the
// post-warp inverts the alignment exactly and the truth gets the very tone curve alignment gave it. Inside
// the face, less the band where the neutral shows through (the rim, synthesis.h step 3, and the outside's
// feathering: Synthesizer::neutral_band_pixels, 50 px here), that is what comes back — measured SSIM 0.989-0.998 and
// detail 0.99-1.00 of the prototype's for multi-layer, 0.95-0.99 for blend shape (whose post-warp resampling
// is left uncompensated, post_warp_gain.h; before issue 28 multi-layer too kept 0.95-0.99). Over the
// whole face mask the band keeps the neutral's silhouette by design (no ghost of blended jaw lines): SSIM
// 0.91-0.96, detail 0.80-1.18 (a blurred video frame against the neutral's sharp rim).
TEST(EvaluateInSample, EveryStillComesBackAsItselfInsideTheNeutralsRim) {
  testing::TemporaryFolder folder;
  const auto results = evaluate_in_sample(sample_stills(folder));
  ASSERT_EQ(results.size(), 10u);  // every still but the neutral
  std::map<std::string, double> detail_sum;
  for (const HeldOutResult& result : results) {
    ASSERT_GT(cv::countNonZero(result.inside_mask), cv::countNonZero(result.mask) / 4);
    for (const auto& [method, whole, inside] : {std::tuple{"multilayer", result.multilayer, result.multilayer_inside},
                                                std::tuple{"blendshape", result.blendshape, result.blendshape_inside}}) {
      SCOPED_TRACE(result.name + " " + method);
      ASSERT_TRUE(inside.has_value());
      EXPECT_GE(inside->ssim, 0.97);
      EXPECT_GE(inside->detail_ratio, 0.93);
      EXPECT_LE(inside->detail_ratio, 1.05);
      detail_sum[method] += inside->detail_ratio;
      EXPECT_GE(whole.ssim, 0.9);
      EXPECT_GE(whole.detail_ratio, 0.75);
      EXPECT_LE(whole.detail_ratio, 1.25);
    }
  }
  for (const auto& [method, sum] : detail_sum) {
    EXPECT_GE(sum / double(results.size()), 0.95) << method;
    EXPECT_LE(sum / double(results.size()), 1.05) << method;
  }
}

// With the outside of the face and its rim from the prototype that dominates (OutsideSource::dominant), each
// still comes back whole, over the entire face mask (issue 17's bounds): measured SSIM 0.995-0.999, detail
// 0.96-0.99 for both methods. Its finest band (σ 1 px, the face less eyes and mouth) comes back at 0.99-1.00
// of the colour-matched photo's for multi-layer (0.92-0.95 before issue 28): pinned, so that a change shows.
TEST(EvaluateInSample, EveryStillComesBackWholeWithTheOutsideFromTheDominantPrototype) {
  EvaluationOptions options;
  options.synthesis.outside = OutsideSource::dominant;
  testing::TemporaryFolder folder;
  const auto results = evaluate_in_sample(sample_stills(folder), options);
  ASSERT_EQ(results.size(), 10u);
  // As measured when pinned (multi-layer, blend shape), per still, after issue 28: alignment resamples from the
  // photo upsampled 2x and multi-layer gives back what the post-warp's resampling takes (post_warp_gain.h). Before,
  // both came back at 0.918-0.949 of the colour-matched photo's finest band; blend shape, left uncompensated,
  // now at 0.94-0.96 (the alignment's share back).
  const std::map<std::string, std::pair<double, double>> finest = {
      {"franck_02045", {0.995, 0.943}}, {"franck_02159", {0.993, 0.955}}, {"franck_02221", {0.996, 0.956}},
      {"franck_02683", {0.987, 0.938}}, {"franck_02888", {0.992, 0.959}}, {"franck_03909", {0.986, 0.952}},
      {"franck_03979", {1.001, 0.956}}, {"franck_04000", {0.995, 0.949}}, {"franck_04035", {0.994, 0.955}},
      {"franck_04117", {0.989, 0.954}}};
  for (const HeldOutResult& result : results) {
    for (const auto& [method, whole] :
         {std::pair{"multilayer", result.multilayer}, std::pair{"blendshape", result.blendshape}}) {
      SCOPED_TRACE(result.name + " " + method);
      EXPECT_GE(whole.ssim, 0.97);
      EXPECT_GE(whole.detail_ratio, 0.95);
      EXPECT_LE(whole.detail_ratio, 1.05);
    }
    // Issue 28's goal: the finest band back as it was, within 5 %.
    EXPECT_GE(result.multilayer.finest_band_ratio, 0.95) << result.name;
    EXPECT_LE(result.multilayer.finest_band_ratio, 1.05) << result.name;
    ASSERT_EQ(finest.count(result.name), 1u) << result.name;
    const auto [multilayer, blendshape] = finest.at(result.name);
    EXPECT_NEAR(result.multilayer.finest_band_ratio, multilayer, 0.01) << result.name;
    EXPECT_NEAR(result.blendshape.finest_band_ratio, blendshape, 0.01) << result.name;
  }
}

// A prototype photographed larger than the neutral (stock-emotions-a: 1024 wide, its neutral 954) is compared
// in the neutral's frame at its own pixel coordinates. Resized onto the frame instead, its face was squeezed,
// its points were no longer its own, and in sample it came back at SSIM 0.77-0.91 (0.99 when of one size).
TEST(EvaluateInSample, APrototypeOfAnotherSizeComesBackAtItsOwnCoordinates) {
  const PrototypeSet& small = testing::small_set();
  PrototypeSet set = small;
  const size_t wider = set.neutral_index == 1 ? 2 : 1;
  cv::copyMakeBorder(small.prototypes[wider].image, set.prototypes[wider].image, 0, 24, 0, 40, cv::BORDER_REPLICATE);
  EvaluationOptions options;
  options.analysis.segmentation.grid = 32;
  options.synthesis.outside = OutsideSource::dominant;
  const auto same_size = evaluate_in_sample(small, options);
  const auto padded = evaluate_in_sample(set, options);
  ASSERT_EQ(padded.size(), same_size.size());
  for (size_t i = 0; i < padded.size(); ++i) {
    SCOPED_TRACE(padded[i].name);
    EXPECT_EQ(padded[i].truth.size(), small.neutral().image.size());
    EXPECT_GE(padded[i].multilayer.ssim, 0.97);
    EXPECT_NEAR(padded[i].multilayer.ssim, same_size[i].multilayer.ssim, 0.002);
    EXPECT_NEAR(padded[i].multilayer.finest_band_ratio, same_size[i].multilayer.finest_band_ratio, 0.01);
  }
}

TEST(ScoreImage, FinestBandRatioIsOneForTheTruthBelowForABlurAndAboveForNoise) {
  const cv::Mat photo = read_image(testing::sample_faces()[4]).pixels;
  const cv::Mat mask(photo.size(), CV_8U, cv::Scalar(255));
  EXPECT_NEAR(score_image(photo, photo, mask).finest_band_ratio, 1.0, 1e-9);
  cv::Mat soft, noisy = photo.clone();
  cv::GaussianBlur(photo, soft, cv::Size(0, 0), 0.8);
  cv::randn(noisy, cv::Scalar::all(0.0), cv::Scalar::all(0.02));
  noisy += photo;
  EXPECT_LT(score_image(soft, photo, mask).finest_band_ratio, 0.7);
  EXPECT_GT(score_image(noisy, photo, mask).finest_band_ratio, 1.1);
  // Measured where the finest-band mask says: the face less its eyes and inner mouth, eroded 3 px.
  const LandmarkDetector detector;
  const Points points = detector.detect(photo, "photo");
  const cv::Mat finest = finest_band_mask(points, photo.size());
  const cv::Point eye(int((points(36, 0) + points(39, 0)) / 2), int((points(36, 1) + points(39, 1)) / 2));
  EXPECT_EQ(finest.at<unsigned char>(eye), 0);
  EXPECT_EQ(finest.at<unsigned char>(cv::Point(int(points(30, 0)), int(points(30, 1)) - 5)), 255);  // the nose
  EXPECT_LT(cv::countNonZero(finest), cv::countNonZero(face_mask(points, photo.size())));
  cv::Mat outside_only = noisy.clone();
  photo.copyTo(outside_only, finest);  // noise only where the finest band is not measured
  // (the σ 1 px blur reaches a few pixels across the mask's edge)
  EXPECT_NEAR(score_image(outside_only, photo, mask, 1.0, finest).finest_band_ratio, 1.0, 0.02);
  EXPECT_GT(score_image(outside_only, photo, mask).finest_band_ratio, 1.1);
  EXPECT_EQ(cv::countNonZero(mask), mask.rows * mask.cols);  // the caller's mask left as it was
  EXPECT_THROW(score_image(photo, photo, mask, 1.0, cv::Mat(3, 3, CV_8U)), InvalidArgument);
}

TEST(ScoreImage, IsPerfectForTheTruthItself) {
  const cv::Mat truth = read_image(testing::sample_faces()[0]).pixels;
  const cv::Mat mask(truth.size(), CV_8UC1, cv::Scalar(255));
  const ImageScores s = score_image(truth, truth, mask);
  EXPECT_NEAR(s.ssim, 1.0, 1e-6);
  EXPECT_NEAR(s.blurred_ssim, 1.0, 1e-6);
  EXPECT_NEAR(s.detail_ratio, 1.0, 1e-9);
  EXPECT_EQ(s.equivalent_blur, 0.0);
  EXPECT_GT(s.psnr, 100);
}

TEST(ScoreImage, EquivalentBlurRecoversAKnownBlur) {
  const cv::Mat truth = read_image(testing::sample_faces()[4]).pixels;
  cv::Mat mask = cv::Mat::zeros(truth.size(), CV_8UC1);
  mask(cv::Rect(200, 100, 300, 300)).setTo(255);
  for (double sigma : {0.6, 1.0, 1.5}) {
    cv::Mat soft;
    cv::GaussianBlur(truth, soft, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
    const ImageScores s = score_image(soft, truth, mask);
    EXPECT_NEAR(s.equivalent_blur, sigma, 0.02) << sigma;
    EXPECT_LT(s.detail_ratio, 1.0);
    EXPECT_GT(s.blurred_ssim, s.ssim);  // blur hurts fine-scale SSIM more than coarse-scale SSIM
  }
}

TEST(ScoreImage, ScoresFloatMapsOnTheirOwnScale) {
  // A displacement in millimetres scores as the same map in [0, 1] when data_range is its range.
  const cv::Mat truth = read_image(testing::sample_faces()[4]).pixels;
  cv::Mat soft;
  cv::GaussianBlur(truth, soft, cv::Size(0, 0), 1.0, 1.0, cv::BORDER_REFLECT);
  const cv::Mat mask(truth.size(), CV_8UC1, cv::Scalar(255));
  const ImageScores unit = score_image(soft, truth, mask);
  const ImageScores millimetres = score_image(soft * 80.0, truth * 80.0, mask, 80.0);
  EXPECT_NEAR(millimetres.ssim, unit.ssim, 1e-5);
  EXPECT_NEAR(millimetres.blurred_ssim, unit.blurred_ssim, 1e-5);
  EXPECT_NEAR(millimetres.psnr, unit.psnr, 1e-3);
  EXPECT_NEAR(millimetres.detail_ratio, unit.detail_ratio, 1e-6);
  EXPECT_THROW(score_image(soft, truth, mask, 0.0), InvalidArgument);
}

TEST(ScoreImage, RefusesMismatchedInputs) {
  const cv::Mat a(10, 10, CV_32FC3, cv::Scalar::all(0.5));
  EXPECT_THROW(score_image(a, cv::Mat(10, 11, CV_32FC3), cv::Mat(10, 10, CV_8UC1, cv::Scalar(255))), InvalidArgument);
  EXPECT_THROW(score_image(a, a, cv::Mat::zeros(10, 10, CV_8UC1)), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
