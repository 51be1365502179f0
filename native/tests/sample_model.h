// A small real model for tests: four sample stills at half size (360 by 288) with their dlib points,
// analysed once per test process.
#pragma once

#include <facesynth/landmark_detector.h>
#include <facesynth/model.h>

#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace facesynth::testing {

// A real prototype set: four sample stills at half size with their dlib points, loaded once.
inline const PrototypeSet& small_set() {
  static const PrototypeSet set = [] {
    static TemporaryFolder folder;
    const LandmarkDetector detector;
    const auto faces = sample_faces();
    for (size_t i : {0u, 3u, 6u, 9u}) {
      cv::Mat half;
      cv::resize(read_image(faces[i]).pixels, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      const auto stem = faces[i].stem().string();
      write_image(folder.path() / (stem + ".png"), half);
      write_pts(folder.path() / (stem + ".pts"), detector.detect(half, stem));
    }
    return load_prototype_set(folder.path());
  }();
  return set;
}

inline const Model& small_model() {
  static const Model model = [] {
    AnalysisOptions options;
    options.segmentation.grid = 32;
    return analyze(small_set(), options);
  }();
  return model;
}

}  // namespace facesynth::testing
