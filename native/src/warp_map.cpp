#include <facesynth/errors.h>
#include <facesynth/warp_map.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "cpu_features.h"
#include "transitive_groups.h"

namespace facesynth {
namespace {

// The smallest local area ratio (target to source) a warp may have before the fold guard steps in.
constexpr double kFoldJacobian = 0.02;

// Separable Keys cubic convolution (a = -1/2: exact for quadratics, C1) of the node grid, which has `ring`
// extra rings outside the image so the interpolation never clamps; the TPS is smooth, so the interpolation
// error is far below a pixel (tested against direct evaluation).
constexpr int kRing = 2;
void keys_weights(double t, double weights[4]) {
  weights[0] = ((-0.5 * t + 1.0) * t - 0.5) * t;
  weights[1] = (1.5 * t - 2.5) * t * t + 1.0;
  weights[2] = ((-1.5 * t + 2.0) * t + 0.5) * t;
  weights[3] = (0.5 * t - 0.5) * t * t;
}
// Their derivatives by t.
void keys_slopes(double t, double slopes[4]) {
  slopes[0] = (-1.5 * t + 2.0) * t - 0.5;
  slopes[1] = (4.5 * t - 5.0) * t;
  slopes[2] = (-4.5 * t + 4.0) * t + 0.5;
  slopes[3] = (1.5 * t - 1.0) * t;
}
void cubic_taps(int pixel, int step, int& first, double weights[4]) {
  const double u = double(pixel) / step + kRing;
  first = static_cast<int>(std::floor(u)) - 1;
  keys_weights(u - std::floor(u), weights);
}
int node_count(int pixels, int step) { return (pixels - 1) / step + 1 + 2 * kRing; }

// Cells within this many cells of a centre are corrected exactly (see near_centres).
constexpr int kNearCells = 3;

// What a map and its inverse are both made from: the point pairs after merging, the spline after the fold
// guard, and the spline at the grid's nodes (node (i, j) at ((j - kRing) step, (i - kRing) step)).
struct NodeGrid {
  Points target, source;
  std::unique_ptr<ThinPlateSpline> spline;
  cv::Mat nodes;  // rows by columns, CV_64FC2; empty at grid_step 1 (no grid)
};

NodeGrid fit_node_grid(const Points& target_points, const Points& source_points, cv::Size target_size,
                       const WarpOptions& options) {
  if (target_size.width < 1 || target_size.height < 1) throw InvalidArgument("warp: empty target size");
  if (options.grid_step < 1 || options.grid_step > 64)
    throw InvalidArgument("warp: grid_step must be in [1, 64], got " + std::to_string(options.grid_step));
  NodeGrid grid;
  grid.target = target_points, grid.source = source_points;
  grid.spline = std::make_unique<ThinPlateSpline>(grid.target, grid.source, options.regularization);
  const int step = options.grid_step;
  if (step == 1) return grid;  // evaluated exactly at every pixel
  // Nodes every `step` pixels, with two extra rings outside the image so cubic interpolation never clamps.
  const int columns = node_count(target_size.width, step), rows = node_count(target_size.height, step);
  cv::Mat& coarse = grid.nodes;
  coarse.create(rows, columns, CV_64FC2);
  const auto evaluate_nodes = [&] {
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i)
        for (int j = 0; j < columns; ++j) {
          const Eigen::Vector2d s = (*grid.spline)(Eigen::Vector2d(double(j - kRing) * step, double(i - kRing) * step));
          coarse.at<cv::Vec2d>(i, j) = cv::Vec2d(s.x(), s.y());
        }
    });
  };
  evaluate_nodes();
  // Fold guard: points that cross each other (an edited jaw pulled into the eyes, empties dragged past one
  // another) make the interpolating spline fold the image over itself — ghost contours, torn skin. While the
  // map's Jacobian determinant at the nodes falls below kFoldJacobian, the spline is refitted with a
  // regularisation ten times larger (it then approximates the points instead of hitting them). Warps that do
  // not fold are untouched.
  if (options.fold_guard) {
    const auto smallest_jacobian = [&] {
      double smallest = std::numeric_limits<double>::infinity();
      for (int i = kRing; i + 1 < rows - kRing; ++i)
        for (int j = kRing; j + 1 < columns - kRing; ++j) {
          const cv::Vec2d here = coarse.at<cv::Vec2d>(i, j);
          const cv::Vec2d dx = (coarse.at<cv::Vec2d>(i, j + 1) - here) / step;
          const cv::Vec2d dy = (coarse.at<cv::Vec2d>(i + 1, j) - here) / step;
          smallest = std::min(smallest, dx[0] * dy[1] - dx[1] * dy[0]);
        }
      return smallest;
    };
    double lambda = std::max(options.regularization, 1e-6);
    for (int attempt = 0; attempt < 10 && smallest_jacobian() < kFoldJacobian; ++attempt, lambda *= 10) {
      grid.spline = std::make_unique<ThinPlateSpline>(grid.target, grid.source, lambda);
      evaluate_nodes();
    }
  }
  return grid;
}

// One output row from four node rows: out = (w0 r0 + w1 r1) + (w2 r2 + w3 r3), in that order on every
// path. The AVX2 build has no FMA, so it rounds as the portable one does (the frame is bit-identical).
__attribute__((always_inline)) inline void blend_rows_body(const float* const* r, const float* w, int count, float* out) {
  const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
  const float *r0 = r[0], *r1 = r[1], *r2 = r[2], *r3 = r[3];
  for (int x = 0; x < count; ++x) out[x] = ((w0 * r0[x] + w1 * r1[x]) + (w2 * r2[x] + w3 * r3[x]));
}
void blend_rows_portable(const float* const* r, const float* w, int count, float* out) { blend_rows_body(r, w, count, out); }
#if FACESYNTH_X86_SIMD
__attribute__((target("avx2"))) void blend_rows_avx2(const float* const* r, const float* w, int count, float* out) {
  blend_rows_body(r, w, count, out);
}
#endif
using BlendRows = void (*)(const float* const*, const float*, int, float*);
BlendRows blend_rows() { return detail::fastest_build<BlendRows>(blend_rows_portable, FACESYNTH_X86_BUILD(blend_rows_avx2)); }

// The node rows interpolated along x once; rows() takes each pixel row from four of these, in float (the
// map is stored as float anyway: its step at 2048 pixels is 1e-4 pixel) so each pass is one vectorised loop.
cv::Mat rows_along_x(const cv::Mat& nodes, int width, int step) {
  std::vector<int> first_column(static_cast<size_t>(width));
  std::vector<std::array<float, 4>> column_weights(static_cast<size_t>(width));
  for (int x = 0; x < width; ++x) {
    double w[4];
    cubic_taps(x, step, first_column[size_t(x)], w);
    for (int k = 0; k < 4; ++k) column_weights[size_t(x)][size_t(k)] = float(w[k]);
  }
  cv::Mat along_x(nodes.rows, width, CV_32FC2);
  for (int i = 0; i < nodes.rows; ++i) {
    const cv::Vec2d* node = nodes.ptr<cv::Vec2d>(i);
    cv::Vec2f* out = along_x.ptr<cv::Vec2f>(i);
    for (int x = 0; x < width; ++x) {
      const cv::Vec2d* r = node + first_column[size_t(x)];
      const std::array<float, 4>& w = column_weights[size_t(x)];
      out[x] = cv::Vec2f(float(w[0] * r[0][0] + w[1] * r[1][0] + w[2] * r[2][0] + w[3] * r[3][0]),
                         float(w[0] * r[0][1] + w[1] * r[1][1] + w[2] * r[2][1] + w[3] * r[3][1]));
    }
  }
  return along_x;
}

// The kernel's second derivative is singular (logarithmically) at the centres, so near a centre with a
// large weight the interpolation can be off by a pixel. The interpolation is linear and reproduces the
// affine part, so its error is the sum of each centre's own: f(x) - I[f](x) = Σ_i w_i (U_i(x) - I[U_i](x)).
// Away from its centre U_i is analytic and I[U_i] is exact to far below a pixel, so in every cell within
// kNearCells cells of a centre the terms of those near centres are corrected exactly — a cost of a few
// centres per pixel there instead of all of them, and no cell's error depends on a threshold.
// Centres closer than a cell are corrected together or not at all: close pairs (inner lips) carry large
// opposite weights whose interpolation errors cancel only as a pair. `positions`: where the singularities
// lie in the frame the grid covers (the centres for a map, their images for its inverse). Per cell of a
// size.width by size.height frame, row by row: the indices of its near centres.
CellLists near_centres(const Points& positions, cv::Size size, int step) {
  const int cells_x = (size.width + step - 1) / step, cells_y = (size.height + step - 1) / step;
  const size_t cells = size_t(cells_x) * size_t(cells_y);
  const Eigen::Index n = positions.rows();
  const std::vector<Eigen::Index> group = detail::transitive_groups(
      n, [&](Eigen::Index i, Eigen::Index j) { return (positions.row(i) - positions.row(j)).norm() < step; });
  // Each centre's window of cells, as (cell, group) pairs in centre order, bucketed by cell (a counting
  // sort keeps that order within a cell); then per cell each group's members once, groups in that order.
  std::vector<std::pair<int, int>> pairs;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double cx = std::floor(positions(i, 0) / step), cy = std::floor(positions(i, 1) / step);
    if (!(std::abs(cx) < 1e6 && std::abs(cy) < 1e6)) continue;  // far outside the frame: no cell is near
    for (int y = std::max(0, int(cy) - kNearCells); y <= std::min(cells_y - 1, int(cy) + kNearCells); ++y)
      for (int x = std::max(0, int(cx) - kNearCells); x <= std::min(cells_x - 1, int(cx) + kNearCells); ++x)
        pairs.emplace_back(y * cells_x + x, int(group[size_t(i)]));
  }
  std::vector<int> bucket_start(cells + 1, 0), bucketed(pairs.size());
  for (const auto& pair : pairs) ++bucket_start[size_t(pair.first) + 1];
  for (size_t c = 0; c < cells; ++c) bucket_start[c + 1] += bucket_start[c];
  {
    std::vector<int> fill(bucket_start.begin(), bucket_start.end() - 1);
    for (const auto& pair : pairs) bucketed[size_t(fill[size_t(pair.first)]++)] = pair.second;
  }
  std::vector<std::vector<int>> members(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) members[size_t(group[size_t(i)])].push_back(int(i));
  CellLists near;
  near.start.resize(cells + 1);
  std::vector<int> groups_here;
  for (size_t c = 0; c < cells; ++c) {
    near.start[c] = int(near.index.size());
    groups_here.clear();
    for (int k = bucket_start[c]; k < bucket_start[c + 1]; ++k) {
      const int g = bucketed[size_t(k)];
      if (std::find(groups_here.begin(), groups_here.end(), g) != groups_here.end()) continue;
      groups_here.push_back(g);
      near.index.insert(near.index.end(), members[size_t(g)].begin(), members[size_t(g)].end());
    }
  }
  near.start[cells] = int(near.index.size());
  return near;
}

// Newton's method for F(x) = y from `start`: `evaluate(x, value, jacobian)`. Stops after a step below 0.01
// pixel (or after 30 steps, or at a singular Jacobian); gives the last x and the inverse Jacobian there.
template <typename Evaluate>
Eigen::Vector2d solve_newton(const Evaluate& evaluate, const Eigen::Vector2d& y, Eigen::Vector2d x,
                             Eigen::Matrix2d& inverse_jacobian) {
  Eigen::Vector2d value;
  Eigen::Matrix2d jacobian;
  for (int iteration = 0; iteration < 30; ++iteration) {
    evaluate(x, value, jacobian);
    // The 2 by 2 inverse and the step in scalars: through Eigen's inverse the step read the inverse back
    // from memory just written (a store-forwarding stall on every node of the inverse map).
    const double a = jacobian(0, 0), b = jacobian(0, 1), c = jacobian(1, 0), d = jacobian(1, 1);
    const double determinant = a * d - b * c;
    if (!(std::abs(determinant) > 1e-12)) break;
    const double scale = 1.0 / determinant;
    const double ia = d * scale, ib = -b * scale, ic = -c * scale, id = a * scale;
    const double rx = y.x() - value.x(), ry = y.y() - value.y();
    const double step_x = ia * rx + ib * ry, step_y = ic * rx + id * ry;
    inverse_jacobian << ia, ib, ic, id;
    if (!(std::isfinite(step_x) && std::isfinite(step_y))) break;
    x.x() += step_x, x.y() += step_y;
    if (step_x * step_x + step_y * step_y < 1e-4) break;  // a step of 0.01 px leaves far less (Newton halves its digits)
  }
  return x;
}

// The spline at x with its Jacobian by central differences (h = 1/8 pixel: the TPS is smooth at that scale
// away from its centres, and Newton needs only a good slope).
void spline_with_jacobian(const ThinPlateSpline& spline, const Eigen::Vector2d& x, Eigen::Vector2d& value,
                          Eigen::Matrix2d& jacobian) {
  constexpr double h = 0.125;
  const auto at = [&](double dx, double dy) { return spline(Eigen::Vector2d(x.x() + dx, x.y() + dy)); };
  value = at(0, 0);
  jacobian.col(0) = (at(h, 0) - at(-h, 0)) / (2 * h);
  jacobian.col(1) = (at(0, h) - at(0, -h)) / (2 * h);
}

// The map BandedWarpMap(target, source, ...) gives, at any position of its frame and in double: the node
// grid's bicubic interpolation plus the exact corrections of the near centres (as rows() applies them), with
// the interpolation's Jacobian (the corrections' slope is left out: Newton then converges a little slower,
// to the same root). Outside the grid's rings, the spline itself (its Jacobian by differences).
class GridMap {
 public:
  GridMap(const NodeGrid& grid, cv::Size size, int step)
      : grid_(grid), step_(step), cells_x_((size.width + step - 1) / step), cells_y_((size.height + step - 1) / step),
        near_(near_centres(grid.target, size, step)), sum_index_(near_.cells(), -1) {
    // The near terms' sums at each corrected cell's 4 by 4 nodes, once.
    int corrected = 0;
    for (size_t cell = 0; cell < near_.cells(); ++cell)
      if (near_.size_of(cell) > 0) sum_index_[cell] = corrected++;
    node_sums_.resize(size_t(corrected));
    cv::parallel_for_(cv::Range(0, int(near_.cells())), [&](const cv::Range& range) {
      std::array<Eigen::Vector2d, 16> nodes;
      for (int cell = range.start; cell < range.end; ++cell) {
        if (sum_index_[size_t(cell)] < 0) continue;
        const int cx = cell % cells_x_, cy = cell / cells_x_;
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) nodes[size_t(4 * a + b)] = Eigen::Vector2d(double(cx + b - 1) * step_, double(cy + a - 1) * step_);
        grid_.spline->sum_terms(near_.of(size_t(cell)), near_.size_of(size_t(cell)), nodes.data(), 16,
                                node_sums_[size_t(sum_index_[size_t(cell)])].data());
      }
    });
  }

  void operator()(const Eigen::Vector2d& x, Eigen::Vector2d& value, Eigen::Matrix2d& jacobian) const {
    const double u = x.x() * inverse_step_ + kRing, v = x.y() * inverse_step_ + kRing;
    const double fu = std::floor(u), fv = std::floor(v);
    const cv::Mat& nodes = grid_.nodes;
    if (!(fu >= 1 && fu + 2 < nodes.cols && fv >= 1 && fv + 2 < nodes.rows)) {
      spline_with_jacobian(*grid_.spline, x, value, jacobian);
      return;
    }
    const int first_x = int(fu) - 1, first_y = int(fv) - 1;
    double wx[4], wy[4], sx[4], sy[4];
    keys_weights(u - fu, wx), keys_slopes(u - fu, sx);
    keys_weights(v - fv, wy), keys_slopes(v - fv, sy);
    value.setZero(), jacobian.setZero();
    for (int a = 0; a < 4; ++a) {
      const cv::Vec2d* row = nodes.ptr<cv::Vec2d>(first_y + a) + first_x;
      Eigen::Vector2d along = Eigen::Vector2d::Zero(), slope = Eigen::Vector2d::Zero();
      for (int b = 0; b < 4; ++b) {
        const Eigen::Vector2d node(row[b][0], row[b][1]);
        along += wx[b] * node, slope += sx[b] * node;
      }
      value += wy[a] * along;
      jacobian.col(0) += wy[a] * slope;
      jacobian.col(1) += sy[a] * along;
    }
    jacobian *= inverse_step_;
    const int cell_x = int(fu) - kRing, cell_y = int(fv) - kRing;
    if (cell_x < 0 || cell_y < 0 || cell_x >= cells_x_ || cell_y >= cells_y_) return;
    const size_t cell = size_t(cell_y) * size_t(cells_x_) + size_t(cell_x);
    if (sum_index_[cell] < 0) return;
    const std::array<Eigen::Vector2d, 16>& sums = node_sums_[size_t(sum_index_[cell])];
    Eigen::Vector2d exact = grid_.spline->sum_terms_at(near_.of(cell), near_.size_of(cell), x);
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) exact -= wy[a] * wx[b] * sums[size_t(4 * a + b)];
    value += exact;
  }

 private:
  const NodeGrid& grid_;
  int step_, cells_x_, cells_y_;
  double inverse_step_ = 1.0 / step_;
  CellLists near_;
  std::vector<int> sum_index_;                              // per cell: its entry in node_sums_, or -1
  std::vector<std::array<Eigen::Vector2d, 16>> node_sums_;
};

}  // namespace

BandedWarpMap::BandedWarpMap(const Points& target_points, const Points& source_points, cv::Size target_size,
                             const WarpOptions& options)
    : size_(target_size), step_(options.grid_step) {
  NodeGrid grid = fit_node_grid(target_points, source_points, target_size, options);
  spline_ = std::move(grid.spline);
  if (step_ == 1) return;
  along_x_ = rows_along_x(grid.nodes, target_size.width, step_);
  near_centres_ = near_centres(grid.target, target_size, step_);
  set_offset_weights();
}

BandedWarpMap BandedWarpMap::inverse(const Points& target_points, const Points& source_points, cv::Size size,
                                     const WarpOptions& options) {
  BandedWarpMap map;
  map.size_ = size, map.step_ = options.grid_step, map.inverse_ = true;
  NodeGrid grid = fit_node_grid(target_points, source_points, size, options);
  if (map.step_ > 1) {
    // The inverse's nodes y: Newton on the forward map as its grid interpolates it (GridMap), each row's
    // nodes from left to right; rows in parallel, each the same on any thread.
    const int step = map.step_, rows = node_count(size.height, step), columns = node_count(size.width, step);
    const GridMap forward(grid, size, step);
    map.inverse_nodes_.create(rows, columns, CV_64FC2);
    map.inverse_jacobians_.create(rows, columns, CV_64FC4);
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        Eigen::Matrix2d inverse_jacobian = Eigen::Matrix2d::Identity();
        Eigen::Vector2d previous[3];  // the row's last three solutions, newest first
        for (int j = 0; j < columns; ++j) {
          const Eigen::Vector2d y(double(j - kRing) * step, double(i - kRing) * step);
          // The first guess: quadratic extrapolation along the row once three solutions exist (within
          // 0.01 px away from the points, so one Newton step is final), the previous slope before that.
          const Eigen::Vector2d guess = j == 0   ? y
                                        : j < 3 ? Eigen::Vector2d(previous[0] + inverse_jacobian.col(0) * step)
                                                : Eigen::Vector2d(3 * (previous[0] - previous[1]) + previous[2]);
          const Eigen::Vector2d x = solve_newton(forward, y, guess, inverse_jacobian);
          map.inverse_nodes_.at<cv::Vec2d>(i, j) = cv::Vec2d(x.x(), x.y());
          map.inverse_jacobians_.at<cv::Vec4d>(i, j) =
              cv::Vec4d(inverse_jacobian(0, 0), inverse_jacobian(0, 1), inverse_jacobian(1, 0), inverse_jacobian(1, 1));
          previous[2] = previous[1], previous[1] = previous[0], previous[0] = x;
        }
      }
    });
    map.along_x_ = rows_along_x(map.inverse_nodes_, size.width, step);
    // Where the inverse bends: the centres' images (the source points, unless the fold guard regularised).
    map.near_centres_ = near_centres((*grid.spline)(grid.target), size, step);
    map.set_offset_weights();
  }
  map.spline_ = std::move(grid.spline);
  return map;
}

void BandedWarpMap::set_offset_weights() {
  // Within a cell the interpolation weights depend only on the offset from the cell's corner.
  offset_weights_.resize(static_cast<size_t>(step_));
  for (int o = 0; o < step_; ++o) {
    int first;
    cubic_taps(o, step_, first, offset_weights_[size_t(o)].data());
  }
}

BandedWarpMap::BandedWarpMap() = default;
BandedWarpMap::BandedWarpMap(BandedWarpMap&&) noexcept = default;
BandedWarpMap& BandedWarpMap::operator=(BandedWarpMap&&) noexcept = default;
BandedWarpMap::~BandedWarpMap() = default;

ThinPlateSpline warp_spline(const Points& target_points, const Points& source_points, cv::Size target_size,
                            const WarpOptions& options) {
  return std::move(*fit_node_grid(target_points, source_points, target_size, options).spline);
}

void BandedWarpMap::rows(int y0, int y1, cv::Mat& out) const {
  if (y0 < 0 || y1 > size_.height || y0 >= y1) throw InvalidArgument("warp: rows out of range");
  out.create(y1 - y0, size_.width, CV_32FC2);  // kept when already of this size and type
  if (step_ == 1) {
    exact_rows(y0, y1, out);
    return;
  }
  static const BlendRows blend = blend_rows();
  for (int y = y0; y < y1; ++y) {
    int first;
    double w[4];
    cubic_taps(y, step_, first, w);
    const float weights[4] = {float(w[0]), float(w[1]), float(w[2]), float(w[3])};
    const float* node_rows[4] = {along_x_.ptr<float>(first), along_x_.ptr<float>(first + 1),
                                 along_x_.ptr<float>(first + 2), along_x_.ptr<float>(first + 3)};
    blend(node_rows, weights, 2 * size_.width, out.ptr<float>(y - y0));
  }
  // The exact corrections of the cells these rows cross.
  const int cells_x = (size_.width + step_ - 1) / step_;
  thread_local std::vector<Eigen::Vector2d> positions, exact;  // per thread: reused by every cell
  for (int cell_y = y0 / step_; cell_y <= (y1 - 1) / step_; ++cell_y)
    for (int cell_x = 0; cell_x < cells_x; ++cell_x)
      if (near_centres_.size_of(size_t(cell_y) * size_t(cells_x) + size_t(cell_x)) > 0)
        correct_cell(cell_x, cell_y, y0, y1, positions, exact, out);
}

void BandedWarpMap::exact_rows(int y0, int y1, cv::Mat& out) const {
  const auto exact = [&](const Eigen::Vector2d& x, Eigen::Vector2d& value, Eigen::Matrix2d& jacobian) {
    spline_with_jacobian(*spline_, x, value, jacobian);
  };
  for (int y = y0; y < y1; ++y) {
    cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
    Eigen::Vector2d guess(0, y);
    Eigen::Matrix2d inverse_jacobian = Eigen::Matrix2d::Identity();
    for (int x = 0; x < size_.width; ++x) {
      const Eigen::Vector2d s = inverse_ ? solve_newton(exact, Eigen::Vector2d(x, y), guess, inverse_jacobian)
                                         : (*spline_)(Eigen::Vector2d(x, y));
      if (inverse_) guess = s + inverse_jacobian.col(0);
      row[x] = cv::Vec2f(float(s.x()), float(s.y()));
    }
  }
}

void BandedWarpMap::correct_cell(int cell_x, int cell_y, int y0, int y1, std::vector<Eigen::Vector2d>& positions,
                                 std::vector<Eigen::Vector2d>& exact, cv::Mat& out) const {
  const int step = step_, cells_x = (size_.width + step - 1) / step;
  const size_t cell = size_t(cell_y) * size_t(cells_x) + size_t(cell_x);
  const int near_count = near_centres_.size_of(cell);
  const int x0 = cell_x * step, top = cell_y * step;
  const int x1 = std::min(x0 + step, size_.width);
  const int first_row = std::max(top, y0), end_row = std::min({top + step, size_.height, y1});
  // The near terms' sum at the 4 by 4 nodes every pixel of this cell interpolates from (interpolation is
  // linear: I[Σ_near] = Σ_near I[U_i]), then at the cell's pixels in these rows.
  int first_x, first_y;
  double weights_x[4], weights_y[4];
  cubic_taps(x0, step, first_x, weights_x);
  cubic_taps(top, step, first_y, weights_y);
  positions.clear();
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) {
      if (!inverse_) {
        positions.emplace_back(double(first_x + b - kRing) * step, double(first_y + a - kRing) * step);
      } else {  // the terms at the forward map's positions of the nodes: the inverse's node values
        const cv::Vec2d node = inverse_nodes_.at<cv::Vec2d>(first_y + a, first_x + b);
        positions.emplace_back(node[0], node[1]);
      }
    }
  for (int y = first_row; y < end_row; ++y) {
    const cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
    for (int x = x0; x < x1; ++x)
      if (inverse_) positions.emplace_back(row[x][0], row[x][1]);
      else positions.emplace_back(x, y);
  }
  exact.resize(positions.size());
  spline_->sum_terms(near_centres_.of(cell), near_count, positions.data(), int(positions.size()), exact.data());
  const Eigen::Vector2d* nodes = exact.data();  // the 16 nodes first, then the pixels row by row
  // The correction at each pixel: exact - interpolated near terms. For an inverse, one Newton step from
  // x̃ = I[g](y) on f(x) = y, where f(x̃) - y ≈ S(x̃) - I[S∘g](y) (the rest of f, without the near terms
  // S, is smooth here, and interpolation is linear), with the slope of f as its grid interpolates it,
  // bilinear between the cell's corner nodes'.
  Eigen::Matrix2d m00 = Eigen::Matrix2d::Zero(), m01 = m00, m10 = m00, m11 = m00;
  if (inverse_) {
    const int i = cell_y + kRing, k = cell_x + kRing;
    m00 = inverse_jacobian(i, k), m01 = inverse_jacobian(i, k + 1), m10 = inverse_jacobian(i + 1, k);
    m11 = inverse_jacobian(i + 1, k + 1);
  }
  for (int y = first_row, j = 16; y < end_row; ++y) {
    const std::array<double, 4>& wy = offset_weights_[size_t(y - top)];
    Eigen::Vector2d along_y[4];
    for (int b = 0; b < 4; ++b)
      along_y[b] = wy[0] * nodes[b] + wy[1] * nodes[4 + b] + wy[2] * nodes[8 + b] + wy[3] * nodes[12 + b];
    const double fy = double(y - top) / step;
    const Eigen::Matrix2d left = (1 - fy) * m00 + fy * m10, right = (1 - fy) * m01 + fy * m11;
    cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
    for (int x = x0; x < x1; ++x, ++j) {
      const std::array<double, 4>& wx = offset_weights_[size_t(x - x0)];
      Eigen::Vector2d correction =
          exact[size_t(j)] - (wx[0] * along_y[0] + wx[1] * along_y[1] + wx[2] * along_y[2] + wx[3] * along_y[3]);
      if (inverse_) {
        const double fx = double(x - x0) / step;  // the inverse slope, bilinear across the cell
        correction = -((1 - fx) * left + fx * right) * correction;
      }
      row[x] = cv::Vec2f(float(row[x][0] + correction.x()), float(row[x][1] + correction.y()));
    }
  }
}

Eigen::Matrix2d BandedWarpMap::inverse_jacobian(int i, int j) const {
  const cv::Vec4d m = inverse_jacobians_.at<cv::Vec4d>(i, j);
  return (Eigen::Matrix2d() << m[0], m[1], m[2], m[3]).finished();
}

void BandedWarpMap::all_rows(cv::Mat& map) const {
  map.create(size_, CV_32FC2);
  const int band = band_rows(), count = (size_.height + band - 1) / band;
  cv::parallel_for_(cv::Range(0, count), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      const int y0 = b * band, y1 = std::min(y0 + band, size_.height);
      cv::Mat band_rows = map.rowRange(y0, y1);
      rows(y0, y1, band_rows);
    }
  });
}

void warp_map(const Points& target_points, const Points& source_points, cv::Size target_size,
              const WarpOptions& options, cv::Mat& map) {
  BandedWarpMap(target_points, source_points, target_size, options).all_rows(map);
}

}  // namespace facesynth
