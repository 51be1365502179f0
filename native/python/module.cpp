// Python bindings only: numpy <-> cv::Mat, GIL release around long work, C++ exceptions to Python ones.
// No algorithm lives here.
#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/model.h>
#include <facesynth/model_file.h>
#include <facesynth/points.h>
#include <facesynth/steerable_pyramid.h>
#include <facesynth/synthesis.h>
#include <facesynth/uv_analysis.h>
#include <facesynth/uv_maps.h>
#include <facesynth/uv_prototype_set.h>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace py = pybind11;
using namespace facesynth;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A cv::Mat view of a C-contiguous float32 array of shape H by W or H by W by C (C = 1 or 3); no copy, so the
// array must outlive the view.
cv::Mat image_view(const FloatArray& array, const char* what) {
  const auto info = array.request();
  if (info.ndim == 2) return cv::Mat(int(info.shape[0]), int(info.shape[1]), CV_32FC1, info.ptr);
  if (info.ndim == 3 && (info.shape[2] == 1 || info.shape[2] == 3))
    return cv::Mat(int(info.shape[0]), int(info.shape[1]), CV_32FC(int(info.shape[2])), info.ptr);
  throw InvalidArgument(std::string(what) + " must have shape (H, W) or (H, W, C) with C = 1 or 3");
}

// Hands a cv::Mat to numpy without copying: the array keeps the Mat's buffer alive through a capsule.
py::array to_array(const cv::Mat& image, bool squeeze_channels = true) {
  auto* owner = new cv::Mat(image.isContinuous() ? image : image.clone());
  py::capsule release(owner, [](void* pointer) { delete static_cast<cv::Mat*>(pointer); });
  const py::ssize_t h = owner->rows, w = owner->cols, c = owner->channels();
  const auto itemsize = static_cast<py::ssize_t>(sizeof(float));
  if (c == 1 && squeeze_channels)
    return py::array_t<float>({h, w}, {w * itemsize, itemsize}, owner->ptr<float>(), release);
  return py::array_t<float>({h, w, c}, {w * c * itemsize, c * itemsize, itemsize}, owner->ptr<float>(), release);
}

// An N by D float64 array as a matrix (D = 2 image points, 3 a UV model's feature vertices).
Eigen::MatrixXd matrix_from(const DoubleArray& array, int D, const char* what) {
  const auto info = array.request();
  if (info.ndim != 2 || info.shape[1] != D)
    throw InvalidArgument(std::string(what) + " must have shape (N, " + std::to_string(D) + ")" +
                          (info.ndim == 2 ? ", got (" + std::to_string(info.shape[0]) + ", " + std::to_string(info.shape[1]) + ")"
                                          : ", got ndim " + std::to_string(info.ndim)));
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      static_cast<const double*>(info.ptr), info.shape[0], D);
}

Points points_from(const DoubleArray& array, const char* what) { return matrix_from(array, 2, what); }

py::array_t<double> to_array(const Eigen::MatrixXd& matrix) {
  py::array_t<double> array({static_cast<py::ssize_t>(matrix.rows()), static_cast<py::ssize_t>(matrix.cols())});
  auto view = array.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < matrix.rows(); ++i)
    for (Eigen::Index d = 0; d < matrix.cols(); ++d) view(i, d) = matrix(i, d);
  return array;
}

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
  py::array highpass() const { return stacked([](const SteerablePyramid& p) { return p.highpass(); }); }
  py::array lowpass() const { return stacked([](const SteerablePyramid& p) { return p.lowpass(); }); }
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

// A loaded or analysed model, shared immutably so later synthesis can run from several threads.
class PyModel {
 public:
  explicit PyModel(Model model)
      : model_(std::make_shared<const Model>(std::move(model))), synthesizer_(std::make_shared<Synthesizer>(model_)) {}

  static SynthesisOptions options_for(const Model& model, const std::string& method, double threshold) {
    SynthesisOptions options = recommended_synthesis_options(model);
    if (method == "blendshape") options.method = SynthesisMethod::blendshape;
    else if (method != "multilayer") throw InvalidArgument("method must be 'multilayer' or 'blendshape', got '" + method + "'");
    if (!(threshold >= 0 && threshold <= 1)) throw InvalidArgument("threshold must be in [0, 1]");
    options.threshold = threshold;
    return options;
  }

  py::array synthesize(const DoubleArray& points, const std::string& method, double threshold, py::object out,
                       bool post_warp, double candidate_weight, int selection_smoothing,
                       std::optional<int> blended_levels, std::optional<int> restored_levels, double restore_limit,
                       const std::string& layout, const std::string& outside) const {
    const Model& m = *model_;
    const Eigen::MatrixXd p = matrix_from(points, m.point_dimensions(), "points");
    SynthesisOptions options = options_for(m, method, threshold);
    options.post_warp = post_warp;
    options.candidate_weight = candidate_weight;
    options.selection_smoothing = selection_smoothing;
    if (blended_levels) options.blended_levels = *blended_levels;
    if (restored_levels) options.restored_levels = *restored_levels;
    options.restore_limit = restore_limit;
    if (outside != "neutral" && outside != "dominant")
      throw InvalidArgument("outside must be 'neutral' or 'dominant', got '" + outside + "'");
    options.outside = outside == "dominant" ? OutsideSource::dominant : OutsideSource::neutral;
    if (layout != "hwc" && layout != "blender")
      throw InvalidArgument("layout must be 'hwc' or 'blender', got '" + layout + "'");
    const bool blender = layout == "blender";
    const py::ssize_t h = m.image_size.height, w = m.image_size.width, c = blender ? 4 : m.channels;
    py::array_t<float> result;
    if (out.is_none()) {
      result = py::array_t<float>({h, w, c});
    } else {
      // Written in place: must be exactly (H, W, C) float32 and C-contiguous — no silent copy.
      if (!py::isinstance<py::array_t<float>>(out)) throw InvalidArgument("out must be a float32 numpy array");
      result = out.cast<py::array_t<float>>();
      const auto info = result.request();
      if (info.ndim != 3 || info.shape[0] != h || info.shape[1] != w || info.shape[2] != c)
        throw InvalidArgument("out must have shape (" + std::to_string(h) + ", " + std::to_string(w) + ", " +
                              std::to_string(c) + ")" + (blender ? " for layout='blender'" : ""));
      if (!(result.flags() & py::array::c_style) || !result.writeable())
        throw InvalidArgument("out must be a writeable C-contiguous array");
    }
    float* data = result.mutable_data();
    {
      py::gil_scoped_release release;
      if (blender) {
        // One frame buffer per thread, reused: a live rig asks for a frame per mouse move.
        thread_local cv::Mat frame;
        frame.create(int(h), int(w), CV_32FC(m.channels));
        synthesizer_->synthesize(p, options, frame);
        to_bottom_up_rgba(frame, m.source_depth != CV_32F, data);
      } else {
        cv::Mat target(int(h), int(w), CV_32FC(int(c)), data);
        synthesizer_->synthesize(p, options, target);
      }
    }
    return result;
  }

  py::array weights(const DoubleArray& points) const {
    const Eigen::MatrixXd p = matrix_from(points, model_->point_dimensions(), "points");
    Eigen::MatrixXd w;
    {
      py::gil_scoped_release release;
      w = synthesizer_->weights(p, {});
    }
    py::array_t<double> array({static_cast<py::ssize_t>(w.rows()), static_cast<py::ssize_t>(w.cols())});
    auto view = array.mutable_unchecked<2>();
    for (Eigen::Index r = 0; r < w.rows(); ++r)
      for (Eigen::Index i = 0; i < w.cols(); ++i) view(r, i) = w(r, i);
    return array;
  }

  static PyModel analyze(const std::filesystem::path& directory, std::optional<std::string> neutral,
                         const py::object& regions, int grid, int levels, int orientations, py::object progress) {
    PrototypeSetOptions set_options;
    set_options.neutral = std::move(neutral);
    AnalysisOptions options;
    options.segmentation.grid = grid;
    options.levels = levels;
    options.orientations = orientations;
    if (!regions.is_none() && !(py::isinstance<py::str>(regions) && regions.cast<std::string>() == "auto")) {
      if (!py::isinstance<py::int_>(regions)) throw InvalidArgument("regions must be 'auto', None or an int");
      options.segmentation.regions = regions.cast<int>();
    }
    ProgressCallback callback;
    if (!progress.is_none()) {
      callback = [progress](double fraction, const std::string& stage) {
        py::gil_scoped_acquire acquire;  // called from the analysing thread, which released the GIL
        progress(fraction, stage);
      };
    }
    py::gil_scoped_release release;
    if (is_uv_prototype_set(directory)) return PyModel(analyze_uv_maps(load_uv_prototype_set(directory), options, callback));
    const PrototypeSet set = load_prototype_set(directory, set_options);
    return PyModel(facesynth::analyze(set, options, callback));
  }

  static PyModel load(const std::filesystem::path& path) {
    py::gil_scoped_release release;
    return PyModel(load_model(path));
  }
  void save(const std::filesystem::path& path) const {
    py::gil_scoped_release release;
    save_model(*model_, path);
  }
  py::array regions() const {
    const cv::Mat labels = model_->segmentation.pixel_labels();
    py::array_t<int32_t> array({labels.rows, labels.cols});
    std::memcpy(array.mutable_data(), labels.data, labels.total() * sizeof(int32_t));
    return array;
  }
  py::tuple shape() const { return py::make_tuple(model_->image_size.height, model_->image_size.width, model_->channels); }
  const Model& get() const { return *model_; }

 private:
  std::shared_ptr<const Model> model_;
  std::shared_ptr<const Synthesizer> synthesizer_;
};

}  // namespace

PYBIND11_MODULE(_facesynth, m) {
  m.doc() = "facesynth native core: detail-preserving facial expression synthesis (bindings only).";
  m.attr("__version__") = FACESYNTH_VERSION;

  static py::exception<FileError> file_error(m, "FileError", PyExc_OSError);
  file_error.attr("__doc__") = "A file or folder that cannot be read, parsed or written (an OSError); the message "
                               "starts with the path.";
  py::register_exception_translator([](std::exception_ptr pointer) {
    try {
      if (pointer) std::rethrow_exception(pointer);
    } catch (const FileError& error) {
      PyErr_SetString(file_error.ptr(), error.what());
    } catch (const cv::Exception& error) {
      PyErr_SetString(PyExc_RuntimeError, error.what());
    }
  });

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
      .def("level_shape", [](const PyPyramid& p, int level) {
            if (level < 0 || level > p.layout().levels)
              throw InvalidArgument("level must be in [0, " + std::to_string(p.layout().levels) + "]");
            const cv::Size s = p.layout().level_size(level);
            return py::make_tuple(s.height, s.width);
          }, py::arg("level"), "(H, W) of the bands of `level` (level == levels: the lowpass).");

  py::class_<PyModel>(m, "Model", R"doc(
A facesynth model: the offline analysis of one face's prototype set (alignment, regions, pyramid layers and
statistics). Create with Model.analyze(directory, ...) or Model.load(path); save with model.save(path).
)doc")
      .def_static("analyze", &PyModel::analyze, py::arg("directory"), py::kw_only(), py::arg("neutral") = py::none(),
                  py::arg("regions") = "auto", py::arg("grid") = 64, py::arg("levels") = 3, py::arg("orientations") = 4,
                  py::arg("progress") = py::none(),
                  "Analyses a prototype folder (images + .pts; missing .pts are detected with dlib), or a UV\n"
                  "prototype set (write_uv_prototype_set; prototypes.json kind uv_map) without alignment.\n"
                  "progress: optional callable(fraction, stage), called from the analysing thread.")
      .def_static("load", &PyModel::load, py::arg("path"), "Loads and validates a model file (OSError when bad).")
      .def("save", &PyModel::save, py::arg("path"), "Saves the model atomically.")
      .def("synthesize", &PyModel::synthesize, py::arg("points"), py::arg("method") = "multilayer",
           py::arg("threshold") = 0.65, py::arg("out") = py::none(), py::kw_only(), py::arg("post_warp") = true,
           py::arg("candidate_weight") = SynthesisOptions{}.candidate_weight,
           py::arg("selection_smoothing") = SynthesisOptions{}.selection_smoothing,
           py::arg("blended_levels") = py::none(), py::arg("restored_levels") = py::none(),
           py::arg("restore_limit") = SynthesisOptions{}.restore_limit, py::arg("layout") = "hwc",
           py::arg("outside") = "neutral",
           "The expression at `points`: float32 (H, W, C). Points: (N, 2) image coordinates for photo models,\n"
           "(N, 3) feature-vertex positions (the mesh's local frame) for UV models (kind 'uv_map').\n"
           "method: 'multilayer' or 'blendshape'; threshold: maximum-effect enhancement (0.65).\n"
           "out: optional preallocated C-contiguous float32 (H, W, C) array, written in place and returned.\n"
           "post_warp: False gives the expression's texture in the neutral's geometry (no warp to the points).\n"
           "candidate_weight, selection_smoothing, blended_levels, restored_levels, restore_limit: the detail\n"
           "options of native/include/facesynth/synthesis.h (the CLI's DETAIL OPTIONS); blended_levels=0,\n"
           "restored_levels=0 is the paper's tile choice at every level; None: the model kind's default\n"
           "(photos 3 and 2, UV maps 1 and 1: synthesis.h recommended_synthesis_options).\n"
           "outside: who gives the outside of the face and its rim — 'neutral' (default: no ghost of two\n"
           "silhouettes on the way between prototypes) or 'dominant' (the prototype that dominates the whole\n"
           "face, so that one synthesised at its own points comes back whole).\n"
           "layout: 'hwc' (default) gives (H, W, C) top row first, values as the prototypes hold them; 'blender'\n"
           "gives (H, W, 4) as a Blender image's pixels: rows bottom to top, RGB (grey repeated), alpha 1, and\n"
           "scene-linear (8/16-bit photos sRGB-decoded; float prototypes unchanged), ready for foreach_set\n"
           "(a UV model's signed offsets as they are: a Displace modifier reads them with its texture's\n"
           "use_clamp off).\n"
           "Releases the GIL; safe to call from several threads on one model.")
      .def("warp_positions", [](const PyModel& m, const DoubleArray& points, const DoubleArray& positions) {
            const Points p = points_from(points, "points"), x = points_from(positions, "positions");
            Points moved;
            {
              py::gil_scoped_release release;
              moved = post_warp_positions(m.get(), p, x);
            }
            return to_array(moved);
          }, py::arg("points"), py::arg("positions"),
           "Where the post-warp to `points` moves `positions` ((M, 2), the neutral's image coordinates): the\n"
           "forward map, for a mesh deformed in place of the pixel post-warp (synthesize(post_warp=False)).")
      .def("weights", &PyModel::weights, py::arg("points"),
           "Region blend weights for `points`: float64 (regions, prototypes), each row on the simplex.")
      .def("regions", &PyModel::regions, "Region label of every pixel, int32 (H, W); -1 outside the face.")
      .def_property_readonly("shape", &PyModel::shape, "(H, W, C) of the neutral image and of every output.")
      .def_property_readonly("n_points", [](const PyModel& m) { return m.get().point_count(); })
      .def_property_readonly("neutral_points", [](const PyModel& m) { return to_array(m.get().neutral_points); })
      .def_property_readonly("point_names", [](const PyModel& m) { return m.get().shown_point_names(); },
                             "A name per feature point: prototypes.json's point_names, else the 68 layout's "
                             "(face_layout.h), else point_<i>.")
      .def_property_readonly("kind", [](const PyModel& m) { return m.get().kind == ModelKind::uv_map ? "uv_map" : "photo"; },
                             "'photo' (image space: aligned, post-warped, (N, 2) points) or 'uv_map' (a mesh's UV\n"
                             "space: in correspondence, (N, 3) feature-vertex positions).")
      .def_property_readonly("description", [](const PyModel& m) { return m.get().description(); },
                             "What the pixels are: 'colour photo', 'grey photo', 'single-channel map' or 'vector map'.")
      .def_property_readonly("point_dimensions", [](const PyModel& m) { return m.get().point_dimensions(); },
                             "Coordinates per feature point synthesize takes: 2 (photos) or 3 (UV maps).")
      .def_property_readonly("recommended_options", [](const PyModel& m) {
        const SynthesisOptions o = recommended_synthesis_options(m.get());
        py::dict options;
        options["blended_levels"] = o.blended_levels;
        options["restored_levels"] = o.restored_levels;
        return options;
      }, "The detail defaults of the model's kind (synthesis.h recommended_synthesis_options), as synthesize's\n"
         "keyword arguments: photos blend 3 levels and restore 2, UV maps 1 and 1.")
      .def_property_readonly("prototype_positions", [](const PyModel& m) {
        py::list positions;
        for (const auto& p : m.get().prototypes) positions.append(to_array(p.positions));
        return positions;
      }, "UV models: each prototype's feature-vertex positions, one (N, 3) array each; photos: empty arrays.")
      .def_property_readonly("coverage", [](const PyModel& m) {
        const cv::Mat& mask = m.get().face_mask;
        py::array_t<uint8_t> array({mask.rows, mask.cols});
        std::memcpy(array.mutable_data(), mask.data, mask.total());
        return array;
      }, "uint8 (H, W): the face mask (photos) or the texels a UV layout covers (UV maps), 255 inside.")
      .def_property_readonly("encoding", [](const PyModel& m) {
        return m.get().source_depth == CV_32F ? "linear" : "srgb";
      }, "'srgb' for 8/16-bit prototypes (photos: sRGB-encoded values), 'linear' for float ones (EXR maps).")
      .def_property_readonly("prototype_names", [](const PyModel& m) {
        std::vector<std::string> names;
        for (const auto& p : m.get().prototypes) names.push_back(p.name);
        return names;
      })
      .def_property_readonly("prototype_points", [](const PyModel& m) {
        py::list points;
        for (const auto& p : m.get().prototypes) points.append(to_array(p.points));
        return points;
      }, "The prototypes' points as given, one (N, 2) array each.")
      .def_property_readonly("neutral", [](const PyModel& m) { return m.get().prototypes[size_t(m.get().neutral_index)].name; })
      .def_property_readonly("region_points", [](const PyModel& m) { return m.get().segmentation.region_points; },
                             "Per region, the indices of its controlling feature points.")
      .def_property_readonly("resident_bytes", [](const PyModel& m) { return m.get().resident_bytes(); })
      .def("__repr__", [](const PyModel& m) {
        const Model& model = m.get();
        return "<facesynth.Model " + std::to_string(model.image_size.width) + "x" + std::to_string(model.image_size.height) +
               "x" + std::to_string(model.channels) + ", " + std::to_string(model.prototypes.size()) + " prototypes, " +
               std::to_string(model.segmentation.region_count) + " regions>";
      });

  m.def("write_uv_prototype_set", [](const std::filesystem::path& folder, const std::vector<std::string>& names,
                                     const std::vector<FloatArray>& maps,
                                     const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& coverage,
                                     const DoubleArray& feature_uv, const std::vector<DoubleArray>& positions,
                                     const std::string& neutral, const std::vector<int>& feature_vertices,
                                     const std::vector<std::string>& point_names, const py::object& seams) {
        UvPrototypeSet set;
        if (!seams.is_none()) set.seams = matrix_from(seams.cast<DoubleArray>(), 8, "seams");
        for (const FloatArray& map : maps) set.maps.push_back(image_view(map, "maps[i]").clone());
        const auto info = coverage.request();
        if (info.ndim != 2) throw InvalidArgument("coverage must have shape (H, W)");
        set.coverage = cv::Mat(int(info.shape[0]), int(info.shape[1]), CV_8U, const_cast<void*>(info.ptr)).clone();
        set.names = names;
        set.feature_uv = matrix_from(feature_uv, 2, "feature_uv");
        for (const DoubleArray& p : positions) set.positions.push_back(matrix_from(p, 3, "positions[i]"));
        const auto found = std::find(names.begin(), names.end(), neutral);
        if (found == names.end()) throw InvalidArgument("neutral '" + neutral + "' is not one of the names");
        set.neutral_index = size_t(found - names.begin());
        set.feature_vertices = feature_vertices;
        set.point_names = point_names;
        py::gil_scoped_release release;
        save_uv_prototype_set(set, folder);
      }, py::arg("folder"), py::arg("names"), py::arg("maps"), py::arg("coverage"), py::arg("feature_uv"),
      py::arg("positions"), py::arg("neutral"), py::kw_only(), py::arg("feature_vertices") = std::vector<int>{},
      py::arg("point_names") = std::vector<std::string>{}, py::arg("seams") = py::none(),
      "Writes a UV prototype set (uv_prototype_set.h) that Model.analyze and the CLI's analyze read: maps float32\n"
      "(H, W) or (H, W, 3) in the mesh's UV space (top row first), coverage uint8 (H, W), feature_uv (N, 2) in\n"
      "[0, 1], positions (N, 3) per prototype. ValueError naming the problem for an inconsistent set.");
  m.def("rasterize_uv", [](const DoubleArray& corner_uvs, const DoubleArray& corner_values, int width, int height) {
        const auto uv_info = corner_uvs.request(), value_info = corner_values.request();
        if (uv_info.ndim != 2 || uv_info.shape[1] != 2)
          throw InvalidArgument("corner_uvs must have shape (3F, 2)");
        if (value_info.ndim != 2 || value_info.shape[0] != uv_info.shape[0])
          throw InvalidArgument("corner_values must have shape (3F, C), one row per corner of corner_uvs");
        const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> uvs(
            corner_uvs.data(), uv_info.shape[0], 2);
        const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> values(
            corner_values.data(), value_info.shape[0], value_info.shape[1]);
        cv::Mat map, coverage;
        std::vector<std::pair<int, int>> overlaps;
        {
          py::gil_scoped_release release;
          rasterize_uv(uvs, values, cv::Size(width, height), map, coverage, overlaps);
        }
        py::array_t<uint8_t> mask({coverage.rows, coverage.cols});
        std::memcpy(mask.mutable_data(), coverage.data, coverage.total());
        return py::make_tuple(to_array(map, false), mask, overlaps);
      }, py::arg("corner_uvs"), py::arg("corner_values"), py::arg("width"), py::arg("height"),
      "Rasterises triangles' per-corner values into a mesh's UV space (uv_maps.h): corner_uvs (3F, 2), UV (0, 0)\n"
      "bottom-left; corner_values (3F, C), 1 <= C <= 4. Returns (map float32 (H, W, C) top row first,\n"
      "coverage uint8 (H, W) 255 where a triangle lies, overlaps: [(s, t)] triangle pairs sharing texels).");
  m.def("uv_seams", [](const DoubleArray& corner_uvs, const py::array_t<int, py::array::c_style | py::array::forcecast>& corner_vertices) {
        const auto uv_info = corner_uvs.request(), vertex_info = corner_vertices.request();
        if (uv_info.ndim != 2 || uv_info.shape[1] != 2) throw InvalidArgument("corner_uvs must have shape (3F, 2)");
        if (vertex_info.ndim != 1 || vertex_info.shape[0] != uv_info.shape[0])
          throw InvalidArgument("corner_vertices must have shape (3F,), one vertex per row of corner_uvs");
        const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> uvs(corner_uvs.data(),
                                                                                              uv_info.shape[0], 2);
        const Eigen::Map<const Eigen::VectorXi> vertices(corner_vertices.data(), vertex_info.shape[0]);
        Eigen::MatrixXd seams;
        {
          py::gil_scoped_release release;
          seams = uv_seams(uvs, vertices);
        }
        return to_array(seams);
      }, py::arg("corner_uvs"), py::arg("corner_vertices"),
      "A mesh's UV seams (uv_maps.h): corner_uvs (3F, 2) and corner_vertices (3F,) the mesh vertex of each\n"
      "corner. Returns (S, 8) float64: per edge whose two triangles' UVs differ, [u_a0, v_a0, u_a1, v_a1, u_b0,\n"
      "v_b0, u_b1, v_b1] (its UV segment in each, a0 and b0 the same vertex): write_uv_prototype_set's seams.");
  m.def("push_pull_fill", [](const FloatArray& map, const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& coverage) {
        cv::Mat filled = image_view(map, "map").clone();
        const auto info = coverage.request();
        if (info.ndim != 2 || info.shape[0] != filled.rows || info.shape[1] != filled.cols)
          throw InvalidArgument("coverage must have shape (" + std::to_string(filled.rows) + ", " +
                                std::to_string(filled.cols) + ")");
        const cv::Mat mask(filled.rows, filled.cols, CV_8U, const_cast<void*>(info.ptr));
        {
          py::gil_scoped_release release;
          push_pull_fill(filled, mask);
        }
        return to_array(filled, map.ndim() == 2);
      }, py::arg("map"), py::arg("coverage"),
      "The texels where coverage is 0 filled by push-pull (uv_maps.h); covered texels unchanged. Returns a copy.");
  m.def("read_image", [](const std::filesystem::path& path) {
        ImageFile file;
        {
          py::gil_scoped_release release;
          file = read_image(path);
        }
        return to_array(file.pixels, false);
      }, py::arg("path"),
      "Reads PNG/JPEG/TIFF/EXR as float32 (H, W, C), RGB order; 8/16-bit scaled to [0, 1], float unchanged.");
  m.def("write_image", [](const std::filesystem::path& path, const FloatArray& image, std::optional<int> bits) {
        const cv::Mat view = image_view(image, "image");
        if (bits && *bits != 8 && *bits != 16 && *bits != 32) throw InvalidArgument("bits must be 8, 16 or 32");
        const int depth = !bits ? default_depth_for(path) : *bits == 8 ? CV_8U : *bits == 16 ? CV_16U : CV_32F;
        py::gil_scoped_release release;
        write_image(path, view, depth);
      }, py::arg("path"), py::arg("image"), py::arg("bits") = py::none(),
      "Writes an image atomically; format from the extension (.png, .jpg, .tif, .exr). bits: 8, 16 or 32\n"
      "(float); default 32 for .exr, else 8.");
  m.def("read_pts", [](const std::filesystem::path& path) { return to_array(read_pts(path)); }, py::arg("path"),
        "Reads an iBUG .pts file as an (N, 2) float64 array.");
  m.def("write_pts", [](const std::filesystem::path& path, const DoubleArray& points) {
        write_pts(path, points_from(points, "points"));
      }, py::arg("path"), py::arg("points"), "Writes (N, 2) points as an iBUG .pts file, atomically.");
  m.def("detect_landmarks", [](const FloatArray& image, std::optional<std::filesystem::path> shape_predictor) {
        const cv::Mat view = image_view(image, "image");
        Points points;
        {
          py::gil_scoped_release release;
          const LandmarkDetector detector(shape_predictor.value_or(default_shape_predictor_path()));
          points = detector.detect(view, "image");
        }
        return to_array(points);
      }, py::arg("image"), py::arg("shape_predictor") = py::none(),
      "dlib 68-point landmarks of the single face in `image` (float (H, W[, C]) in [0, 1]); (68, 2) array.\n"
      "ValueError when no face or several faces are found.");
  m.def("align", [](const FloatArray& image, const DoubleArray& points, const FloatArray& neutral_image,
                    const DoubleArray& neutral_points, bool equalize) {
        const cv::Mat source = image_view(image, "image"), neutral = image_view(neutral_image, "neutral_image");
        const Points p = points_from(points, "points"), q = points_from(neutral_points, "neutral_points");
        AlignmentOptions options;
        options.equalize_colours = equalize;
        AlignedPrototype aligned;
        {
          py::gil_scoped_release release;
          aligned = align_to_neutral(source, p, neutral, q, options);
        }
        py::dict result;
        result["image"] = to_array(aligned.image, image.ndim() == 2);
        result["motion"] = to_array(aligned.motion, false);
        result["points"] = to_array(aligned.points);
        return result;
      }, py::arg("image"), py::arg("points"), py::arg("neutral_image"), py::arg("neutral_points"),
      py::arg("equalize") = true,
      "Aligns a prototype to the neutral face (head motion removed, TPS warp, colours matched).\n"
      "Returns {'image': neutral-sized image, 'motion': (H, W, 2) motion field, 'points': head-free points}.");
}
