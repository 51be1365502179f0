// Face segmentation by motion correlation and normalized cuts (paper §3.2-3.3).
//
// Grid: the neutral frame is cut into G by G cells (default 64; cell (r, c) covers rows [r H / G, (r+1) H / G)
// and columns [c W / G, (c+1) W / G)); cells at least half inside the face mask (face_layout.h: landmark hull
// plus forehead) are the graph's nodes.
//
// Motion of cell a at prototype t: the mean motion vector m_a^t of its pixels (2-D image motion for photos,
// the texels' 3-D offsets, or heights, for UV maps). Correlation, eq. (1), with the motion entering as vectors (products are dot products, S the RMS deviation):
//   Corr(a, b) = 1/(n-1) Σ_t (m_a^t - m̄_a)·(m_b^t - m̄_b) / (S_a S_b),   S_a² = 1/(n-1) Σ_t |m_a^t - m̄_a|²,
// over the n prototypes and their mirror images (image and points flipped, symmetric pairs swapped), which
// makes Corr — and so the regions — left-right symmetric. A cell that never moves (S_a ≈ 0) correlates 0.
//
// Graph: fully connected, eq. (3)  w_ij = exp(-|1 - Corr(i, j)|).  Normalized cut, eq. (4): the leading
// eigenvectors of (D - W) y = λ D y (D = diag(Σ_j w_ij)) — computed as the largest eigenvectors of
// D^{-1/2} W D^{-1/2} with Spectra's Lanczos solver, never a dense decomposition — then K-way partition by
// k-means (k-means++ seeding, fixed seed, several restarts) on the rows of the first K eigenvectors, each
// row normalised to unit length (Ng, Jordan & Weiss).
//
// Region count, eq. (5):  n* = argmin_n  k1 n + k2 (1 - cor(n)),  cor(n) the mean over regions of the mean
// correlation between the region's cells, for n in [min_regions, max_regions]; or a fixed count.
//
// Clean-up: connected pieces (4-neighbour) of a region smaller than `min_piece_cells` are merged into the
// neighbouring region they border most, so the map has no speckle.
//
// Controlling points (the paper's G^R): the feature points inside a region's cells or within
// `point_tolerance` cells of them; a region with fewer than `min_region_points` gets its nearest points.
#pragma once

#include <facesynth/points.h>

#include <opencv2/core.hpp>
#include <optional>
#include <utility>
#include <vector>

namespace facesynth {

struct SegmentationOptions {
  int grid = 64;                    // G
  std::optional<int> regions;       // fixed region count; empty: eq. (5)
  int min_regions = 2, max_regions = 20;
  double k1 = 0.01, k2 = 1.0;       // eq. (5): a region more must raise the mean within-region correlation by
                                    // 0.01; gives 11-14 regions on 6-11 real prototypes (the paper: 12)
  int min_piece_cells = 0;          // 0: 1% of the face cells (at least 4)
  double point_tolerance = 1.0;     // cells
  int min_region_points = 3;
  unsigned seed = 1;
  int kmeans_restarts = 8;
};

struct Segmentation {
  int grid = 0;
  cv::Size image_size;
  cv::Mat cell_labels;              // G by G, CV_32S: region of each cell, -1 outside the face
  int region_count = 0;
  std::vector<std::vector<int>> region_points;  // per region: controlling feature point indices, ascending
  double mean_within_correlation = 0;           // cor(n*)
  std::vector<std::pair<int, double>> criterion;  // (n, k1 n + k2 (1 - cor(n))) for every n tried

  // Region of every pixel of the neutral frame (H by W, CV_32S, -1 outside the face).
  cv::Mat pixel_labels() const;
};

// Mean motion of every grid cell: motion (H by W, CV_32FC2 image motion, or CV_32FC1 / CV_32FC3 a UV map's
// height or 3-D offsets) -> G by G of the same type. With a mask (H by W CV_8U) only its non-zero pixels count; a cell with none gets 0.
cv::Mat cell_motion(const cv::Mat& motion, int grid, const cv::Mat& mask = {});

// Which cells are graph nodes: face_mask (H by W, CV_8U) -> G by G CV_8U, 255 where at least `min_fraction`
// of the cell (and at least one pixel) is inside: photos take half; UV maps any covered texel, so no texel a
// UV island covers falls outside the regions.
cv::Mat face_cells(const cv::Mat& face_mask, int grid, double min_fraction = 0.5);

// Segments the face from the grid motions of all prototypes (mirrored ones included by the caller):
// cell_motions: T >= 2 matrices G by G CV_32F, all with the same 1 to 3 channels (cell_motion), cells: G by G CV_8U (face_cells),
// points: the neutral's N by 2 feature points, image_size: the neutral frame.
// Throws InvalidArgument when no face cell moves at all (correlation undefined everywhere) or when fewer
// face cells than regions exist.
Segmentation segment_face(const std::vector<cv::Mat>& cell_motions, const cv::Mat& cells, const Points& points,
                          cv::Size image_size, const SegmentationOptions& options = {});

// A colour picture of the region map over the image (H by W by 3, CV_32F), region borders drawn dark.
cv::Mat region_map_image(const Segmentation& segmentation, const cv::Mat& image);

}  // namespace facesynth
