// A procedural face-like surface for the UV path's tests: a unit square of skin laid out in two UV islands
// (so it has a seam), expressions that raise bulges carrying fine ripples whose amplitude follows the
// bulge and whose phase differs from expression to expression (wrinkles that do not line up, as in real
// scans), and feature points on a grid over the surface.
#pragma once

#include <facesynth/uv_prototype_set.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace facesynth::testing {

constexpr double kBulgeRadius = 0.12, kRippleCycles = 40, kRippleDepth = 0.12, kScale = 0.05;

struct Bulge {
  double centre_s, centre_t, height, ripple_phase;
  double ripple_depth = kRippleDepth;  // of the bulge's height
};
struct Expression {
  std::string name;
  std::vector<Bulge> bulges;
};

// Surface coordinates (s, t) in [0, 1]²: the left half s < 0.5 is the UV island u in [0.02, 0.47], the right
// half the island u in [0.53, 0.98], both with v = t; the strip between is the gutter. The seam is s = 0.5,
// at u = 0.47 on one island and u = 0.53 on the other.
constexpr double kIslandWidth = 0.45;
inline double island_u(double s) { return s < 0.5 ? 0.02 + s / 0.5 * kIslandWidth : 0.53 + (s - 0.5) / 0.5 * kIslandWidth; }
inline bool surface_s(double u, double& s) {
  if (u >= 0.02 && u < 0.47) return s = (u - 0.02) / kIslandWidth * 0.5, true;
  if (u >= 0.53 && u < 0.98) return s = 0.5 + (u - 0.53) / kIslandWidth * 0.5, true;
  return false;
}

// The offset (x, y, z) of the surface point (s, t) under an expression: each bulge raises z by a Gaussian
// of its height with ripples across s (40 cycles over the surface: about 6 texels at 256) scaled by the
// bulge, and pushes the skin outwards a little in x and y.
inline cv::Vec3d surface_offset(const Expression& e, double s, double t) {
  cv::Vec3d offset(0, 0, 0);
  for (const Bulge& b : e.bulges) {
    const double ds = s - b.centre_s, dt = t - b.centre_t;
    const double bump = b.height * std::exp(-(ds * ds + dt * dt) / (2 * kBulgeRadius * kBulgeRadius));
    const double ripple = b.ripple_depth * bump * std::sin(2 * M_PI * kRippleCycles * (s + 0.3 * t) + b.ripple_phase);
    offset += kScale * cv::Vec3d(0.3 * bump * ds, 0.3 * bump * dt, bump + ripple);
  }
  return offset;
}

// The expression's map at `size` texels (H by W CV_32FC3, 0 in the gutter) and the coverage.
inline cv::Mat expression_map(const Expression& e, int size, cv::Mat* coverage = nullptr) {
  cv::Mat map(size, size, CV_32FC3, cv::Scalar::all(0));
  if (coverage) *coverage = cv::Mat::zeros(size, size, CV_8U);
  for (int i = 0; i < size; ++i)
    for (int j = 0; j < size; ++j) {
      double s;
      if (!surface_s((j + 0.5) / size, s)) continue;
      map.at<cv::Vec3f>(i, j) = surface_offset(e, s, 1 - (i + 0.5) / size);
      if (coverage) coverage->at<unsigned char>(i, j) = 255;
    }
  return map;
}

// Feature points: a 6 by 5 grid over the surface (none on the seam).
inline std::vector<cv::Point2d> feature_surface_points() {
  std::vector<cv::Point2d> points;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 5; ++b) points.emplace_back(0.08 + 0.168 * a + (a >= 3 ? 0.01 : -0.01), 0.1 + 0.2 * b);
  return points;
}

// The feature vertices' positions under an expression: (s, t, 0) plus the offset, N by 3.
inline Eigen::MatrixXd feature_positions(const Expression& e) {
  const std::vector<cv::Point2d> points = feature_surface_points();
  Eigen::MatrixXd positions(Eigen::Index(points.size()), 3);
  for (size_t k = 0; k < points.size(); ++k) {
    const cv::Vec3d o = surface_offset(e, points[k].x, points[k].y);
    positions.row(Eigen::Index(k)) << points[k].x + o[0], points[k].y + o[1], o[2];
  }
  return positions;
}

// The training set: the neutral and two strengths of a bulge on each side, wrinkled out of phase.
inline std::vector<Expression> training_expressions() {
  return {{"neutral", {}},
          {"left_weak", {{0.27, 0.5, 0.6, 0.0}}},
          {"left_strong", {{0.27, 0.5, 1.0, 2.6}}},
          {"right_weak", {{0.73, 0.5, 0.6, 1.3}}},
          {"right_strong", {{0.73, 0.5, 1.0, 4.1}}}};
}
// Held out: both sides at once, in between the strengths, with wrinkles of their own phase.
inline Expression held_out_expression() { return {"both", {{0.27, 0.5, 0.8, 1.0}, {0.73, 0.5, 0.8, 3.3}}}; }

inline UvPrototypeSet procedural_set(const std::vector<Expression>& expressions, int size) {
  UvPrototypeSet set;
  const std::vector<cv::Point2d> points = feature_surface_points();
  set.feature_uv.resize(Eigen::Index(points.size()), 2);
  for (size_t k = 0; k < points.size(); ++k) set.feature_uv.row(Eigen::Index(k)) << island_u(points[k].x), points[k].y;
  for (const Expression& e : expressions) {
    set.names.push_back(e.name);
    set.maps.push_back(expression_map(e, size, &set.coverage));
    set.positions.push_back(feature_positions(e));
  }
  set.neutral_index = 0;
  set.seams.resize(1, 8);  // s = 0.5: the left island's right border and the right island's left border
  set.seams << 0.47, 0.0, 0.47, 1.0, 0.53, 0.0, 0.53, 1.0;
  return set;
}

}  // namespace facesynth::testing
