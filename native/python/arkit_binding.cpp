// ARKit takes: the basis, video track -> take, the Live Link Face CSV, take -> rig track.
#include <facesynth/arkit_performance.h>
#include <facesynth/arkit_take.h>
#include <facesynth/errors.h>

#include <optional>

#include "bindings.h"
#include "arkit_binding.h"
#include "option_tables_binding.h"
#include "performance_binding.h"

namespace facesynth::python {

py::dict take_to_dict(const ArkitTake& take) {
  const auto rows = static_cast<Eigen::Index>(take.rows.size());
  Eigen::MatrixXd time(rows, 1), weights(rows, kArkitShapeCount), head(rows, 3), eyes(rows, 6);
  for (Eigen::Index r = 0; r < rows; ++r) {
    time(r, 0) = take.rows[r].time;
    weights.row(r) = take.rows[r].weights.transpose();
    head.row(r) = take.rows[r].head.transpose();
    eyes.row(r) = take.rows[r].eyes.transpose();
  }
  py::dict result;
  result["timecode_rate"] = take.timecode_rate;
  result["has_head"] = take.has_head;
  result["shapes"] = arkit_basis().names;
  result["time"] = to_array(time).attr("reshape")(rows);
  result["weights"] = to_array(weights);
  result["head"] = to_array(head);
  result["eyes"] = to_array(eyes);
  return result;
}

namespace {

Eigen::MatrixXd columns_of(const py::dict& take, const char* key, int columns) {
  if (!take.contains(key)) throw InvalidArgument(std::string("take has no \"") + key + "\"");
  DoubleArray array = take[key].cast<DoubleArray>();
  if (columns == 1) array = array.attr("reshape")(-1, 1).cast<DoubleArray>();
  return matrix_from(array, columns, (std::string("take[\"") + key + "\"]").c_str());
}

}  // namespace

ArkitTake take_from_dict(const py::dict& take) {
  const Eigen::MatrixXd time = columns_of(take, "time", 1), weights = columns_of(take, "weights", kArkitShapeCount);
  const Eigen::MatrixXd head = take.contains("head") ? columns_of(take, "head", 3) : Eigen::MatrixXd::Zero(time.rows(), 3);
  const Eigen::MatrixXd eyes = take.contains("eyes") ? columns_of(take, "eyes", 6) : Eigen::MatrixXd::Zero(time.rows(), 6);
  if (weights.rows() != time.rows() || head.rows() != time.rows() || eyes.rows() != time.rows())
    throw InvalidArgument("take's time, weights, head and eyes must have one row per frame");
  ArkitTake result;
  result.timecode_rate = take.contains("timecode_rate") ? take["timecode_rate"].cast<int>() : 30;
  result.has_head = take.contains("head");
  for (Eigen::Index r = 0; r < time.rows(); ++r) {
    ArkitTakeRow row;
    row.time = time(r, 0);
    row.weights = weights.row(r).transpose();
    row.head = head.row(r).transpose();
    row.eyes = eyes.row(r).transpose();
    result.rows.push_back(row);
  }
  return result;
}

void bind_arkit(py::module_& m) {
  m.def(
      "arkit_basis",
      [] {
        const ArkitBasis& basis = arkit_basis();
        py::dict result;
        result["names"] = basis.names;
        result["neutral"] = to_array(basis.neutral);
        result["offsets"] = to_array(basis.offsets, kDlibPointCount, 3);
        return result;
      },
      "ARKit's 52 shapes as motions of dlib's 68 points, from ICT-FaceKit: {names (camelCase, Live Link Face's\n"
      "order), neutral (68, 3), offsets (52, 68, 3)}, centimetres, x the face's own left, y up, z out of it.");
  m.def("arkit_shape_index", &arkit_shape_index, py::arg("name"),
        "The index (Live Link Face's order) of an ARKit shape name, matched without case and with _L / _R read as\n"
        "Left / Right (EyeBlinkLeft, eyeBlinkLeft, eyeBlink_L); -1 when no shape has that name.");
  static const std::string arkit_take_doc =
      "A tracked performance as ARKit weights (facesynth arkit): per frame the head's 3-D pose and the 52\n"
      "weights in [0, 1] fitted jointly to the points, from the actor's neutral frame (default: the median\n"
      "shape's). A lost frame repeats the last tracked one. fps: rows a second, interpolated (default: the\n"
      "track's). Returns a take: {timecode_rate, has_head, shapes (52 names), time (N,) s, weights (N, 52),\n"
      "head (N, 3) yaw, pitch, roll in radians, eyes (N, 6)}.\n"
      "Keyword options (arkit_solve_options(); native/include/facesynth/arkit_solver.h):\n" +
      option_doc_lines(arkit_solve_option_fields());
  m.def(
      "arkit_take",
      [](const py::dict& track, std::optional<int> actor_neutral_frame, std::optional<double> fps, py::object progress,
         const py::kwargs& keywords) {
        const FaceTrack actor = track_from_dict(track);
        ArkitSolveOptions options;
        apply_keywords(arkit_solve_option_fields(), keywords, options);
        options.actor_neutral_frame = actor_neutral_frame;
        const ProgressCallback callback = progress_from(progress);
        ArkitTake take;
        {
          py::gil_scoped_release release;
          take = arkit_take_of_track(actor, options, callback);
          if (fps) take = resample_arkit_take(take, *fps);
        }
        return take_to_dict(take);
      },
      py::arg("track"), py::kw_only(), py::arg("actor_neutral_frame") = py::none(), py::arg("fps") = py::none(),
      py::arg("progress") = py::none(), arkit_take_doc.c_str());
  m.def(
      "read_arkit_take",
      [](const std::filesystem::path& path, std::optional<int> timecode_rate) {
        ArkitTake take;
        {
          py::gil_scoped_release release;
          take = read_arkit_take(path, timecode_rate);
        }
        return take_to_dict(take);
      },
      py::arg("path"), py::kw_only(), py::arg("timecode_rate") = py::none(),
      "Reads a Live Link Face CSV take (columns in any order, names without case; missing shapes 0) as\n"
      "arkit_take() returns it. timecode_rate: the FF field's frames a second (default: inferred). OSError\n"
      "naming the file, row and column.");
  m.def(
      "write_arkit_take",
      [](const std::filesystem::path& path, const py::dict& take) {
        const ArkitTake converted = take_from_dict(take);
        py::gil_scoped_release release;
        write_arkit_take(path, converted);
      },
      py::arg("path"), py::arg("take"), "Writes a take in Live Link Face's CSV layout, atomically.");
  m.def(
      "scale_arkit_take",
      [](const py::dict& take, const py::object& gains) {
        return take_to_dict(scale_arkit_take(take_from_dict(take), gains_from(gains)));
      },
      py::arg("take"), py::arg("gains"),
      "The take's weights times their face group's gain ({'jaw', 'brows', 'eyes', 'mouth'}), clamped to [0, 1].");
  m.def(
      "resample_arkit_take",
      [](const py::dict& take, double fps) { return take_to_dict(resample_arkit_take(take_from_dict(take), fps)); },
      py::arg("take"), py::arg("fps"),
      "The take at `fps` rows a second from its first row to its last, interpolated linearly in time.");
  static const std::string retarget_take_doc = retarget_docstring(
      "A take carried onto a rig as retarget() carries a track (facesynth retarget TAKE.csv): the basis's points\n"
      "of each row, turned by its head angles unless head_motion=False, onto the rig's neutral_points (68, 2)\n"
      "in an image of `size`. actor_neutral_frame: the row whose face is the actor's rest (default: weights 0);\n"
      "gains as retarget() takes them. Returns a track in the rig's image, a frame per row.\n");
  m.def(
      "retarget_take",
      [](const py::dict& take, const DoubleArray& neutral_points, std::pair<int, int> size,
         std::optional<int> actor_neutral_frame, const py::object& gains, const std::string& name,
         const py::kwargs& keywords) {
        const ArkitTake converted = take_from_dict(take);
        const RetargetOptions options = retarget_options(actor_neutral_frame, gains, keywords);
        const Points neutral = points_from(neutral_points, "neutral_points");
        FaceTrack rig;
        {
          py::gil_scoped_release release;
          rig = retarget_arkit_take(converted, neutral, cv::Size(size.first, size.second), options, name);
        }
        return track_to_dict(rig);
      },
      py::arg("take"), py::arg("neutral_points"), py::arg("size"), py::kw_only(),
      py::arg("actor_neutral_frame") = py::none(), py::arg("gains") = py::none(), py::arg("name") = "take.csv",
      retarget_take_doc.c_str());
}

}  // namespace facesynth::python
