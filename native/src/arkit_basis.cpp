#include <facesynth/arkit_basis.h>
#include <facesynth/face_layout.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <stdexcept>

#include "lower_case.h"

extern const char kArkitBasisJson[];  // arkit_basis_data.cpp, generated from native/data/arkit_basis.json

namespace facesynth {
namespace {

FacePoints3d points_of(const nlohmann::ordered_json& rows) {
  if (!rows.is_array() || rows.size() != kDlibPointCount) throw std::logic_error("arkit_basis.json: not 68 points");
  FacePoints3d points;
  for (int i = 0; i < kDlibPointCount; ++i)
    for (int axis = 0; axis < 3; ++axis) points(i, axis) = rows.at(i).at(axis).get<double>();
  return points;
}

ArkitBasis parse_basis() {
  const nlohmann::ordered_json table = nlohmann::ordered_json::parse(kArkitBasisJson);  // keeps the shapes' order
  ArkitBasis basis;
  basis.neutral = points_of(table.at("neutral"));
  for (const auto& [name, shape] : table.at("shapes").items()) {
    basis.names.push_back(name);
    basis.offsets.push_back(points_of(shape.at("offsets")));
  }
  if (basis.names.size() != kArkitShapeCount) throw std::logic_error("arkit_basis.json: not 52 shapes");
  return basis;
}

// Lower case, `_l` / `_r` at the end read as `left` / `right`.
std::string canonical_name(const std::string& written) {
  std::string name = detail::lower_case(written);
  const auto ends_with = [&](const char* end) {
    const std::string tail(end);
    return name.size() > tail.size() && name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (ends_with("_l")) name = name.substr(0, name.size() - 2) + "left";
  if (ends_with("_r")) name = name.substr(0, name.size() - 2) + "right";
  return name;
}

}  // namespace

FacePoints3d ArkitBasis::shape(const ArkitWeights& weights) const {
  FacePoints3d points = neutral;
  for (int k = 0; k < kArkitShapeCount; ++k)
    if (weights[k] != 0.0) points += weights[k] * offsets[k];
  return points;
}

const ArkitBasis& arkit_basis() {
  static const ArkitBasis basis = parse_basis();
  return basis;
}

FaceGroup arkit_shape_group(int shape) {
  const std::string& name = arkit_basis().names.at(static_cast<std::size_t>(shape));
  const auto starts = [&](const char* prefix) { return name.rfind(prefix, 0) == 0; };
  if (starts("jaw")) return FaceGroup::jaw;
  if (starts("brow")) return FaceGroup::brows;
  if (starts("eye")) return FaceGroup::eyes;
  return FaceGroup::mouth;  // mouth*, cheek*, nose*, tongueOut
}

int arkit_shape_index(const std::string& name) {
  static const std::vector<std::string> canonical = [] {  // the panel asks for every shape key on each redraw
    std::vector<std::string> names;
    for (const std::string& basis_name : arkit_basis().names) names.push_back(canonical_name(basis_name));
    return names;
  }();
  const auto found = std::find(canonical.begin(), canonical.end(), canonical_name(name));
  return found == canonical.end() ? -1 : static_cast<int>(found - canonical.begin());
}

}  // namespace facesynth
