// Python bindings only: numpy <-> cv::Mat and Eigen, GIL release around long work, C++ exceptions to Python
// ones. No algorithm lives here. One bind_* function per bound class or family of functions, each in its file.
#pragma once

#include <facesynth/errors.h>
#include <facesynth/points.h>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <Eigen/Core>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace facesynth::python {

namespace py = pybind11;

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A cv::Mat view of a C-contiguous float32 array of shape H by W or H by W by C (C = 1 or 3); no copy, so the
// array must outlive the view.
inline cv::Mat image_view(const FloatArray& array, const char* what) {
  const auto info = array.request();
  if (info.ndim == 2) return cv::Mat(int(info.shape[0]), int(info.shape[1]), CV_32FC1, info.ptr);
  if (info.ndim == 3 && (info.shape[2] == 1 || info.shape[2] == 3))
    return cv::Mat(int(info.shape[0]), int(info.shape[1]), CV_32FC(int(info.shape[2])), info.ptr);
  throw InvalidArgument(std::string(what) + " must have shape (H, W) or (H, W, C) with C = 1 or 3");
}

// Hands a cv::Mat to numpy without copying: the array keeps the Mat's buffer alive through a capsule.
inline py::array to_array(const cv::Mat& image, bool squeeze_channels = true) {
  auto* owner = new cv::Mat(image.isContinuous() ? image : image.clone());
  py::capsule release(owner, [](void* pointer) { delete static_cast<cv::Mat*>(pointer); });
  const py::ssize_t h = owner->rows, w = owner->cols, c = owner->channels();
  const auto itemsize = static_cast<py::ssize_t>(sizeof(float));
  if (c == 1 && squeeze_channels)
    return py::array_t<float>({h, w}, {w * itemsize, itemsize}, owner->ptr<float>(), release);
  return py::array_t<float>({h, w, c}, {w * c * itemsize, c * itemsize, itemsize}, owner->ptr<float>(), release);
}

// An N by D float64 array as a matrix (D = 2 image points, 3 a UV model's feature vertices).
inline Eigen::MatrixXd matrix_from(const DoubleArray& array, int D, const char* what) {
  const auto info = array.request();
  if (info.ndim != 2 || info.shape[1] != D)
    throw InvalidArgument(std::string(what) + " must have shape (N, " + std::to_string(D) + ")" +
                          (info.ndim == 2
                               ? ", got (" + std::to_string(info.shape[0]) + ", " + std::to_string(info.shape[1]) + ")"
                               : ", got ndim " + std::to_string(info.ndim)));
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      static_cast<const double*>(info.ptr), info.shape[0], D);
}

inline Points points_from(const DoubleArray& array, const char* what) { return matrix_from(array, 2, what); }

inline py::array_t<double> to_array(const Eigen::MatrixXd& matrix) {
  py::array_t<double> array({static_cast<py::ssize_t>(matrix.rows()), static_cast<py::ssize_t>(matrix.cols())});
  auto view = array.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < matrix.rows(); ++i)
    for (Eigen::Index d = 0; d < matrix.cols(); ++d) view(i, d) = matrix(i, d);
  return array;
}

// Matrices of one shape (each R by C) as a float64 (count, R, C) array; `rows`, `columns` give the shape when
// there are none.
template <typename Matrix>
py::array_t<double> to_array(const std::vector<Matrix>& matrices, Eigen::Index rows, Eigen::Index columns) {
  py::array_t<double> array({static_cast<py::ssize_t>(matrices.size()), static_cast<py::ssize_t>(rows),
                             static_cast<py::ssize_t>(columns)});
  auto view = array.mutable_unchecked<3>();
  for (std::size_t k = 0; k < matrices.size(); ++k)
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index d = 0; d < columns; ++d) view(py::ssize_t(k), i, d) = matrices[k](i, d);
  return array;
}

// A progress callable (or None) as a ProgressCallback called from a thread that released the GIL.
inline std::function<void(double, const std::string&)> progress_from(const py::object& progress) {
  if (progress.is_none()) return {};
  return [progress](double fraction, const std::string& stage) {
    py::gil_scoped_acquire acquire;
    progress(fraction, stage);
  };
}

void bind_pyramid(py::module_& m);              // pyramid_binding.cpp: SteerablePyramid
void bind_option_tables(py::module_& m);       // option_tables_binding.cpp: synthesis_options(), tracking_options(), ...
void bind_model(py::module_& m);                // model_binding.cpp: Model
void bind_uv_maps(py::module_& m);              // uv_binding.cpp: write_uv_prototype_set, rasterize_uv, ...
void bind_files_and_alignment(py::module_& m);  // files_binding.cpp: read/write images and .pts, landmarks, align
void bind_arkit(py::module_& m);                // arkit_binding.cpp: arkit_take, read_arkit_take, ...
void bind_performance(py::module_& m);          // performance_binding.cpp: track, read_track, write_track

}  // namespace facesynth::python
