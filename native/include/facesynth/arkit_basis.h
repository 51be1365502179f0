// ARKit's 52 blend shapes as motions of dlib's 68 feature points, in 3-D: the table scripts/derive_arkit_basis.py
// makes from ICT-FaceKit (native/data/arkit_basis.json, MIT; built into the library, so no file is looked for).
//
// Axes are ARKit's face axes: x towards the face's own left, y up, z out of the face; units ICT's centimetres.
// A face with weights w (52, each in [0, 1]) has the points
//   X(w) = N + Σ_k w_k D_k                                   (N: the neutral, D_k: shape k's offsets, 68 by 3)
// The shapes are in Live Link Face's column order, named as ARKit names them (camelCase: `eyeBlinkLeft`);
// browInnerUp and cheekPuff are the sums of ICT's left and right halves; tongueOut's offsets are zero (the 68
// points do not see the tongue).
#pragma once

#include <facesynth/face_layout.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace facesynth {

constexpr int kArkitShapeCount = 52;

using ArkitWeights = Eigen::Matrix<double, kArkitShapeCount, 1>;
using FacePoints3d = Eigen::Matrix<double, 68, 3>;

struct ArkitBasis {
  FacePoints3d neutral;                // N, 68 by 3, cm
  std::vector<std::string> names;      // 52, camelCase, Live Link Face's order
  std::vector<FacePoints3d> offsets;   // D_k, 52 of 68 by 3, cm

  // X(w) above. `weights`: 52 (not clamped: the caller's range).
  FacePoints3d shape(const ArkitWeights& weights) const;
};

// The built-in table, parsed once (thread-safe).
const ArkitBasis& arkit_basis();

// The face group of shape k (face_layout.h): jaw*, brow*, eye*; mouth*, cheek*, nose* and tongueOut the mouth's.
FaceGroup arkit_shape_group(int shape);

// The index of an ARKit shape name, matched without case and with `_L` / `_R` read as `Left` / `Right`
// (`EyeBlinkLeft`, `eyeBlinkLeft`, `eyeblink_l`); -1 when no shape has that name.
int arkit_shape_index(const std::string& name);

}  // namespace facesynth
