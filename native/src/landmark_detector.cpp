#include <facesynth/errors.h>
#include <facesynth/landmark_detector.h>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>
#include <dlib/serialize.h>

#include <mutex>
#include <cstdlib>
#include <opencv2/imgproc.hpp>

namespace facesynth {

std::filesystem::path default_shape_predictor_path() {
  const char* chosen = std::getenv("FACESYNTH_SHAPE_PREDICTOR");
  return chosen && *chosen ? chosen : "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

struct LandmarkDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::shape_predictor predictor;
  std::mutex mutex;  // dlib's detector keeps scratch state
};

LandmarkDetector::LandmarkDetector(const std::filesystem::path& shape_predictor) : impl_(std::make_unique<Impl>()) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(shape_predictor, error))
    throw FileError(shape_predictor, "shape predictor model not found, so feature points cannot be found "
                                     "automatically: give the photos .pts files, or install dlib's 68-point "
                                     "model (Debian package libdlib-data), or set FACESYNTH_SHAPE_PREDICTOR to "
                                     "its shape_predictor_68_face_landmarks.dat");
  try {
    dlib::deserialize(shape_predictor.string()) >> impl_->predictor;
  } catch (const std::exception& failure) {
    throw FileError(shape_predictor, std::string("not a dlib shape predictor: ") + failure.what());
  }
  if (impl_->predictor.num_parts() != 68)
    throw FileError(shape_predictor, "expected a 68-point shape predictor, this one has " +
                                         std::to_string(impl_->predictor.num_parts()) + " points");
}

LandmarkDetector::~LandmarkDetector() = default;
LandmarkDetector::LandmarkDetector(LandmarkDetector&&) noexcept = default;
LandmarkDetector& LandmarkDetector::operator=(LandmarkDetector&&) noexcept = default;

Points LandmarkDetector::detect(const cv::Mat& image, const std::string& source) const {
  if (image.empty() || image.depth() != CV_32F || (image.channels() != 1 && image.channels() != 3))
    throw InvalidArgument(source + ": landmark detection takes a float32 image with 1 or 3 channels");
  cv::Mat gray, gray8;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY); else gray = image;
  gray.convertTo(gray8, CV_8U, 255.0);
  dlib::array2d<unsigned char> pixels(gray8.rows, gray8.cols);
  for (int y = 0; y < gray8.rows; ++y)
    for (int x = 0; x < gray8.cols; ++x) pixels[y][x] = gray8.at<unsigned char>(y, x);

  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<dlib::rectangle> faces = impl_->detector(pixels);
  double scale = 1.0;
  // The HOG window is 80 pixels: faces in small images (e.g. 320 by 243) are only found upsampled.
  if (faces.empty() && std::max(gray8.rows, gray8.cols) <= 1024) {
    dlib::pyramid_up(pixels);
    scale = 2.0;
    faces = impl_->detector(pixels);
  }
  if (faces.empty()) throw InvalidArgument(source + ": no face found");
  if (faces.size() > 1)
    throw InvalidArgument(source + ": " + std::to_string(faces.size()) +
                          " faces found; a prototype must show exactly one face");
  const dlib::full_object_detection shape = impl_->predictor(pixels, faces.front());
  Points points(shape.num_parts(), 2);
  for (unsigned long i = 0; i < shape.num_parts(); ++i) {
    // dlib's pyramid_up maps pixel centre x to 2x (its pyramid_down<2> geometry), so dividing inverts it.
    points(i, 0) = shape.part(i).x() / scale;
    points(i, 1) = shape.part(i).y() / scale;
  }
  return points;
}

}  // namespace facesynth
