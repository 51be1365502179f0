#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/landmark_detector.h>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>
#include <dlib/opencv/cv_image.h>
#include <dlib/serialize.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <opencv2/imgproc.hpp>

namespace facesynth {

std::filesystem::path default_shape_predictor_path() {
  const char* chosen = std::getenv("FACESYNTH_SHAPE_PREDICTOR");
  return chosen && *chosen ? chosen : "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

namespace {

// dlib's shape_predictor, read from the same file, run by the same cascade, but returning the points before
// dlib rounds them to whole pixels: a tracked face at 400 by 300 would otherwise jitter by a pixel (a tenth of
// an eye's height) whenever a coordinate crosses .5. Its members are private in dlib, hence this copy of them
// (dlib 19.x's serialisation format, version 1).
struct SubpixelShapePredictor {
  dlib::matrix<float, 0, 1> initial_shape;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;
  std::vector<std::vector<unsigned long>> anchor_idx;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;

  int num_parts() const { return static_cast<int>(initial_shape.size() / 2); }

  template <typename Image>
  Points operator()(const Image& image, const dlib::rectangle& box) const {
    dlib::matrix<float, 0, 1> shape = initial_shape;
    std::vector<float> feature_pixel_values;
    for (std::size_t level = 0; level < forests.size(); ++level) {
      dlib::impl::extract_feature_pixel_values(image, box, shape, initial_shape, anchor_idx[level], deltas[level],
                                               feature_pixel_values);
      unsigned long leaf = 0;
      for (const dlib::impl::regression_tree& tree : forests[level]) shape += tree(feature_pixel_values, leaf);
    }
    const dlib::point_transform_affine to_image = dlib::impl::unnormalizing_tform(box);
    Points points(num_parts(), 2);
    for (int i = 0; i < num_parts(); ++i) {
      const dlib::vector<double, 2> point = to_image(dlib::vector<double, 2>(shape(2 * i), shape(2 * i + 1)));
      points(i, 0) = point.x();
      points(i, 1) = point.y();
    }
    return points;
  }
};

void deserialize(SubpixelShapePredictor& item, std::istream& in) {
  int version = 0;
  dlib::deserialize(version, in);
  if (version != 1) throw dlib::serialization_error("unknown shape_predictor version " + std::to_string(version));
  dlib::deserialize(item.initial_shape, in);
  dlib::deserialize(item.forests, in);
  dlib::deserialize(item.anchor_idx, in);
  dlib::deserialize(item.deltas, in);
}

dlib::array2d<unsigned char> dlib_image(const cv::Mat& gray8) {
  dlib::array2d<unsigned char> pixels(gray8.rows, gray8.cols);
  for (int y = 0; y < gray8.rows; ++y) std::copy_n(gray8.ptr<unsigned char>(y), gray8.cols, &pixels[y][0]);
  return pixels;
}

void check_gray(const cv::Mat& gray) {
  if (gray.empty() || gray.type() != CV_8UC1)
    throw InvalidArgument("face tracking takes an 8-bit one-channel image, got type " + std::to_string(gray.type()) +
                          (gray.empty() ? " (empty)" : ""));
}

}  // namespace

struct LandmarkDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  SubpixelShapePredictor predictor;
  std::mutex mutex;  // dlib's detector keeps scratch state
};

LandmarkDetector::LandmarkDetector(const std::filesystem::path& shape_predictor) : impl_(std::make_unique<Impl>()) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(shape_predictor, error))
    throw FileError(shape_predictor,
                    "shape predictor model not found, so feature points cannot be found "
                    "automatically: give the photos .pts files, or install dlib's 68-point "
                    "model (Debian package libdlib-data), or set FACESYNTH_SHAPE_PREDICTOR to "
                    "its shape_predictor_68_face_landmarks.dat");
  try {
    dlib::deserialize(shape_predictor.string()) >> impl_->predictor;
  } catch (const std::exception& failure) {
    throw FileError(shape_predictor, std::string("not a dlib shape predictor: ") + failure.what());
  }
  if (impl_->predictor.num_parts() != kDlibPointCount)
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
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  else gray = image;
  gray.convertTo(gray8, CV_8U, 255.0);
  dlib::array2d<unsigned char> pixels = dlib_image(gray8);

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
  Points points = impl_->predictor(pixels, faces.front());
  // Whole pixels, as dlib's own predictor rounds them (floor(x + 0.5)): stills keep the points they always had.
  // dlib's pyramid_up maps pixel centre x to 2x (its pyramid_down<2> geometry), so dividing inverts it.
  return points.unaryExpr([](double v) { return std::floor(v + 0.5); }) / scale;
}

std::vector<FaceBox> LandmarkDetector::find_faces(const cv::Mat& gray) const {
  check_gray(gray);
  dlib::array2d<unsigned char> pixels = dlib_image(gray);
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<dlib::rectangle> faces = impl_->detector(pixels);
  double scale = 1.0;
  if (faces.empty() && std::max(gray.rows, gray.cols) <= 1024) {  // as detect(): small faces upsampled
    dlib::pyramid_up(pixels);
    scale = 2.0;
    faces = impl_->detector(pixels);
  }
  std::vector<FaceBox> boxes;
  for (const dlib::rectangle& face : faces)
    boxes.push_back({face.left() / scale, face.top() / scale, face.right() / scale, face.bottom() / scale});
  std::sort(boxes.begin(), boxes.end(),
            [](const FaceBox& a, const FaceBox& b) { return a.width() * a.height() > b.width() * b.height(); });
  return boxes;
}

Points LandmarkDetector::fit(const cv::Mat& gray, const FaceBox& box) const {
  check_gray(gray);
  // dlib reads pixels through its generic-image interface: a view over the cv::Mat, no copy per frame.
  const dlib::cv_image<unsigned char> pixels(gray);
  const dlib::rectangle rectangle(std::lround(box.left), std::lround(box.top), std::lround(box.right),
                                  std::lround(box.bottom));
  return impl_->predictor(pixels, rectangle);  // the cascade keeps no state: no lock needed
}

}  // namespace facesynth
