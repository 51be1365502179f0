#include <facesynth/errors.h>
#include <facesynth/landmark_detector.h>

#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace facesynth {
namespace {

const LandmarkDetector& detector() {
  static const LandmarkDetector instance;
  return instance;
}

TEST(LandmarkDetector, FindsA68PointFaceInEverySamplePhoto) {
  for (const auto& path : testing::sample_faces()) {
    const cv::Mat image = read_image(path).pixels;
    const Points p = detector().detect(image, path.string());
    ASSERT_EQ(p.rows(), 68);
    // Anatomy sanity: jaw runs from the subject's right (image left) to left, eyes above nose above mouth.
    EXPECT_LT(p(0, 0), p(16, 0));
    EXPECT_LT(p.middleRows(36, 6).col(1).mean(), p(33, 1));
    EXPECT_LT(p(33, 1), p.middleRows(48, 12).col(1).mean());
    EXPECT_LT(p.middleRows(36, 6).col(0).mean(), p.middleRows(42, 6).col(0).mean());
    EXPECT_GE(p.col(0).minCoeff(), -20);
    EXPECT_LE(p.col(0).maxCoeff(), image.cols + 20);
  }
}

TEST(LandmarkDetector, FindsSmallFacesByUpsampling) {
  const cv::Mat image = read_image(testing::sample_faces()[1]).pixels;
  cv::Mat small;
  cv::resize(image, small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);  // the face is now ~50 pixels wide
  const Points full = detector().detect(image, "full");
  const Points quarter = detector().detect(small, "small");
  // Same face, same points (within the detector's jitter at a quarter of the resolution).
  const double face_width = full(16, 0) - full(0, 0);
  EXPECT_LT((quarter * 4 - full).rowwise().norm().mean(), 0.06 * face_width);
}

TEST(LandmarkDetector, WorksOnGrayImages) {
  cv::Mat gray;
  cv::cvtColor(read_image(testing::sample_faces()[2]).pixels, gray, cv::COLOR_RGB2GRAY);
  EXPECT_EQ(detector().detect(gray, "gray").rows(), 68);
}

void expect_refusal(const cv::Mat& image, const std::string& fragment) {
  try {
    detector().detect(image, "photo.jpg");
    FAIL() << "expected: " << fragment;
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("photo.jpg"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

TEST(LandmarkDetector, RefusesImagesWithNoFaceOrSeveral) {
  cv::Mat noise(300, 400, CV_32FC3);
  cv::randu(noise, 0, 1);
  expect_refusal(noise, "no face found");
  const cv::Mat face = read_image(testing::sample_faces()[0]).pixels;
  cv::Mat two;
  cv::hconcat(face, face, two);
  expect_refusal(two, "2 faces found");
  expect_refusal(cv::Mat(10, 10, CV_8UC3), "float32");
}

TEST(LandmarkDetector, NamesAMissingOrForeignModel) {
  EXPECT_THROW(LandmarkDetector("/nonexistent/model.dat"), FileError);
  const auto foreign = testing::sample_faces().front();  // a JPEG is not a dlib model
  EXPECT_THROW(LandmarkDetector{foreign}, FileError);
}

}  // namespace
}  // namespace facesynth
