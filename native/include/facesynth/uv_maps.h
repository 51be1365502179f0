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

// Fills the texels where `coverage` is 0 by push-pull (Gortler et al. 1996): the map is averaged down a
// pyramid of halvings, each coarser texel the coverage-weighted mean of its 2 by 2 children, until every
// texel of the coarsest level has some coverage; then, back up, each uncovered texel takes the bilinear
// interpolation of the level below, blended by its own partial coverage. Covered texels are unchanged; the
// fill is smooth and stays within the range of the covered values. map: H by W by C CV_32F, in place;
// coverage: H by W CV_8U. A map with no covered texel is left as it is.
void push_pull_fill(cv::Mat& map, const cv::Mat& coverage);

}  // namespace facesynth
