// Feature-based image warping: the one warp used both to align prototypes to the neutral face (paper §3.1)
// and to post-warp synthesised faces to new feature points.
//
// Choice: a thin-plate spline (TPS) from target to source positions, evaluated on a coarse grid and
// interpolated bicubically (corrected exactly near the points), then one Lanczos-4 resampling. Why TPS:
//   - it is C1 everywhere (a piecewise-affine Delaunay warp has derivative jumps on every triangle edge, which
//     show as kinks in wrinkles crossing them), and it extrapolates smoothly beyond the landmark hull, so the
//     forehead above the brows moves plausibly instead of being held by the nearest triangle;
//   - with a few dozen points it is exact at the points and cheap: a (N+3)-square solve plus a grid evaluation.
// Moving least squares is equally smooth but costs O(N) per pixel with a per-pixel 2x2 solve; feature lines
// (Beier-Neely) need hand-drawn lines the 68-point layout does not have.
//
// The TPS f: R^2 -> R^2 minimises the bending energy  ∫∫ |f_xx|^2 + 2|f_xy|^2 + |f_yy|^2  subject to
// f(t_i) = s_i, i.e.  f(x) = a_0 + A x + Σ_i w_i U(|x - t_i|),  U(r) = r^2 log r^2,  with
//   [ K + λI  P ] [ w ]   [ s ]
//   [ P^T     0 ] [ a ] = [ 0 ],   K_ij = U(|t_i - t_j|),  P_i = [1  t_i^T].
// λ (default 0: interpolation) trades exactness for smoothness when points are noisy.
#pragma once

#include <facesynth/points.h>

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

class ThinPlateSpline {
 public:
  // Fits f with f(from_i) ≈ to_i. from, to: N by 2, N >= 3, not all collinear (InvalidArgument otherwise;
  // duplicate `from` points with different `to` are reported too). regularization: λ >= 0, in units of the
  // squared point spread (scale-free).
  ThinPlateSpline(const Points& from, const Points& to, double regularization = 0.0);

  // f at one position.
  Eigen::Vector2d operator()(const Eigen::Vector2d& x) const;
  // f at many positions: M by 2 in, M by 2 out, rows in parallel (InvalidArgument for a non-finite one).
  Points operator()(const Points& x) const;
  // The sum of the terms of some of the spline's points, Σ_{i in subset} w_i U(|x - from_i|) (f(x) is the
  // affine part plus all N terms), at `count` positions x: warp_map corrects its grid interpolation with
  // the terms of near points. subset: subset_size indices into from (0 .. N-1); x, out: count positions.
  void sum_terms(const int* subset, int subset_size, const Eigen::Vector2d* x, int count, Eigen::Vector2d* out) const;
  // The same sum at one position.
  Eigen::Vector2d sum_terms_at(const int* subset, int subset_size, const Eigen::Vector2d& x) const;

 private:
  Points centres_;                                    // N by 2, normalised coordinates
  Eigen::Matrix<double, Eigen::Dynamic, 2> weights_;  // N by 2
  Eigen::Matrix<double, 3, 2> affine_;                // rows: constant, x, y
  Eigen::Vector2d offset_;                            // normalisation: (x - offset) / scale
  double scale_;
  std::vector<double> lanes_;  // centre x, centre y, weight x, weight y: 4 arrays padded to SIMD lanes
};

struct WarpOptions {
  int grid_step = 8;            // TPS evaluated every grid_step pixels, bicubically interpolated in between
  double regularization = 0.0;  // λ of the TPS
  double merge_distance = 0.0;  // pixels: close, strongly stretched pairs are merged first; 0 = off
  double merge_stretch = 3.0;   // the stretch factor beyond which close pairs merge (merge_close_points)
  bool fold_guard = true;       // refit with growing regularisation while the map folds (see warp_map)
};

// The backward map of the warp that moves `source_points` onto `target_points`: for each pixel x of the
// target image (size `target_size`), the source image position f(x), with f the TPS from target to source
// points (after merging pairs closer than options.merge_distance). target_points, source_points: N by 2
// (same N). map: H by W, CV_32FC2 (x, y), as cv::remap takes. The spline is evaluated exactly at grid
// nodes and interpolated bicubically in between; within 3 cells of a point, where its kernel's singular
// curvature defeats the interpolation, the terms of the nearby points are corrected exactly (points closer
// than a cell together). Over real face warps the worst error measured is 0.059 pixel (warp_test). With options.fold_guard, a spline whose map folds (Jacobian determinant below
// 0.02 at a grid node: points crossing each other) is refitted with regularisation 1e-6, 1e-5, ... until it
// does not — the points are then approximated, not hit; warps that do not fold are untouched.
void warp_map(const Points& target_points, const Points& source_points, cv::Size target_size,
              const WarpOptions& options, cv::Mat& map);

// warp_map's map a band of rows at a time, for callers that consume it row by row (remap_planes below: the
// post-warp then never holds the whole map — 32 MB at 2048², written and read back through memory). The
// constructor does everything but the pixels (merging, the spline fit, the nodes, the fold guard, which
// cells need exact corrections); rows() then gives any rows, to the bit what warp_map gives there.
class BandedWarpMap {
 public:
  BandedWarpMap(const Points& target_points, const Points& source_points, cv::Size target_size,
                const WarpOptions& options);
  // The inverse of BandedWarpMap(target_points, source_points, size, options)'s map f (the same spline,
  // merging and fold guard): for each pixel y of a `size` frame, the position x of f's frame with f(x) = y.
  // A warp and then its inverse are the identity, which no TPS fitted the other way is (the inverse of a
  // TPS is not a TPS: on expressive faces the two differ by 2-5 px on average between the points).
  //   Nodes: f(x) = y solved by Newton's method on f as its grid interpolates it (with its exact corrections)
  //   at every grid node y, each row's nodes in order, each started by extrapolation from the row's last.
  //   Pixels: the nodes interpolated bicubically; near the images f(c_i) of the spline's centres, where
  //   the inverse inherits their singular curvature, corrected by the near centres' terms S(x) (the same
  //   exact-term correction as the forward map's, mapped back through the local slope):
  //     x ≈ I[g](y) - J_f^{-1} (S(I[g](y)) - I[S∘g](y)),  J_f^{-1} bilinear between the nodes'.
  // Over real face warps f(g(y)) is within 0.005 px of y on average, 0.4 px at the 99.9th percentile and
  // 1.7 px at worst, at a laugh's mouth (warp_test). Where f is not one-to-one (the fold guard leaves no
  // fold at its nodes) the inverse is the root Newton reaches.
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
// from — pairs closer than options.merge_distance merged, then (grid_step > 1) the fold guard's refits —
// without the rest of the map: what a renderer that moves a mesh's vertices instead of resampling pixels
// applies, at the cost of the guard's nodes only.
ThinPlateSpline warp_spline(const Points& target_points, const Points& source_points, cv::Size target_size,
                            const WarpOptions& options);

// Resamples `source` (H' by W' by C, CV_32F) through `map` (H by W, CV_32FC2) into `target` (H by W by C) with
// Lanczos-4 (8 by 8 taps, the kernel tabulated at 1024 sub-pixel phases; an AVX2 build bit-identical to the
// portable one; rows in parallel). Taps beyond the source's edge mirror it; a position outside the source
// reads its nearest edge line, ever smoother with the distance. `target` must not alias `source`; a
// preallocated target of the right size and type is written in place. Why Lanczos-4, and why this
// boundary: docs/design-notes.md, "Resampling".
void remap_image(const cv::Mat& source, const cv::Mat& map, cv::Mat& target);

// remap_image for a source held as C planes (each H' by W' CV_32FC1, C >= 1): target H by W by C, interleaved.
void remap_planes(const std::vector<cv::Mat>& planes, const cv::Mat& map, cv::Mat& target);
// The same through a banded map (target: map.size() by C), each band's map rows made just before they are
// used, in cache: the same pixels as through the whole map.
void remap_planes(const std::vector<cv::Mat>& planes, const BandedWarpMap& map, cv::Mat& target);
// The same, and in the same pass over the map half-size planes beside the full ones (4:2:0 chroma,
// colour.h): `half_planes` (each chroma_size of the planes' size, CV_32FC1) are resampled at the mean of
// each 2 by 2 block of the map's positions (one row or column at an odd edge), in their own coordinates
// (position / 2 - 0.25), into `half_targets` (each chroma_size(map.size()) CV_32FC1, written in place
// when they have that shape).
void remap_planes(const std::vector<cv::Mat>& planes, const std::vector<cv::Mat>& half_planes, const BandedWarpMap& map,
                  cv::Mat& target, std::vector<cv::Mat>& half_targets);

// The edge lines remap's boundary policy extends past a source (remap_image): for each of C planes its top and
// bottom rows (W values) and left and right columns (H values), lines[4 c + k] with k = top, bottom, left,
// right.
struct FrameEdges {
  cv::Size size;
  std::vector<std::vector<float>> lines;
};
// The edges of `planes` (C >= 1, each H by W CV_32FC1; InvalidArgument otherwise).
FrameEdges frame_edges(const std::vector<cv::Mat>& planes);
// a + share (b - a), line by line (a and b of one size and plane count).
FrameEdges mix_frame_edges(const FrameEdges& a, const FrameEdges& b, double share);
// The banded remap of planes and half planes with the edge lines that positions outside the source extend
// given (`edges` for the planes, `half_edges` for the half planes, of their sizes and counts) instead of the
// planes' own; inside the source, and within the first 4 px past it where the fill fades in, the same
// pixels. Why: synthesis extends the neutral's frame edge where a dominant prototype's is hair (synthesis.h
// step 3).
void remap_planes(const std::vector<cv::Mat>& planes, const std::vector<cv::Mat>& half_planes, const BandedWarpMap& map,
                  const FrameEdges& edges, const FrameEdges& half_edges, cv::Mat& target,
                  std::vector<cv::Mat>& half_targets);

// Point pairs that nearly coincide on one side but not the other (a closed mouth's inner lips, 1 px apart,
// that open to 20 px in another expression; a blink) ask a smooth warp for a near-infinite stretch: the TPS
// then overshoots, folds the image over itself and varies too fast for the coarse grid. This merges every
// pair closer than `min_distance` pixels on one side whose distance changes by more than `max_stretch` times
// between the sides (groups are merged transitively) into one pair: the mean target and the mean source,
// which a smooth warp can honour. Close pairs that move together (lip corners in a smile) are kept.
// target, source: N by 2 in; M by 2 out (M <= N), in order of first appearance.
void merge_close_points(const Points& target, const Points& source, double min_distance, double max_stretch,
                        Points& merged_target, Points& merged_source);

// `count_per_side` points evenly spaced along each side of a width by height image, corners included
// (4 * count_per_side points; count_per_side >= 2). Warps pin them so the frame border follows a chosen
// global transform rather than the face.
Points border_points(cv::Size size, int count_per_side);

}  // namespace facesynth
