#include <facesynth/steerable_pyramid.h>

#include <vector>

#include "bindings.h"

namespace facesynth::python {
namespace {

// One steerable pyramid per channel, behaving as one pyramid of H by W by C bands.
class PyPyramid {
 public:
  PyPyramid(const FloatArray& image, int levels, int orientations) {
    const cv::Mat view = image_view(image, "image");
    squeeze_ = image.ndim() == 2;
    py::gil_scoped_release release;
    std::vector<cv::Mat> planes;
    cv::split(view, planes);
    for (const cv::Mat& plane : planes) pyramids_.emplace_back(plane, levels, orientations);
  }

  py::array band(int level, int orientation) const {
    return stacked([&](const SteerablePyramid& p) { return p.band(level, orientation); });
  }
  py::array highpass_band(int orientation) const {
    return stacked([&](const SteerablePyramid& p) { return p.highpass_band(orientation); });
  }
  py::array highpass() const {
    return stacked([](const SteerablePyramid& p) { return p.highpass(); });
  }
  py::array lowpass() const {
    return stacked([](const SteerablePyramid& p) { return p.lowpass(); });
  }
  py::array reconstruct() const {
    cv::Mat merged;
    {
      py::gil_scoped_release release;
      std::vector<cv::Mat> planes;
      for (const auto& p : pyramids_) planes.push_back(p.reconstruct());
      cv::merge(planes, merged);
    }
    return to_array(merged, squeeze_);
  }
  const PyramidLayout& layout() const { return pyramids_.front().layout(); }

 private:
  template <typename Get>
  py::array stacked(Get get) const {
    std::vector<cv::Mat> planes;
    for (const auto& p : pyramids_) planes.push_back(get(p));
    cv::Mat merged;
    cv::merge(planes, merged);
    return to_array(merged, squeeze_);
  }

  std::vector<SteerablePyramid> pyramids_;
  bool squeeze_ = true;
};

}  // namespace

void bind_pyramid(py::module_& m) {
  py::class_<PyPyramid>(m, "SteerablePyramid", R"doc(
Steerable pyramid of an image (exact reconstruction; see native/include/facesynth/steerable_pyramid.h).

image: float array (H, W) or (H, W, C); C > 1 is decomposed per channel and every band has C channels.
levels: 1 .. floor(log2(min(H, W))) - 2. orientations: 1 .. 16. Periodic boundary (frequency domain).
)doc")
      .def(py::init<const FloatArray&, int, int>(), py::arg("image"), py::arg("levels") = 3,
           py::arg("orientations") = 4)
      .def("band", &PyPyramid::band, py::arg("level"), py::arg("orientation"),
           "Band of level 0 .. levels-1 and orientation 0 .. K-1 (orientation k tuned to angle k*pi/K).")
      .def("highpass_band", &PyPyramid::highpass_band, py::arg("orientation"),
           "Orientation sub-band of the high-pass residual (the paper's split), full size.")
      .def_property_readonly("highpass", &PyPyramid::highpass, "The whole high-pass residual, full size.")
      .def_property_readonly("lowpass", &PyPyramid::lowpass, "The lowpass residual after all levels.")
      .def("reconstruct", &PyPyramid::reconstruct, "Collapses the pyramid back into an image.")
      .def_property_readonly("levels", [](const PyPyramid& p) { return p.layout().levels; })
      .def_property_readonly("orientations", [](const PyPyramid& p) { return p.layout().orientations; })
      .def(
          "level_shape",
          [](const PyPyramid& p, int level) {
            if (level < 0 || level > p.layout().levels)
              throw InvalidArgument("level must be in [0, " + std::to_string(p.layout().levels) + "]");
            const cv::Size s = p.layout().level_size(level);
            return py::make_tuple(s.height, s.width);
          },
          py::arg("level"), "(H, W) of the bands of `level` (level == levels: the lowpass).");
}

}  // namespace facesynth::python
