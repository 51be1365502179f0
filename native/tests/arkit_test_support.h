// Synthetic ARKit takes for the tests: the basis's shapes on a face of another identity, the head turning,
// projected as a camera would, with the ground-truth weights.
#pragma once

#include <facesynth/arkit_basis.h>
#include <facesynth/arkit_solver.h>
#include <facesynth/points.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace facesynth {

struct SyntheticTake {
  std::vector<Points> points;          // per frame, 68 by 2 pixels; frame 0 the identity's neutral, head frontal
  std::vector<ArkitWeights> weights;   // the truth
  std::vector<Eigen::Vector3d> angles; // yaw, pitch, roll
};

// Shapes whose offsets move one of the 68 points by `reach` cm or more in the image plane: at 0.3, 40 of the 52
// (not the sideways eye looks, squints, eyeWide, jawForward, cheekSquint, tongueOut: about a pixel at a
// webcam's scale); at 0.5, the 32 the points see best.
inline std::vector<int> observable_shapes(double reach = 0.3) {
  std::vector<int> shapes;
  const ArkitBasis& basis = arkit_basis();
  for (int k = 0; k < kArkitShapeCount; ++k)
    if (basis.offsets[k].leftCols<2>().rowwise().norm().maxCoeff() >= reach) shapes.push_back(k);
  return shapes;
}

// `frames` frames; each after the first has 3-6 observable shapes at weights in [0.2, 1]; the head turns up to
// ±6° yaw, ±4° pitch, ±3° roll; 12 px per cm (a 320-pixel-wide webcam face); `noise_px` Gaussian point noise.
inline SyntheticTake synthetic_take(int frames, unsigned seed, double noise_px = 0.0) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const ArkitBasis& basis = arkit_basis();
  // Another identity: proportions changed and every point moved a few millimetres.
  FacePoints3d identity = basis.neutral;
  identity.col(0) *= 1.06;
  identity.col(1) *= 0.95;
  identity.col(2) *= 1.08;
  for (int i = 0; i < 68; ++i)
    for (int a = 0; a < 3; ++a) identity(i, a) += 0.15 * gauss(random);
  const std::vector<int> shapes = observable_shapes();
  SyntheticTake take;
  for (int f = 0; f < frames; ++f) {
    ArkitWeights weights = ArkitWeights::Zero();
    if (f > 0) {
      const int count = 3 + static_cast<int>(unit(random) * 4);
      for (int n = 0; n < count; ++n)
        weights[shapes[static_cast<std::size_t>(unit(random) * shapes.size()) % shapes.size()]] = 0.2 + 0.8 * unit(random);
    }
    const double phase = 0.05 * f;
    const Eigen::Vector3d angles = f == 0 ? Eigen::Vector3d(Eigen::Vector3d::Zero())
                                          : Eigen::Vector3d(6 * std::sin(phase), 4 * std::sin(0.7 * phase + 1),
                                                            3 * std::sin(1.3 * phase + 2)) * (M_PI / 180) ;
    const Eigen::Matrix3d rotation = head_rotation(angles);
    FacePoints3d face = identity;
    for (int k = 0; k < kArkitShapeCount; ++k) face += weights[k] * basis.offsets[k];
    Points points(68, 2);
    for (int i = 0; i < 68; ++i) {
      const Eigen::Vector3d q = rotation * face.row(i).transpose();
      points(i, 0) = 200 + 12 * q.x() + noise_px * gauss(random);
      points(i, 1) = 150 - 12 * q.y() + noise_px * gauss(random);
    }
    take.points.push_back(points);
    take.weights.push_back(weights);
    take.angles.push_back(angles);
  }
  return take;
}

struct WeightErrors {
  double mean_absolute = 0.0;
  std::vector<double> correlation;  // per shape, over frames (NaN where the truth never varies)
};

inline WeightErrors weight_errors(const std::vector<ArkitWeights>& truth, const std::vector<ArkitWeights>& solved) {
  WeightErrors errors;
  const double n = static_cast<double>(truth.size());
  for (std::size_t f = 0; f < truth.size(); ++f) errors.mean_absolute += (truth[f] - solved[f]).cwiseAbs().mean() / n;
  for (int k = 0; k < kArkitShapeCount; ++k) {
    double mt = 0, ms = 0;
    for (std::size_t f = 0; f < truth.size(); ++f) mt += truth[f][k] / n, ms += solved[f][k] / n;
    double st = 0, ss = 0, cross = 0;
    for (std::size_t f = 0; f < truth.size(); ++f) {
      st += (truth[f][k] - mt) * (truth[f][k] - mt);
      ss += (solved[f][k] - ms) * (solved[f][k] - ms);
      cross += (truth[f][k] - mt) * (solved[f][k] - ms);
    }
    errors.correlation.push_back(st > 0 && ss > 0 ? cross / std::sqrt(st * ss) : st > 0 ? 0.0 : NAN);
  }
  return errors;
}

inline void print_weight_errors(const std::string& what, const WeightErrors& errors) {
  std::printf("%s: mean |error| %.4f; lowest correlations:", what.c_str(), errors.mean_absolute);
  std::vector<int> order;
  for (int k : observable_shapes()) order.push_back(k);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return errors.correlation[a] < errors.correlation[b]; });
  for (std::size_t n = 0; n < order.size() && n < 6; ++n)
    std::printf(" %s %.3f", arkit_basis().names[order[n]].c_str(), errors.correlation[order[n]]);
  std::printf("\n");
}

}  // namespace facesynth
