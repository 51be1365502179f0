#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/neutral_choice.h>
#include <facesynth/prototype_set.h>

#include <Eigen/Dense>
#include <algorithm>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

namespace facesynth {
namespace fs = std::filesystem;
namespace {

const std::set<std::string> kImageExtensions = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr"};

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return text;
}

int point_index(const nlohmann::json& value, int point_count, const fs::path& source, const std::string& key) {
  if (!value.is_number_integer() || value.get<long long>() < 0 || value.get<long long>() >= point_count)
    throw FileError(source, "'" + key + "': point indices must be whole numbers in [0, " +
                                std::to_string(point_count) + ")");
  return value.get<int>();
}

void validate_points(const Prototype& prototype, const fs::path& points_source) {
  const Points& p = prototype.points;
  const std::string where = points_source.string();
  check_finite(p, where);
  check_near_frame(p, prototype.image.cols, prototype.image.rows, where);
  // Coincident points are legitimate (dlib puts a closed mouth's inner lips on the same pixel of a small
  // image); the warp merges them. Only a set without area is refused.
  if (p.rows() < 3) throw InvalidArgument(where + ": needs at least 3 points, has " + std::to_string(p.rows()));
  Eigen::MatrixXd centred = p.rowwise() - p.colwise().mean();
  const auto singular = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  if (!(singular(0) > 0)) throw InvalidArgument(where + ": all points are at the same position");
  if (singular(1) < 1e-6 * singular(0)) throw InvalidArgument(where + ": all points are collinear");
}

}  // namespace

PrototypeSetMetadata parse_prototype_metadata(const std::string& text, int point_count, const fs::path& source) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& failure) {
    throw FileError(source, std::string("not valid JSON: ") + failure.what());
  }
  if (!json.is_object()) throw FileError(source, "expected a JSON object at the top level");
  static const std::set<std::string> known = {"neutral", "point_names", "symmetric_pairs", "feature_lines"};
  for (const auto& item : json.items())
    if (!known.count(item.key()))
      throw FileError(source, "unknown key '" + item.key() +
                                  "' (known: neutral, point_names, symmetric_pairs, feature_lines)");
  PrototypeSetMetadata metadata;
  if (json.contains("neutral")) {
    if (!json["neutral"].is_string()) throw FileError(source, "'neutral' must be a file stem (a string)");
    metadata.neutral = json["neutral"].get<std::string>();
  }
  if (json.contains("point_names")) {
    const auto& names = json["point_names"];
    if (!names.is_array() || static_cast<int>(names.size()) != point_count)
      throw FileError(source, "'point_names' must be an array of " + std::to_string(point_count) + " strings");
    for (const auto& name : names) {
      if (!name.is_string()) throw FileError(source, "'point_names' must hold strings");
      metadata.point_names.push_back(name.get<std::string>());
    }
  }
  if (json.contains("symmetric_pairs")) {
    const auto& pairs = json["symmetric_pairs"];
    if (!pairs.is_array()) throw FileError(source, "'symmetric_pairs' must be an array of [i, j] pairs");
    std::set<int> used;
    for (const auto& pair : pairs) {
      if (!pair.is_array() || pair.size() != 2) throw FileError(source, "'symmetric_pairs' entries must be [i, j]");
      const int i = point_index(pair[0], point_count, source, "symmetric_pairs");
      const int j = point_index(pair[1], point_count, source, "symmetric_pairs");
      if (i == j || !used.insert(i).second || !used.insert(j).second)
        throw FileError(source, "'symmetric_pairs': each point may appear in one pair only, paired with another");
      metadata.symmetric_pairs.emplace_back(i, j);
    }
  }
  if (json.contains("feature_lines")) {
    const auto& lines = json["feature_lines"];
    if (!lines.is_array()) throw FileError(source, "'feature_lines' must be an array of index arrays");
    for (const auto& line : lines) {
      if (!line.is_array() || line.size() < 2)
        throw FileError(source, "'feature_lines' entries must be arrays of at least 2 point indices");
      std::vector<int> chain;
      for (const auto& index : line) chain.push_back(point_index(index, point_count, source, "feature_lines"));
      metadata.feature_lines.push_back(std::move(chain));
    }
  }
  return metadata;
}

namespace {

// The set's images, in sorted order: at least 2, each a readable file.
std::vector<fs::path> prototype_images(const fs::path& folder) {
  std::error_code error;
  if (!fs::is_directory(folder, error))
    throw FileError(folder, fs::exists(folder) ? "not a folder" : "no such folder");
  std::vector<fs::path> images;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    if (!kImageExtensions.count(lower(entry.path().extension().string()))) continue;
    // An image name that is not a readable file (a broken link, a folder) is a damaged set, not noise to skip.
    std::error_code kind;
    if (!entry.is_regular_file(kind))
      throw FileError(entry.path(), "not a readable file (a broken link or a folder named like an image)");
    images.push_back(entry.path());
  }
  if (error) throw FileError(folder, "cannot list: " + error.message());
  std::sort(images.begin(), images.end());
  if (images.size() < 2)
    throw InvalidArgument(folder.string() + ": a prototype set needs at least 2 images (a neutral and one "
                          "expression), found " + std::to_string(images.size()));
  return images;
}

}  // namespace

PrototypeSet load_prototype_set(const fs::path& folder, const PrototypeSetOptions& options) {
  const std::vector<fs::path> images = prototype_images(folder);
  PrototypeSet set;
  set.folder = folder;
  std::set<std::string> names;
  std::unique_ptr<LandmarkDetector> detector;
  for (const auto& path : images) {
    Prototype prototype;
    prototype.name = path.stem().string();
    if (!names.insert(prototype.name).second)
      throw InvalidArgument(path.string() + ": another image has the same stem '" + prototype.name + "'");
    prototype.image_path = path;
    ImageFile file = read_image(path);
    prototype.image = std::move(file.pixels);
    prototype.source_depth = file.source_depth;
    fs::path points_path = path;
    points_path.replace_extension(".pts");
    if (fs::exists(points_path)) {
      prototype.points = read_pts(points_path);
    } else if (options.detect_missing_landmarks) {
      if (!detector)
        detector = std::make_unique<LandmarkDetector>(
            options.shape_predictor.empty() ? default_shape_predictor_path() : options.shape_predictor);
      prototype.points = detector->detect(prototype.image, path.string());
      prototype.points_detected = true;
      points_path = path;  // errors about detected points name the image
    } else {
      throw FileError(points_path, "missing: every prototype image needs a .pts file beside it");
    }
    validate_points(prototype, points_path);
    if (!set.prototypes.empty()) {
      const Prototype& first = set.prototypes.front();
      if (prototype.points.rows() != first.points.rows())
        throw InvalidArgument(points_path.string() + ": has " + std::to_string(prototype.points.rows()) +
                              " points, but " + first.name + " has " + std::to_string(first.points.rows()));
      if (prototype.image.channels() != first.image.channels())
        throw InvalidArgument(path.string() + ": has " + std::to_string(prototype.image.channels()) +
                              " channels, but " + first.name + " has " + std::to_string(first.image.channels()) +
                              " (a set is all gray or all RGB)");
      if (prototype.source_depth != first.source_depth)
        throw InvalidArgument(path.string() + ": 8-bit, 16-bit and float images cannot be mixed in one set (" +
                              first.name + " differs)");
    }
    set.prototypes.push_back(std::move(prototype));
  }

  const int n = set.point_count();
  const fs::path metadata_path = folder / "prototypes.json";
  if (fs::exists(metadata_path))
    set.metadata = parse_prototype_metadata(read_file(metadata_path, 16u << 20), n, metadata_path);
  if (n == kDlibPointCount) {
    if (set.metadata.symmetric_pairs.empty()) set.metadata.symmetric_pairs = dlib68_symmetric_pairs();
    if (set.metadata.feature_lines.empty()) set.metadata.feature_lines = dlib68_feature_lines();
  }
  const std::optional<std::string> neutral = options.neutral ? options.neutral : set.metadata.neutral;
  if (neutral) {
    const auto found = std::find_if(set.prototypes.begin(), set.prototypes.end(),
                                    [&](const Prototype& p) { return p.name == *neutral; });
    if (found == set.prototypes.end())
      throw InvalidArgument(folder.string() + ": neutral '" + *neutral + "' is not one of the prototype images");
    set.neutral_index = static_cast<size_t>(found - set.prototypes.begin());
    set.neutral_reason = *neutral + (options.neutral ? ": given (--neutral)" : ": named in prototypes.json");
  } else {
    std::vector<Points> faces;
    std::vector<std::string> names;
    for (const Prototype& prototype : set.prototypes) faces.push_back(prototype.points), names.push_back(prototype.name);
    const NeutralChoice choice = choose_neutral(faces, names);
    set.neutral_index = choice.index;
    set.neutral_reason = choice.reason;
  }
  set.metadata.neutral = set.neutral().name;
  return set;
}

std::vector<HeadTurn> large_head_turns(const PrototypeSet& set, double degrees) {
  std::vector<HeadTurn> turns;
  const double neutral = head_turn_degrees(set.neutral().points);
  for (const Prototype& prototype : set.prototypes) {
    const double turn = head_turn_degrees(prototype.points) - neutral;
    if (std::abs(turn) > degrees) turns.push_back({prototype.name, turn});  // NaN (other layouts): never
  }
  return turns;
}

}  // namespace facesynth
