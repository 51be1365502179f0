// Maps in a mesh's UV space (the 3D path: prototypes already in correspondence through one UV layout).
// A mesh's per-corner values (each expression's vertex offset from the neutral, say) are rasterised into an
// H by W map of the UV square, and the texels no triangle covers — the space between UV islands and around
// them — are filled before a pyramid sees the map, so no seam or island border bleeds into the bands; the
// coverage mask then masks them out again after synthesis.
//
// Conventions: UV (0, 0) is the map's bottom-left corner and (1, 1) its top-right, as in Blender; texel
// (row i, column j), row 0 at the top like every image in facesynth, has its centre at
// u = (j + 0.5) / W, v = 1 - (i + 0.5) / H. A texel belongs to a triangle when its centre lies inside it or on
// an edge the top-left rule gives it, so texels on an edge two triangles share are written once.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace facesynth {

// Rasterises triangles given by their corners into the UV square.
//   corner_uvs:    3F by 2, the UV of each triangle's three corners (rows 3t, 3t + 1, 3t + 2 for triangle t);
//   corner_values: 3F by C (1 <= C <= 4), the value at each corner, interpolated linearly (barycentric)
//                  across the triangle;
//   size:          W by H of the map, each at least 1 and at most 16384.
// Out: map, H by W by C CV_32F (0 where no triangle covers a texel); coverage, H by W CV_8U (255 covered,
// 0 not); overlaps, the pairs (s, t), s < t, of triangles that cover one texel both (a UV layout folded over
// itself: each pair once, at most 1000 listed). Degenerate (zero-area) triangles cover nothing. Non-finite
// UVs or values are an InvalidArgument.
void rasterize_uv(const Eigen::MatrixX2d& corner_uvs, const Eigen::MatrixXd& corner_values, cv::Size size, cv::Mat& map,
                  cv::Mat& coverage, std::vector<std::pair<int, int>>& overlaps);

// The mesh's UV seams: every edge two triangles share whose ends have different UVs in the two (the layout
// cut there), as the pair of UV segments it maps to.
//   corner_uvs:      3F by 2, as for rasterize_uv;
//   corner_vertices: 3F, the mesh vertex of each corner (what makes corners of different triangles one point).
// Out: S by 8, one row per seam edge, [u_a0 v_a0 u_a1 v_a1 u_b0 v_b0 u_b1 v_b1]: the edge's segment in the
// first triangle's UVs (a0 -> a1) and in the second's (b0 -> b1), a0 and b0 the same vertex. UVs closer than
// 1e-6 count as one. An edge of three or more triangles (non-manifold) pairs its first two.
Eigen::MatrixXd uv_seams(const Eigen::MatrixX2d& corner_uvs, const Eigen::VectorXi& corner_vertices);

// Pads a map's gutter: every uncovered texel within `margin` texels of a covered one takes the value of the
// nearest covered texel (Euclidean distance transform), as texture bakers pad islands. A renderer reads a
// vertex on an island's border bilinearly, half its footprint outside the island; the push-pull fill there
// (made for the pyramid, smooth across the gutter) blends in the island's other side — across a mouth's hole,
// the other lip — and pulls border vertices towards it. Synthesis pads each map after collapsing it.
class GutterPadding {
 public:
  // coverage: H by W CV_8U, non-zero covered; margin: texels, >= 1.
  GutterPadding(const cv::Mat& coverage, int margin);
  // map: H by W by C CV_32F (the coverage's size), in place.
  void pad(cv::Mat& map) const;

 private:
  cv::Size size_;
  std::vector<std::pair<int, int>> copies_;  // (uncovered texel, its nearest covered texel), row-major indices
};

// Stitches a map along a layout's seams: the two sides of a seam are one line on the mesh but lie apart in
// the map, so anything made per region or per cell (synthesis) can leave them unequal and a step shows on the
// mesh. Each seam is sampled every texel along the longer of its two images; at each sample the two sides'
// bilinear reads a and b are moved to their mean, a by (b - a) / 2 and b by (a - b) / 2, and the correction
// spreads into the texels within `radius` of the sample on the same island (4-connected component of the
// coverage) or the gutter beside it, by a kernel (1 - d / radius)², normalised so it is whole on the seam
// and fades to nothing at `radius`: the map stays continuous.
class SeamStitcher {
 public:
  //   seams:    S by 8 (uv_seams; may be empty);
  //   coverage: H by W CV_8U, non-zero where a triangle lies (rasterize_uv);
  //   radius:   texels, >= 1.
  SeamStitcher(const Eigen::MatrixXd& seams, const cv::Mat& coverage, double radius);
  // map: H by W by C CV_32F (the coverage's size), in place.
  void stitch(cv::Mat& map) const;

 private:
  struct Sample {
    cv::Point2f a, b;  // texel coordinates (x right, y down; texel centres at integers)
    int island_a, island_b;
  };
  std::vector<Sample> samples_;
  cv::Mat islands_;  // H by W CV_32S: the coverage's components (1, 2, ...), 0 uncovered
  cv::Mat scale_;    // H by W CV_32F: 1 / max(kernel sum, its value on a seam)
  double radius_;
};

// Fills the texels where `coverage` is 0 by push-pull (Gortler et al. 1996): the map is averaged down a
// pyramid of halvings, each coarser texel the coverage-weighted mean of its 2 by 2 children, until every
// texel of the coarsest level has some coverage; then, back up, each uncovered texel takes the bilinear
// interpolation of the level below, blended by its own partial coverage. Covered texels are unchanged; the
// fill is smooth and stays within the range of the covered values. map: H by W by C CV_32F, in place;
// coverage: H by W CV_8U. A map with no covered texel is left as it is.
void push_pull_fill(cv::Mat& map, const cv::Mat& coverage);

}  // namespace facesynth
