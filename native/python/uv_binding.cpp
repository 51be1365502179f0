#include <facesynth/uv_maps.h>
#include <facesynth/uv_prototype_set.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "bindings.h"

namespace facesynth::python {
namespace {

// write_uv_prototype_set: the arrays as a UvPrototypeSet, saved.
void write_set(const std::filesystem::path& folder, const std::vector<std::string>& names,
               const std::vector<FloatArray>& maps,
               const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& coverage,
               const DoubleArray& feature_uv, const std::vector<DoubleArray>& positions, const std::string& neutral,
               const std::vector<int>& feature_vertices, const std::vector<std::string>& point_names,
               const py::object& seams) {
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
}

}  // namespace

void bind_uv_maps(py::module_& m) {
  m.def("write_uv_prototype_set", &write_set, py::arg("folder"), py::arg("names"), py::arg("maps"), py::arg("coverage"),
        py::arg("feature_uv"), py::arg("positions"), py::arg("neutral"), py::kw_only(),
        py::arg("feature_vertices") = std::vector<int>{}, py::arg("point_names") = std::vector<std::string>{},
        py::arg("seams") = py::none(),
        "Writes a UV prototype set (uv_prototype_set.h) that Model.analyze and the CLI's analyze read: maps float32\n"
        "(H, W) or (H, W, 3) in the mesh's UV space (top row first), coverage uint8 (H, W), feature_uv (N, 2) in\n"
        "[0, 1], positions (N, 3) per prototype. ValueError naming the problem for an inconsistent set.");
  m.def(
      "rasterize_uv",
      [](const DoubleArray& corner_uvs, const DoubleArray& corner_values, int width, int height) {
        const auto uv_info = corner_uvs.request(), value_info = corner_values.request();
        if (uv_info.ndim != 2 || uv_info.shape[1] != 2) throw InvalidArgument("corner_uvs must have shape (3F, 2)");
        if (value_info.ndim != 2 || value_info.shape[0] != uv_info.shape[0])
          throw InvalidArgument("corner_values must have shape (3F, C), one row per corner of corner_uvs");
        const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> uvs(corner_uvs.data(),
                                                                                              uv_info.shape[0], 2);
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
      },
      py::arg("corner_uvs"), py::arg("corner_values"), py::arg("width"), py::arg("height"),
      "Rasterises triangles' per-corner values into a mesh's UV space (uv_maps.h): corner_uvs (3F, 2), UV (0, 0)\n"
      "bottom-left; corner_values (3F, C), 1 <= C <= 4. Returns (map float32 (H, W, C) top row first,\n"
      "coverage uint8 (H, W) 255 where a triangle lies, overlaps: [(s, t)] triangle pairs sharing texels).");
  m.def(
      "uv_seams",
      [](const DoubleArray& corner_uvs,
         const py::array_t<int, py::array::c_style | py::array::forcecast>& corner_vertices) {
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
      },
      py::arg("corner_uvs"), py::arg("corner_vertices"),
      "A mesh's UV seams (uv_maps.h): corner_uvs (3F, 2) and corner_vertices (3F,) the mesh vertex of each\n"
      "corner. Returns (S, 8) float64: per edge whose two triangles' UVs differ, [u_a0, v_a0, u_a1, v_a1, u_b0,\n"
      "v_b0, u_b1, v_b1] (its UV segment in each, a0 and b0 the same vertex): write_uv_prototype_set's seams.");
  m.def(
      "push_pull_fill",
      [](const FloatArray& map, const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& coverage) {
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
      },
      py::arg("map"), py::arg("coverage"),
      "The texels where coverage is 0 filled by push-pull (uv_maps.h); covered texels unchanged. Returns a copy.");
}

}  // namespace facesynth::python
