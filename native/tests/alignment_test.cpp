#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/landmark_detector.h>

#include <opencv2/imgproc.hpp>

#include "test_support.h"
#include "warp_test_support.h"

namespace facesynth {
namespace {

Similarity make_similarity(double scale, double angle, double tx, double ty) {
  Similarity s;
  s << scale * std::cos(angle), -scale * std::sin(angle), tx, scale * std::sin(angle), scale * std::cos(angle), ty;
  return s;
}

// A real face with its dlib points, detected once for the whole suite.
struct Face {
  cv::Mat image;
  Points points;
};
const Face& sample_face() {
  static const Face face = [] {
    Face f;
    f.image = read_image(testing::sample_faces()[0]).pixels;
    f.points = LandmarkDetector().detect(f.image, "sample");
    return f;
  }();
  return face;
}

double masked_mean_abs_difference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  const cv::Scalar mean = cv::mean(difference, mask);
  return (mean[0] + mean[1] + mean[2]) / a.channels();
}

TEST(FitSimilarity, RecoversAKnownTransformExactly) {
  const Points from = sample_face().points;
  const Similarity truth = make_similarity(1.3, 0.2, 15, -40);
  const Similarity fitted = fit_similarity(from, apply_similarity(truth, from));
  EXPECT_LT((fitted - truth).cwiseAbs().maxCoeff(), 1e-9);
  const Points round_trip = apply_similarity(invert_similarity(fitted), apply_similarity(fitted, from));
  EXPECT_LT((round_trip - from).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(fit_similarity(Points::Zero(5, 2), from.topRows(5)), InvalidArgument);
  EXPECT_THROW(fit_similarity(from.topRows(1), from.topRows(1)), InvalidArgument);
}

TEST(AlignToNeutral, UndoesPureHeadMotion) {
  const Face& face = sample_face();
  // The prototype: the neutral seen with the head moved (rotated, scaled, shifted).
  const Similarity motion = make_similarity(0.9, 0.12, 30, -10);
  cv::Mat moved;
  cv::Mat affine(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) affine.at<double>(r, c) = motion(r, c);
  cv::warpAffine(face.image, moved, affine, face.image.size(), cv::INTER_LANCZOS4, cv::BORDER_REPLICATE);
  const Points moved_points = apply_similarity(motion, face.points);

  AlignmentOptions options;
  options.equalize_colours = false;
  const AlignedPrototype aligned = align_to_neutral(moved, moved_points, face.image, face.points, options);
  EXPECT_LT((aligned.points - face.points).cwiseAbs().maxCoeff(), 1e-6);
  const cv::Mat mask = face_mask(face.points, face.image.size());
  EXPECT_LT(masked_mean_abs_difference(aligned.image, face.image, mask), 0.01);
  // No expression: the motion field vanishes.
  std::vector<cv::Mat> components;
  cv::split(aligned.motion, components);
  EXPECT_LT(cv::norm(components[0], cv::NORM_INF, mask), 0.05);
  EXPECT_LT(cv::norm(components[1], cv::NORM_INF, mask), 0.05);
}

TEST(AlignToNeutral, UndoesAKnownExpressionAndRecordsItsMotion) {
  const Face& face = sample_face();
  // The "expression": mouth corners and brows displaced, the rest of the face fixed.
  Points expressed = face.points;
  for (int i : {48, 54}) expressed(i, 0) += (i == 48 ? -8 : 8), expressed(i, 1) -= 6;
  for (int i = 17; i <= 26; ++i) expressed(i, 1) -= 7;
  const cv::Size size = face.image.size();
  Points target(expressed.rows() + 24, 2), source(expressed.rows() + 24, 2);
  target << expressed, border_points(size, 6);
  source << face.points, border_points(size, 6);
  cv::Mat map, prototype;
  warp_map(target, source, size, {}, map);
  remap_image(face.image, map, prototype);

  AlignmentOptions options;
  options.equalize_colours = false;
  const AlignedPrototype aligned = align_to_neutral(prototype, expressed, face.image, face.points, options);
  const cv::Mat mask = face_mask(face.points, size);
  EXPECT_LT(masked_mean_abs_difference(aligned.image, face.image, mask), 0.015);
  // The motion at a moved point is (about) its displacement with head motion removed.
  for (int i : {48, 54, 19, 24}) {
    const cv::Vec2f m = aligned.motion.at<cv::Vec2f>(cvRound(face.points(i, 1)), cvRound(face.points(i, 0)));
    const Eigen::Vector2d expected = (aligned.points.row(i) - face.points.row(i)).transpose();
    EXPECT_NEAR(m[0], expected.x(), 1.0) << "point " << i;
    EXPECT_NEAR(m[1], expected.y(), 1.0) << "point " << i;
  }
}

TEST(AlignToNeutral, EqualisesColours) {
  const Face& face = sample_face();
  cv::Mat darker = face.image * 0.7 + 0.05;
  const AlignedPrototype aligned = align_to_neutral(darker, face.points, face.image, face.points);
  const cv::Mat skin = skin_mask(face.points, face.image.size()), mask = face_mask(face.points, face.image.size());
  // Equalised on the face, less the band along its border where it fades out; beyond the face the
  // prototype's own colours (the curves are fitted on skin: apply_tone_curves_on_face).
  const int ramp = int(std::ceil(kEqualisedFaceRamp * std::sqrt(double(cv::countNonZero(mask)))));
  cv::Mat fully;
  cv::erode(skin, fully, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * ramp + 1, 2 * ramp + 1)));
  ASSERT_GT(cv::countNonZero(fully), cv::countNonZero(skin) / 2);
  EXPECT_LT(masked_mean_abs_difference(aligned.image, face.image, fully), 0.01);
  EXPECT_LT(masked_mean_abs_difference(aligned.image, darker, mask == 0), 0.002);
  EXPECT_GT(masked_mean_abs_difference(face.image, darker, mask == 0), 0.05);
  AlignmentOptions off;
  off.equalize_colours = false;
  const AlignedPrototype unequalised = align_to_neutral(darker, face.points, face.image, face.points, off);
  EXPECT_GT(masked_mean_abs_difference(unequalised.image, face.image, skin), 0.05);
}

TEST(AlignToNeutral, RefusesMismatchedInputs) {
  const Face& face = sample_face();
  EXPECT_THROW(align_to_neutral(face.image, face.points.topRows(60), face.image, face.points), InvalidArgument);
  cv::Mat gray;
  cv::cvtColor(face.image, gray, cv::COLOR_RGB2GRAY);
  EXPECT_THROW(align_to_neutral(gray, face.points, face.image, face.points), InvalidArgument);
}

TEST(MatchHistograms, MakesMaskedQuantilesEqualAndKeepsOrder) {
  cv::Mat reference(200, 200, CV_32FC1), image(200, 200, CV_32FC1);
  cv::RNG rng(4);
  rng.fill(reference, cv::RNG::NORMAL, 0.5, 0.1);
  rng.fill(image, cv::RNG::UNIFORM, 0.0, 0.3);
  const cv::Mat mask(200, 200, CV_8UC1, cv::Scalar(255));
  const cv::Mat before = image.clone();
  match_histograms(reference, mask, mask, image);
  cv::Scalar mean_ref, std_ref, mean_img, std_img;
  cv::meanStdDev(reference, mean_ref, std_ref);
  cv::meanStdDev(image, mean_img, std_img);
  EXPECT_NEAR(mean_img[0], mean_ref[0], 0.005);
  EXPECT_NEAR(std_img[0], std_ref[0], 0.005);
  // Monotone: the order of any two pixels is kept.
  for (int i = 0; i < 1000; ++i) {
    const int a = rng.uniform(0, 40000), b = rng.uniform(0, 40000);
    if (before.at<float>(a) < before.at<float>(b)) EXPECT_LE(image.at<float>(a), image.at<float>(b));
  }
}

TEST(ToneCurves, FittedOnOneImageMapAnotherAsMatchHistogramsWould) {
  // Evaluation fits the curve on a photo aligned to the neutral and applies it to the photo itself.
  cv::Mat reference(100, 100, CV_32FC3), image(100, 100, CV_32FC3);
  cv::RNG rng(5);
  rng.fill(reference, cv::RNG::NORMAL, 0.5, 0.1);
  rng.fill(image, cv::RNG::UNIFORM, 0.0, 0.3);
  const cv::Mat mask(100, 100, CV_8UC1, cv::Scalar(255));
  const auto curves = fit_tone_curves(reference, mask, image, mask);
  ASSERT_EQ(curves.size(), 3u);
  cv::Mat matched = image.clone(), mapped = image.clone();
  match_histograms(reference, mask, mask, matched);
  apply_tone_curves(curves, mapped);
  EXPECT_EQ(cv::norm(matched, mapped, cv::NORM_INF), 0.0);
  // Too few masked pixels: identity curves, the image unchanged; a curve per channel is required.
  const cv::Mat tiny = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::Mat kept = image.clone();
  apply_tone_curves(fit_tone_curves(reference, tiny, image, mask), kept);
  EXPECT_EQ(cv::norm(kept, image, cv::NORM_INF), 0.0);
  cv::Mat gray(10, 10, CV_32FC1, cv::Scalar(0.5));
  EXPECT_THROW(apply_tone_curves(curves, gray), InvalidArgument);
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
  WarpOptions unguarded;
  unguarded.fold_guard = false;  // this test is about merging alone
  Points t, s;
  merge_close_points(all_target, all_source, 4, 3, t, s);
  cv::Mat folded, smooth;
  warp_map(all_target, all_source, size, unguarded, folded);
  warp_map(t, s, size, unguarded, smooth);
  EXPECT_LT(testing::smallest_jacobian(folded), 0.0);
  EXPECT_GT(testing::smallest_jacobian(smooth), 0.0);
  ASSERT_EQ(t.rows(), all_target.rows() - 1);
  EXPECT_NEAR(t(t.rows() - 1, 1), 100.0, 1e-9);  // the merged pair sits at its mean, on both sides
  EXPECT_NEAR(s(s.rows() - 1, 1), 100.0, 1e-9);
  // Close pairs that keep their distance are left alone.
  merge_close_points(all_target, all_target.array() + 5.0, 4, 3, t, s);
  EXPECT_EQ(t.rows(), all_target.rows());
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
