// Automatic feature points: dlib's HOG frontal face detector followed by its 68-point shape predictor
// (the iBUG 300-W layout; see face_layout.h for the point indices).
#pragma once

#include <facesynth/points.h>

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace facesynth {

// dlib's 68-point model (shape_predictor_68_face_landmarks.dat, 100 MB, so not in the add-on's zip):
// $FACESYNTH_SHAPE_PREDICTOR when set, else where Debian's libdlib-data installs it.
std::filesystem::path default_shape_predictor_path();

// A face's box as dlib's detector reports it, in pixels of the image it was found in.
struct FaceBox {
  double left = 0, top = 0, right = 0, bottom = 0;
  double width() const { return right - left; }
  double height() const { return bottom - top; }
};

class LandmarkDetector {
 public:
  // Loads the shape predictor (FileError when missing or not a dlib model).
  explicit LandmarkDetector(const std::filesystem::path& shape_predictor = default_shape_predictor_path());
  ~LandmarkDetector();
  LandmarkDetector(LandmarkDetector&&) noexcept;
  LandmarkDetector& operator=(LandmarkDetector&&) noexcept;

  // Detects the single face in `image` (H by W by 1 or 3, CV_32F in [0, 1]) and returns its 68 points.
  // Faces smaller than the detector's 80-pixel window are found by upsampling small images once.
  // Throws InvalidArgument naming `source` when no face or more than one face is found.
  // Thread-safe: calls on one detector are serialised.
  Points detect(const cv::Mat& image, const std::string& source) const;

  // For tracking a video (face_tracking.h), on 8-bit gray frames (H by W, CV_8U):
  // every face the HOG detector finds, largest first (small frames upsampled once when none is found at
  // their size, as detect() does), and the 68 points fitted from a box (a detection or one predicted from the
  // previous frame's points). Thread-safe like detect().
  std::vector<FaceBox> find_faces(const cv::Mat& gray) const;
  Points fit(const cv::Mat& gray, const FaceBox& box) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facesynth
