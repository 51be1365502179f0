#include <facesynth/model.h>
#include <facesynth/animation.h>
#include <facesynth/arkit_performance.h>
#include <facesynth/model_file.h>
#include <facesynth/synthesis.h>
#include <facesynth/uv_analysis.h>
#include <facesynth/uv_prototype_set.h>
#include <facesynth/prototype_set.h>

#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "arkit_binding.h"
#include "bindings.h"
#include "performance_binding.h"
#include "option_tables_binding.h"

namespace facesynth::python {
namespace {

// A loaded or analysed model, shared immutably so later synthesis can run from several threads.
class PyModel {
 public:
  explicit PyModel(Model model)
      : model_(std::make_shared<const Model>(std::move(model))), synthesizer_(std::make_shared<Synthesizer>(model_)) {}

  py::array synthesize(const DoubleArray& points, py::object out, const std::string& layout,
                       const py::kwargs& keywords) const {
    const Model& m = *model_;
    const Eigen::MatrixXd p = matrix_from(points, m.point_dimensions(), "points");
    SynthesisOptions options = recommended_synthesis_options(m);
    apply_keywords(synthesis_option_fields(), keywords, options);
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

  int animate(const py::dict& track, const std::filesystem::path& out, std::optional<std::pair<int, int>> frames,
              std::optional<std::filesystem::path> audio, const py::object& progress,
              const py::kwargs& keywords) const {
    SynthesisOptions options = recommended_synthesis_options(*model_);
    apply_keywords(synthesis_option_fields(), keywords, options);
    const FaceTrack performance = track_from_dict(track);
    const FrameRange range = frames ? FrameRange{frames->first, frames->second} : FrameRange{};
    const ProgressCallback callback = progress_from(progress);
    py::gil_scoped_release release;
    return animate_to_file(*synthesizer_, performance, options, range, out, audio, callback);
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
                         py::object progress, const py::kwargs& keywords) {
    PrototypeSetOptions set_options;
    set_options.neutral = std::move(neutral);
    AnalysisOptions options;
    apply_keywords(analysis_option_fields(), keywords, options);
    const ProgressCallback callback = progress_from(progress);
    py::gil_scoped_release release;
    if (is_uv_prototype_set(directory))
      return PyModel(analyze_uv_maps(load_uv_prototype_set(directory), options, callback));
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
  py::tuple shape() const {
    return py::make_tuple(model_->image_size.height, model_->image_size.width, model_->channels);
  }
  const Model& get() const { return *model_; }

 private:
  std::shared_ptr<const Model> model_;
  std::shared_ptr<const Synthesizer> synthesizer_;
};

// What a model is: sizes, points, kind, prototypes, regions, memory.
void bind_model_properties(py::class_<PyModel>& model) {
  model.def_property_readonly("shape", &PyModel::shape, "(H, W, C) of the neutral image and of every output.")
      .def_property_readonly("n_points", [](const PyModel& m) { return m.get().point_count(); })
      .def_property_readonly("neutral_points", [](const PyModel& m) { return to_array(m.get().neutral_points); })
      .def_property_readonly(
          "point_names", [](const PyModel& m) { return m.get().shown_point_names(); },
          "A name per feature point: prototypes.json's point_names, else the 68 layout's "
          "(face_layout.h), else point_<i>.")
      .def_property_readonly(
          "kind", [](const PyModel& m) { return m.get().kind == ModelKind::uv_map ? "uv_map" : "photo"; },
          "'photo' (image space: aligned, post-warped, (N, 2) points) or 'uv_map' (a mesh's UV\n"
          "space: in correspondence, (N, 3) feature-vertex positions).")
      .def_property_readonly(
          "description", [](const PyModel& m) { return m.get().description(); },
          "What the pixels are: 'colour photo', 'grey photo', 'single-channel map' or 'vector map'.")
      .def_property_readonly(
          "point_dimensions", [](const PyModel& m) { return m.get().point_dimensions(); },
          "Coordinates per feature point synthesize takes: 2 (photos) or 3 (UV maps).")
      .def_property_readonly(
          "recommended_options",
          [](const PyModel& m) {
            const SynthesisOptions o = recommended_synthesis_options(m.get());
            py::dict options;
            for (const SynthesisOptionField& field : synthesis_option_fields())
              if (!field.varies.empty()) options[py::str(field.name)] = option_value(field, field.get(o));
            return options;
          },
          "The defaults that differ by model (synthesis_options.h recommended_synthesis_options, the options\n"
          "whose 'varies' is set), as synthesize's keywords: photos blend 3 levels and restore 2 with a rim of\n"
          "0.07, UV maps 1 and 1, float maps no rim.")
      .def_property_readonly(
          "prototype_positions",
          [](const PyModel& m) {
            py::list positions;
            for (const auto& p : m.get().prototypes) positions.append(to_array(p.positions));
            return positions;
          },
          "UV models: each prototype's feature-vertex positions, one (N, 3) array each; photos: empty arrays.")
      .def_property_readonly(
          "coverage",
          [](const PyModel& m) {
            const cv::Mat& mask = m.get().face_mask;
            py::array_t<uint8_t> array({mask.rows, mask.cols});
            std::memcpy(array.mutable_data(), mask.data, mask.total());
            return array;
          },
          "uint8 (H, W): the face mask (photos) or the texels a UV layout covers (UV maps), 255 inside.")
      .def_property_readonly(
          "encoding", [](const PyModel& m) { return m.get().source_depth == CV_32F ? "linear" : "srgb"; },
          "'srgb' for 8/16-bit prototypes (photos: sRGB-encoded values), 'linear' for float ones (EXR maps).")
      .def_property_readonly("prototype_names",
                             [](const PyModel& m) {
                               std::vector<std::string> names;
                               for (const auto& p : m.get().prototypes) names.push_back(p.name);
                               return names;
                             })
      .def_property_readonly(
          "prototype_points",
          [](const PyModel& m) {
            py::list points;
            for (const auto& p : m.get().prototypes) points.append(to_array(p.points));
            return points;
          },
          "The prototypes' points as given, one (N, 2) array each.")
      .def_property_readonly("neutral",
                             [](const PyModel& m) { return m.get().prototypes[size_t(m.get().neutral_index)].name; })
      .def_property_readonly(
          "neutral_reason", [](const PyModel& m) { return m.get().neutral_reason(); },
          "Which prototype is the neutral and why, one line: named (prototypes.json, neutral=), the first in sorted\n"
          "order with the mouth closed and both eyes open, or else the one nearest the set's median shape that is.")
      .def_property_readonly(
          "region_points", [](const PyModel& m) { return m.get().segmentation.region_points; },
          "Per region, the indices of its controlling feature points.")
      .def_property_readonly("resident_bytes", [](const PyModel& m) { return m.get().resident_bytes(); })
      .def("__repr__", [](const PyModel& m) {
        const Model& model = m.get();
        return "<facesynth.Model " + std::to_string(model.image_size.width) + "x" +
               std::to_string(model.image_size.height) + "x" + std::to_string(model.channels) + ", " +
               std::to_string(model.prototypes.size()) + " prototypes, " +
               std::to_string(model.segmentation.region_count) + " regions>";
      });
}

}  // namespace

void bind_model(py::module_& m) {
  static const std::string synthesize_doc = synthesize_docstring();
  static const std::string analyze_doc =
      "Analyses a prototype folder (images + .pts; missing .pts are detected with dlib), or a UV\n"
      "prototype set (write_uv_prototype_set; prototypes.json kind uv_map) without alignment.\n"
      "progress: optional callable(fraction, stage),\n"
      "called from the analysing thread. Keyword options (analysis_options(); native/include/facesynth/model.h):\n" +
      option_doc_lines(analysis_option_fields());
  py::class_<PyModel> model(m, "Model", R"doc(
A facesynth model: the offline analysis of one face's prototype set (alignment, regions, pyramid layers and
statistics). Create with Model.analyze(directory, ...) or Model.load(path); save with model.save(path).
)doc");
  model
      .def_static("analyze", &PyModel::analyze, py::arg("directory"), py::kw_only(), py::arg("neutral") = py::none(),
                  py::arg("progress") = py::none(), analyze_doc.c_str())
      .def_static("load", &PyModel::load, py::arg("path"), "Loads and validates a model file (OSError when bad).")
      .def("save", &PyModel::save, py::arg("path"), "Saves the model atomically.")
      .def("synthesize", &PyModel::synthesize, py::arg("points"), py::kw_only(), py::arg("out") = py::none(),
           py::arg("layout") = "hwc", synthesize_doc.c_str())
      .def("animate", &PyModel::animate, py::arg("track"), py::arg("out"), py::kw_only(),
           py::arg("frames") = py::none(), py::arg("audio") = py::none(), py::arg("progress") = py::none(),
           "Every frame of `track` (a track in this model's image: facesynth.retarget onto model.neutral_points)\n"
           "synthesised into `out` (facesynth animate): a video for .mp4, .mov or .mkv (through the ffmpeg\n"
           "program; audio: a file whose sound it gets), else a folder of frame_NNNNN.png. frames: (first,\n"
           "last) frame numbers, inclusive, last -1 for the end. Synthesis options as keywords, as synthesize\n"
           "takes them. A lost frame holds the last tracked one. Returns the number of frames written.")
      .def(
          "warp_positions",
          [](const PyModel& m, const DoubleArray& points, const DoubleArray& positions) {
            const Points p = points_from(points, "points"), x = points_from(positions, "positions");
            Points moved;
            {
              py::gil_scoped_release release;
              moved = post_warp_positions(m.get(), p, x);
            }
            return to_array(moved);
          },
          py::arg("points"), py::arg("positions"),
          "Where the post-warp to `points` moves `positions` ((M, 2), the neutral's image coordinates): the\n"
          "forward map, for a mesh deformed in place of the pixel post-warp (synthesize(post_warp=False)).")
      .def(
          "take_positions",
          [](const PyModel& m, const py::dict& take) {
            const ArkitTake converted = take_from_dict(take);
            std::vector<Eigen::MatrixXd> positions;
            {
              py::gil_scoped_release release;
              positions = arkit_take_positions(converted, m.get());
            }
            return to_array(positions, m.get().point_count(), 3);
          },
          py::arg("take"),
          "A UV model's (a mesh rig's) feature-vertex positions for each row of an ARKit take: (rows, N, 3), the\n"
          "neutral's plus each row's weight of every ARKit shape times the offset of the prototype named after it\n"
          "(jawOpen, JawOpen, jawOpen_L, ...); prototypes named otherwise take no part, head angles do not apply.\n"
          "ValueError for a photo model or one with no ARKit-named prototype (the message lists its names).")
      .def("weights", &PyModel::weights, py::arg("points"),
           "Region blend weights for `points`: float64 (regions, prototypes), each row on the simplex.")
      .def("regions", &PyModel::regions, "Region label of every pixel, int32 (H, W); -1 outside the face.");
  bind_model_properties(model);
}

}  // namespace facesynth::python
