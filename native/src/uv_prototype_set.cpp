#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/uv_prototype_set.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <nlohmann/json.hpp>
#include <set>

namespace facesynth {
namespace fs = std::filesystem;
namespace {

constexpr std::uintmax_t kMaxJsonBytes = 64u << 20;
const char* const kCoverageFile = "coverage.png";

fs::path json_path(const fs::path& folder) { return folder / "prototypes.json"; }

nlohmann::json read_json(const fs::path& path) {
  try {
    return nlohmann::json::parse(read_file(path, kMaxJsonBytes));
  } catch (const nlohmann::json::exception& failure) {
    throw FileError(path, std::string("not valid JSON: ") + failure.what());
  }
}

// An N by D matrix from a JSON array of N arrays of D numbers; `key` names the array in messages.
Eigen::MatrixXd matrix_from(const nlohmann::json& rows, int D, const fs::path& source, const std::string& key) {
  const std::string row_shape =
      "[" + std::string(D == 2 ? "u, v" : D == 3 ? "x, y, z" : "u_a0, v_a0, u_a1, v_a1, u_b0, v_b0, u_b1, v_b1") + "]";
  if (!rows.is_array()) throw FileError(source, key + " must be an array of " + row_shape);
  Eigen::MatrixXd out(Eigen::Index(rows.size()), D);
  for (size_t i = 0; i < rows.size(); ++i) {
    const nlohmann::json& row = rows[i];
    bool numbers = row.is_array() && int(row.size()) == D;
    for (int d = 0; numbers && d < D; ++d) numbers = row[size_t(d)].is_number();
    if (!numbers) throw FileError(source, key + "[" + std::to_string(i) + "] must be " + row_shape + " (" +
                                              std::to_string(D) + " numbers)");
    for (int d = 0; d < D; ++d) out(Eigen::Index(i), d) = row[size_t(d)].get<double>();
  }
  return out;
}

nlohmann::json json_from(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index d = 0; d < m.cols(); ++d) row.push_back(m(i, d));
    rows.push_back(row);
  }
  return rows;
}

// A prototype name becomes a file stem: nothing that leaves the folder or hides the file.
void check_name(const std::string& name, const std::string& where) {
  if (name.empty() || name.front() == '.' || name.find_first_of("/\\") != std::string::npos || name == "coverage")
    throw InvalidArgument(where + ": prototype name \"" + name + "\" cannot be a file name (empty, starts with '.', "
                          "holds a slash, or is the reserved \"coverage\")");
}

}  // namespace

bool is_uv_prototype_set(const fs::path& folder) {
  std::error_code error;
  if (!fs::is_regular_file(json_path(folder), error)) return false;
  const nlohmann::json json = read_json(json_path(folder));
  return json.is_object() && json.value("kind", std::string()) == "uv_map";
}

void validate_uv_prototype_set(const UvPrototypeSet& set, const std::string& where) {
  const size_t m = set.maps.size();
  if (m < size_t(kMinUvPrototypes))
    throw InvalidArgument(where + ": needs at least " + std::to_string(kMinUvPrototypes) +
                          " prototypes (the neutral and 2 expressions: motion correlation needs two motions), got " +
                          std::to_string(m));
  if (set.names.size() != m || set.positions.size() != m)
    throw InvalidArgument(where + ": " + std::to_string(m) + " maps but " + std::to_string(set.names.size()) +
                          " names and " + std::to_string(set.positions.size()) + " position sets");
  if (set.neutral_index >= m) throw InvalidArgument(where + ": the neutral index is out of range");
  std::set<std::string> unique;
  for (const std::string& name : set.names) {
    check_name(name, where);
    if (!unique.insert(name).second) throw InvalidArgument(where + ": prototype \"" + name + "\" appears twice");
  }
  const cv::Mat& first = set.maps.front();
  if (first.empty() || (first.type() != CV_32FC1 && first.type() != CV_32FC3))
    throw InvalidArgument(where + ": maps must be float with 1 or 3 channels (" + set.names.front() + ")");
  for (size_t i = 0; i < m; ++i) {
    const cv::Mat& map = set.maps[i];
    if (map.size() != first.size() || map.type() != first.type())
      throw InvalidArgument(where + ": map \"" + set.names[i] + "\" is " + std::to_string(map.cols) + " by " +
                            std::to_string(map.rows) + " with " + std::to_string(map.channels()) + " channels, \"" +
                            set.names.front() + "\" " + std::to_string(first.cols) + " by " + std::to_string(first.rows) +
                            " with " + std::to_string(first.channels()));
    if (!cv::checkRange(map)) throw InvalidArgument(where + ": map \"" + set.names[i] + "\" holds non-finite values");
  }
  if (set.coverage.type() != CV_8UC1 || set.coverage.size() != first.size())
    throw InvalidArgument(where + ": the coverage mask must be 8-bit, one channel, of the maps' size");
  if (cv::countNonZero(set.coverage) == 0) throw InvalidArgument(where + ": the coverage mask covers no texel");
  const Eigen::Index N = set.feature_uv.rows();
  if (set.feature_uv.cols() != 2 || N < kMinUvFeaturePoints)
    throw InvalidArgument(where + ": needs at least " + std::to_string(kMinUvFeaturePoints) +
                          " feature points with a UV each, got " + std::to_string(N));
  if (!set.feature_uv.allFinite() || set.feature_uv.minCoeff() < 0 || set.feature_uv.maxCoeff() > 1)
    throw InvalidArgument(where + ": feature UVs must lie in [0, 1]");
  for (size_t i = 0; i < m; ++i)
    if (set.positions[i].rows() != N || set.positions[i].cols() != 3 || !set.positions[i].allFinite())
      throw InvalidArgument(where + ": prototype \"" + set.names[i] + "\" needs " + std::to_string(N) +
                            " finite feature positions [x, y, z], got " + std::to_string(set.positions[i].rows()) +
                            " by " + std::to_string(set.positions[i].cols()));
  if (!set.feature_vertices.empty() && Eigen::Index(set.feature_vertices.size()) != N)
    throw InvalidArgument(where + ": " + std::to_string(set.feature_vertices.size()) + " feature vertices for " +
                          std::to_string(N) + " feature points");
  if (set.seams.size() > 0 &&
      (set.seams.cols() != 8 || !set.seams.allFinite() || set.seams.minCoeff() < 0 || set.seams.maxCoeff() > 1))
    throw InvalidArgument(where + ": seams must be S by 8 UVs in [0, 1] (two segments per seam edge), got " +
                          std::to_string(set.seams.rows()) + " by " + std::to_string(set.seams.cols()));
  if (!set.point_names.empty() && Eigen::Index(set.point_names.size()) != N)
    throw InvalidArgument(where + ": " + std::to_string(set.point_names.size()) + " point names for " +
                          std::to_string(N) + " feature points");
}

Eigen::MatrixXd read_feature_positions(const fs::path& path) {
  return matrix_from(read_json(path), 3, path, "the feature positions");
}

UvPrototypeSet load_uv_prototype_set(const fs::path& folder) {
  const fs::path source = json_path(folder);
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw FileError(folder, "no such folder");
  if (!fs::is_regular_file(source, error)) throw FileError(source, "missing: a UV prototype set needs prototypes.json");
  const nlohmann::json json = read_json(source);
  if (!json.is_object() || json.value("kind", std::string()) != "uv_map")
    throw FileError(source, "\"kind\" must be \"uv_map\" for a UV prototype set");
  for (const char* key : {"neutral", "feature_uv", "positions"})
    if (!json.contains(key)) throw FileError(source, std::string("missing \"") + key + "\"");
  if (!json["positions"].is_object() || json["positions"].empty())
    throw FileError(source, "\"positions\" must map each prototype's name to its N [x, y, z]");
  if (!json["neutral"].is_string()) throw FileError(source, "\"neutral\" must be a prototype's name");

  UvPrototypeSet set;
  set.folder = folder;
  set.feature_uv = matrix_from(json["feature_uv"], 2, source, "\"feature_uv\"");
  for (const auto& [name, rows] : json["positions"].items()) {  // nlohmann's objects iterate sorted
    check_name(name, source.string());
    set.names.push_back(name);
    set.positions.push_back(matrix_from(rows, 3, source, "\"positions." + name + "\""));
  }
  const std::string neutral = json["neutral"].get<std::string>();
  const auto found = std::find(set.names.begin(), set.names.end(), neutral);
  if (found == set.names.end()) throw FileError(source, "the neutral \"" + neutral + "\" has no \"positions\" entry");
  set.neutral_index = size_t(found - set.names.begin());
  try {
    if (json.contains("feature_vertices")) set.feature_vertices = json["feature_vertices"].get<std::vector<int>>();
    if (json.contains("point_names")) set.point_names = json["point_names"].get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    throw FileError(source, "\"feature_vertices\" must be integers and \"point_names\" strings");
  }
  if (json.contains("seams")) set.seams = matrix_from(json["seams"], 8, source, "\"seams\"");
  for (const std::string& name : set.names) {
    const ImageFile file = read_image(folder / (name + ".exr"));
    if (file.source_depth != CV_32F) throw FileError(folder / (name + ".exr"), "a UV map must be a float image");
    set.maps.push_back(file.pixels);
  }
  const ImageFile coverage = read_image(folder / kCoverageFile);
  if (coverage.pixels.channels() != 1) throw FileError(folder / kCoverageFile, "the coverage mask must be one channel");
  cv::compare(coverage.pixels, 0.0, set.coverage, cv::CMP_GT);
  validate_uv_prototype_set(set, source.string());
  return set;
}

void save_uv_prototype_set(const UvPrototypeSet& set, const fs::path& folder) {
  validate_uv_prototype_set(set, folder.string());
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw FileError(folder, "cannot create the folder: " + error.message());
  for (size_t i = 0; i < set.maps.size(); ++i) write_image(folder / (set.names[i] + ".exr"), set.maps[i], CV_32F);
  cv::Mat coverage;
  set.coverage.convertTo(coverage, CV_32F, 1.0 / 255);
  cv::threshold(coverage, coverage, 0, 1, cv::THRESH_BINARY);
  write_image(folder / kCoverageFile, coverage);
  nlohmann::json json = {{"kind", "uv_map"}, {"neutral", set.names[set.neutral_index]},
                         {"feature_uv", json_from(set.feature_uv)}};
  nlohmann::json positions = nlohmann::json::object();
  for (size_t i = 0; i < set.names.size(); ++i) positions[set.names[i]] = json_from(set.positions[i]);
  json["positions"] = positions;
  if (!set.feature_vertices.empty()) json["feature_vertices"] = set.feature_vertices;
  if (!set.point_names.empty()) json["point_names"] = set.point_names;
  if (set.seams.size() > 0) json["seams"] = json_from(set.seams);
  write_file_atomically(json_path(folder), json.dump(1) + "\n");
}

}  // namespace facesynth
