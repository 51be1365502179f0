// The backward map of the feature-based warp (warp.h): per target pixel, where to read the source, from a
// thin-plate spline evaluated on a coarse grid of nodes and interpolated bicubically, with exact corrections
// near the points; also its exact inverse. How the grid, the corrections and the inverse are made and how
// accurate they are: docs/design-notes.md, "Warping".
#pragma once

#include <facesynth/points.h>
#include <facesynth/thin_plate_spline.h>

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

namespace facesynth {

// Per cell of a grid, a list of indices, flattened (compressed rows): cell c's are
// index[start[c] .. start[c + 1]). One allocation for all cells instead of one per cell.
struct CellLists {
  std::vector<int> start;  // cells + 1
  std::vector<int> index;
  const int* of(size_t cell) const { return index.data() + start[cell]; }
  int size_of(size_t cell) const { return start[cell + 1] - start[cell]; }
  size_t cells() const { return start.empty() ? 0 : start.size() - 1; }
};

struct WarpOptions {
  int grid_step = 8;            // [1, 64]: the TPS evaluated every grid_step pixels (1: at every pixel)
  double regularization = 0.0;  // λ >= 0 of the TPS (thin_plate_spline.h)
  bool fold_guard = true;       // refit with growing regularisation while the map folds (see warp_map)
};

// The backward map of the warp that moves `source_points` onto `target_points`: for each pixel x of the
// target image, the source image position f(x), with f the TPS from target to source points.
//   target_points, source_points: N by 2 (same N, N >= 3, not collinear)
//   target_size: W by H >= 1
//   map (out): H by W, CV_32FC2 (x, y), as cv::remap takes.
// Within 0.06 px of the exact spline over real face warps (warp_map_test). With options.fold_guard, a spline
// whose map folds (Jacobian determinant below 0.02 at a grid node: points crossing each other) is refitted
// with regularisation 1e-6, 1e-5, ... until it does not — the points are then approximated, not hit.
// Errors: InvalidArgument for bad points, sizes or options. Cost: O(N) per node, O(1) per pixel but near
// points, in parallel.
void warp_map(const Points& target_points, const Points& source_points, cv::Size target_size,
              const WarpOptions& options, cv::Mat& map);

// warp_map's map a band of rows at a time, for callers that consume it row by row (remap_planes,
// lanczos_remap.h: the post-warp then never holds the whole map). The constructor does everything but the
// pixels (the spline fit, the nodes, the fold guard, which cells need exact corrections); rows() then
// gives any rows, to the bit what warp_map gives there.
class BandedWarpMap {
 public:
  BandedWarpMap(const Points& target_points, const Points& source_points, cv::Size target_size,
                const WarpOptions& options);
  // The inverse of BandedWarpMap(target_points, source_points, size, options)'s map f (the same spline and
  // fold guard): for each pixel y of a `size` frame, the position x of f's frame with f(x) = y. A warp and
  // then its inverse are the identity, which no TPS fitted the other way is (the inverse of a TPS is not a
  // TPS). Nodes by Newton's method on f as its grid interpolates it; pixels interpolated with the same
  // exact-term correction mapped back through the local slope (docs/design-notes.md, "Warping"). Over
  // real face warps f(g(y)) is within 0.005 px of y on average and 1.7 px at worst. Where f is not
  // one-to-one the inverse is the root Newton reaches.
  static BandedWarpMap inverse(const Points& target_points, const Points& source_points, cv::Size size,
                               const WarpOptions& options);
  BandedWarpMap(BandedWarpMap&&) noexcept;
  BandedWarpMap& operator=(BandedWarpMap&&) noexcept;
  ~BandedWarpMap();
  cv::Size size() const { return size_; }
  // Rows per band: one row of the grid's cells (a band's corrections are its own cells').
  int band_rows() const { return step_ > 1 ? step_ : 8; }
  // Rows [y0, y1) of the map into `out`: (y1 - y0) by W, CV_32FC2, written in place when it has that shape.
  // Thread-safe.
  void rows(int y0, int y1, cv::Mat& out) const;
  // Every row into `map` (size() by CV_32FC2, written in place when it has that shape), bands in parallel.
  void all_rows(cv::Mat& map) const;
  // The spline f (after the fold guard) evaluated exactly at `positions` of its frame (M by 2 in, M by 2
  // out): for an inverse map, the forward map it inverts.
  Points spline_at(const Points& positions) const { return (*spline_)(positions); }

 private:
  BandedWarpMap();
  void set_offset_weights();
  Eigen::Matrix2d inverse_jacobian(int node_row, int node_column) const;
  // rows() at grid_step 1: the spline (or Newton on it) at every pixel.
  void exact_rows(int y0, int y1, cv::Mat& out) const;
  // The exact corrections of the near centres' terms in grid cell (cell_x, cell_y), on out's rows y0 .. y1;
  // positions and exact: scratch.
  void correct_cell(int cell_x, int cell_y, int y0, int y1, std::vector<Eigen::Vector2d>& positions,
                    std::vector<Eigen::Vector2d>& exact, cv::Mat& out) const;

  cv::Size size_;
  int step_ = 8;
  bool inverse_ = false;
  std::unique_ptr<ThinPlateSpline> spline_;          // after the fold guard's refits
  cv::Mat along_x_;                                  // node rows interpolated along x: rows by W, CV_32FC2
  CellLists near_centres_;                           // per grid cell: the centres corrected exactly there
  std::vector<std::array<double, 4>> offset_weights_;  // cubic weights by offset within a cell
  cv::Mat inverse_nodes_;                            // an inverse's nodes: rows by columns, CV_64FC2
  cv::Mat inverse_jacobians_;                        // and J_f^{-1} there: CV_64FC4, row-major 2 by 2
};

// The spline BandedWarpMap(target_points, source_points, target_size, options) and its inverse are made
// from (after the fold guard's refits when grid_step > 1) without the rest of the map: what a renderer
// that moves a mesh's vertices instead of resampling pixels applies, at the cost of the guard's nodes only.
ThinPlateSpline warp_spline(const Points& target_points, const Points& source_points, cv::Size target_size,
                            const WarpOptions& options);

}  // namespace facesynth
