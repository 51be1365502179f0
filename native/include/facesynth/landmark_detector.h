// Automatic feature points: dlib's HOG frontal face detector followed by its 68-point shape predictor
// (the iBUG 300-W layout; see face_layout.h for the point indices).
#pragma once

#include <facesynth/points.h>

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>

namespace facesynth {

// dlib's 68-point model (shape_predictor_68_face_landmarks.dat, 100 MB, so not in the add-on's zip):
// $FACESYNTH_SHAPE_PREDICTOR when set, else where Debian's libdlib-data installs it.
std::filesystem::path default_shape_predictor_path();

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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facesynth
