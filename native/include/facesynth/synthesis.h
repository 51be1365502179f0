// Online synthesis (paper §4.2-4.5, Fig. 1 right): new feature points in, the expression image out.
//
// For N target points (image models: N by 2 image points; UV maps: N by 3 positions in the mesh's frame):
//   1. head motion is removed by a similarity fit of the points to the neutral's;
//   2. per region, convex weights by eq. (10) (region_weights.h), soft-thresholded at `weight_floor`;
//   3. the lowest band (the lowpass layer) is blended per pixel with the regions' feathered weights
//      (eq. 9); the face's rim and outside come from the neutral, or with OutsideSource::dominant from the
//      prototype that dominates the whole face;
//   4. the high bands are picked per grid cell by matching standard deviations (eqs. 11-12), or taken from
//      the dominant prototype past `threshold` (§4.5), continuously in the points; the coarsest
//      `blended_levels` levels are blended instead, their finest `restored_levels` energy-restored;
//   5. the pyramid is collapsed in the neutral's geometry and post-warped to the points (the exact inverse
//      of the alignment warp, Lanczos-4); colour: half-size chroma blended with the lowpass's weights.
//      Multilayer first scales each cell's finest layer by the gain that gives back what that resampling
//      takes of the finest band at the phases the map reads there (post_warp_gain.h): 1 at whole pixels.
// Method "blendshape" (Zhang et al.): the same weights blend every layer, then the same post-warp.
// Output: H by W by C float32 (the model's size and channels), or Blender's RGBA layout.
// Errors: InvalidArgument for points of the wrong count or shape, non-finite or far outside the frame
// (points.h), and for options out of range.
// Cost: about 25 ms a frame at 1024² RGB from 22 prototypes on one core (synthesis_bench).
// Why each step is as it is, and what each choice measured: docs/design-notes.md, "Synthesis".
#pragma once

#include <facesynth/model.h>
#include <facesynth/post_warp_gain.h>
#include <facesynth/uv_maps.h>
#include <facesynth/region_weights.h>
#include <facesynth/synthesis_options.h>
#include <facesynth/warp.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <opencv2/core.hpp>

namespace facesynth {

constexpr double kDefaultFeatherCells = 1.5;

class Synthesizer {
 public:
  // Precomputes what does not depend on the points: the feathered region maps per cell (for the default
  // rim; another rim's on first use) and, per level, the cell covariances of the prototypes (P² / 2 products
  // per pixel: loading a 1024² model of 11 prototypes takes 0.35 s in all, this included).
  // feather_cells > 0: the σ of the region maps' feathering, in grid cells.
  explicit Synthesizer(std::shared_ptr<const Model> model, double feather_cells = kDefaultFeatherCells);

  const Model& model() const { return *model_; }

  // How far in from the face's border the outside's source shows through a synthesis (step 3: the rim's
  // cells plus 2σ of the feathering, where the outside's weight has fallen to about 2 %), in pixels of the
  // neutral's frame, for options' rim. Inside it a prototype synthesised at its own points comes back as
  // itself (evaluate_in_sample's inside scores); by default the band keeps the neutral's silhouette.
  int neutral_band_pixels(const SynthesisOptions& options = {}) const;

  // Region weights synthesis uses for `points`, steps 1-2: R by m. Points: N by model().point_dimensions() —
  // photos N by 2 in image coordinates, UV maps (uv_analysis.h) N by 3 in the mesh's local frame, where
  // step 1 does not apply.
  Eigen::MatrixXd weights(const Eigen::MatrixXd& points, const SynthesisOptions& options = {}) const;

  // The expression at `points` (as weights() takes them, the model's point layout): out is H by W by C
  // CV_32F (the neutral's size and channels). UV maps skip the post-warp (step 5): they are in the
  // mesh's geometry already; instead their gutters are padded from the islands' borders (uv_maps.h
  // GutterPadding, 3 texels) and they are stitched along the model's seams (SeamStitcher, within half a grid
  // cell of each seam, at least 1.5 texels). A preallocated `out` of that size and type is written in
  // place. Thread-safe: any number of threads may synthesise from one Synthesizer. Each call also spreads
  // its own work over OpenCV's thread pool (cv::setNumThreads; bands of rows for the layer sums and the
  // collapse, the warp map and the resampling): one core gives the same result, only slower.
  void synthesize(const Eigen::MatrixXd& points, const SynthesisOptions& options, cv::Mat& out) const;

 private:
  struct State;  // what the constructor precomputes, and the caches first uses fill (synthesis.cpp)
  std::shared_ptr<const Model> model_;
  std::shared_ptr<State> state_;
};

// Where the post-warp to `points` (N by 2, as synthesize takes them) moves positions of the neutral's frame
// (M by 2 in, M by 2 out): alignment_warp_positions, the forward map the post-warp inverts. A renderer that
// shows synthesize's post_warp = false texture on a mesh whose vertices it moves there puts the features where
// the post-warp would, resampling the pixels once instead of twice.
Points post_warp_positions(const Model& model, const Points& points, const Points& positions);

}  // namespace facesynth
