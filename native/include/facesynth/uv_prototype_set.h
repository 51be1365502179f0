// A UV prototype set: a mesh's expressions as maps in its UV space (the 3D path, uv_analysis.h), where the
// prototypes are in correspondence by construction. On disk:
//
//   folder/
//     prototypes.json   { "kind": "uv_map",
//                         "neutral": "<stem>",                  the neutral prototype
//                         "feature_uv": [[u, v], ...],          N: each feature vertex's UV on the neutral
//                         "positions": {"<stem>": [[x, y, z], ...], ...},   N by 3 per prototype: the feature
//                                                               vertices' positions in the mesh's local frame
//                         "feature_vertices": [i, ...],         optional: their vertex indices (for tools)
//                         "point_names": ["...", ...],          optional: N names
//                         "seams": [[u_a0, v_a0, u_a1, v_a1, u_b0, v_b0, u_b1, v_b1], ...] }
//                                                               optional: the layout's seams (uv_maps.h
//                                                               uv_seams), so synthesis keeps the two sides
//                                                               of each one alike
//     <stem>.exr        one per key of "positions": H by W float, 1 channel (a height) or 3 (an XYZ vector,
//                       e.g. the expression's offset from the neutral in the mesh's local frame)
//     coverage.png      H by W 8-bit: non-zero where a UV triangle covers the texel (uv_maps.h rasterize_uv)
//
// UVs follow uv_maps.h: (0, 0) the map's bottom-left corner, (1, 1) its top-right.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace facesynth {

// Fewest prototypes a UV set may have: the neutral and two expressions (motion correlation, eq. 1, needs two
// motions, and a UV set has no mirror images to add).
constexpr int kMinUvPrototypes = 3;
// Fewest feature vertices: region weights (eq. 10) need a few points per region.
constexpr int kMinUvFeaturePoints = 4;

struct UvPrototypeSet {
  std::filesystem::path folder;          // where it was loaded from (named in errors); may be empty
  std::vector<std::string> names;        // m prototype names (loaded: sorted)
  std::vector<cv::Mat> maps;             // m maps, H by W by C CV_32F, C = 1 or 3, all alike
  std::vector<Eigen::MatrixXd> positions;  // m sets N by 3
  cv::Mat coverage;                      // H by W CV_8U, 255 covered
  Eigen::MatrixXd feature_uv;            // N by 2
  std::vector<int> feature_vertices;     // N or empty
  std::vector<std::string> point_names;  // N or empty
  Eigen::MatrixXd seams;                 // S by 8 (uv_maps.h uv_seams) or empty
  size_t neutral_index = 0;
};

// True when `folder` holds a prototypes.json whose "kind" is "uv_map" (a photo set has no "kind").
bool is_uv_prototype_set(const std::filesystem::path& folder);

// Throws InvalidArgument naming `where` unless the set is consistent: at least kMinUvPrototypes prototypes
// and kMinUvFeaturePoints feature points, maps of one size and channel count (1 or 3) with finite values, a
// coverage mask of that size covering something, N by 3 finite positions per prototype, UVs in [0, 1] (feature
// points and seams), and unique names.
void validate_uv_prototype_set(const UvPrototypeSet& set, const std::string& where);

// Reads a set written by save_uv_prototype_set (or by hand). FileError (missing files, bad JSON) or
// InvalidArgument (validate_uv_prototype_set), each naming the file.
UvPrototypeSet load_uv_prototype_set(const std::filesystem::path& folder);

// A UV model's target: a JSON file holding an array of N [x, y, z], the feature vertices' positions in the
// mesh's local frame, as N by 3. FileError naming the file for bad JSON or an entry that is not 3 numbers.
Eigen::MatrixXd read_feature_positions(const std::filesystem::path& path);

// Validates and writes `set` into `folder` (created if missing): the maps and coverage first, each atomically,
// prototypes.json last, so a set whose JSON is present is complete.
void save_uv_prototype_set(const UvPrototypeSet& set, const std::filesystem::path& folder);

}  // namespace facesynth
