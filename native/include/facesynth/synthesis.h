// Online synthesis (paper §4.2-4.5, Fig. 1 right): new feature points in, the expression image out.
//
//   1. Head motion: a similarity fit of the new points to the neutral's removes it; the rest is expression.
//   2. Weights: per region, eq. (10) (region_weights.h), then soft-thresholded, w_i' ∝ max(0, w_i − floor)
//      with floor `weight_floor` (0.02): the regulariser that makes eq. 10 unique leaves many weights of a
//      percent or less, each costing a full pass over a prototype's layers when blending; the soft
//      threshold (unlike a hard one) keeps the weights continuous in the points (the floor is capped at
//      half the region's largest weight, so that one always survives). UV maps anchor the ridge at the
//      neutral (RegionWeightOptions::anchor), so ties go to the neutral.
//   3. Lowest band (the lowpass layer, model.h): blended per pixel with W_i(x) = Σ_R f_R(x) w_i^R, where f_R
//      are the region maps feathered by a Gaussian of `feather_cells` cells and normalised to sum to one,
//      so region borders never show (eq. 9). Regions are unions of grid cells, so f_R is computed per cell
//      and interpolated linearly between cell centres (a Gaussian of 1.5 cells is smooth at that scale).
//      The face's rim (not in the paper; photos only): face cells within `rim_fraction` (0.07) of the face's size
//      (√ of the face mask's area, rounded to whole cells: 2 cells on the sample stills and yalefaces at
//      the default grid) from the outside count as outside, so the neutral alone gives the silhouette —
//      jaw line, cheeks against the background, hairline. Why: alignment matches the feature points, not
//      the silhouette a turned head shows, and the prototypes' jaw lines lie up to 30 px apart after it;
//      blended, they left a grey ghost of background across the cheek (sample stills, held-out laugh). The
//      post-warp then moves the neutral's silhouette to the new points. Cost: at a prototype's own points the
//      rim and the outside are the neutral's, not the prototype's — in-sample face SSIM 0.86-0.95 on the five
//      real sets against 0.985-0.997 inside the band (evaluate_in_sample).
//      `outside` = OutsideSource::dominant hands them instead to the prototype that dominates the whole face
//      (the mean of its region weights past `threshold`, through the maximum-effect switch), so a prototype
//      synthesised at its own points comes back whole: in-sample face SSIM 0.976-0.997 on the five sets,
//      detail 0.95-0.98, both methods; leave-one-out, where a held-out face seldom has one prototype
//      dominating, SSIM within 0.002 of the default. Not the default because the way there dissolves two
//      silhouettes: while the dominant share rises (its mean weight 0.60-0.70) the neutral's and the
//      prototype's hair, ears and collar show through each other — for a tenth of the way from franck's
//      neutral to his laugh, around 65 % of it. Where the post-warp moves the head and reads past the frame,
//      it extends the neutral's frame edge for the dominant share (remap_planes with FrameEdges), not the
//      prototype's: a laugh's aligned top edge is hair, which rose above his moved head as a plume; and the
//      prototypes' colours are equalised on the face only (align_to_neutral: the skin's curves had turned
//      his blue background cyan).
//   4. High bands (the high-pass layer and every level's layer): per grid cell k of region R, the expected
//      deviations Sigma_f = Σ_i w_i^R σ(P_i^f, k) (eq. 11) are matched by each prototype's σ(P_i^f, k) over
//      the layer's orientations jointly, d_i = Σ_f |Sigma_f − σ_i^f| / Σ_f Sigma_f, and the closest prototype's
//      layer is taken there (eq. 12). Orientations of a level are chosen together so a wrinkle is never
//      spliced from two prototypes. When the region's largest weight exceeds `threshold` (0.65, §4.5) the
//      dominant prototype's layer is taken instead (maximum-effect enhancement).
//      Temporal stability rule: both choices are made continuous — the match is a softmin with temperature
//      `selection_softness` (relative σ distance; ≈ argmin away from near-ties) and the threshold switch a
//      smoothstep `threshold_softness` wide — so a smooth path of points gives a smooth sequence of images,
//      with no frame depending on the one before. Neighbouring cells cross-fade over the half-cell around their
//      border (a C1 ramp), so tiles show no blocks. Outside the face the outside's source (step 3) is taken.
//      Spatial coherence (not in the paper): the relative distances are averaged over the face cells within
//      `selection_smoothing` cells (default 2, a 5 by 5 neighbourhood) before the softmin, so neighbours pick
//      the same prototype unless the match clearly differs. Per-cell choices spliced misaligned strong edges
//      (a nose ridge on 3-D scans) into visible steps; averaged, the splices are rare (leave-one-out on
//      yalefaces subject01: detail ratio 0.85 -> 0.89, SSIM and blurred SSIM within 0.002).
//   4b. Energy-restored blending of mid levels (not in the paper; the default): the pyramid's coarsest
//      `blended_levels` levels are blended like the lowpass instead of picked, and the finest
//      `restored_levels` of those are then scaled, per face cell, up to the deviation eq. 11 expects,
//      gain(k) = clamp(Sigma(k) / σ_blend(k), 1, restore_limit), with Sigma(k) = Σ_i W_i(k) s_i(k), s_i the
//      RMS of prototype i's level (luminance) and σ_blend(k)² = Σ_ij W_i(k) W_j(k) C_ij(k) from the cell
//      covariances C of the prototypes' levels (precomputed, smoothed over a Gaussian of one cell, so the
//      gain costs no pass over pixels); the gain scales the cell's blend weights, so it is interpolated like
//      them and applies to every channel. Why: any detail that is not
//      aligned with the truth lowers SSIM (its structure term falls with the added uncorrelated variance),
//      and tiles picked from other expressions are exactly that at the mid levels, where the shading of
//      folds lives; a blend keeps what the prototypes share, and the gain gives back the contrast averaging
//      took. The high-pass residual (pores, fine creases) stays picked by eq. 12. Leave-one-out on yalefaces
//      01/02/05 (SSIM gap to blend shape / blurred SSIM difference / detail ratio): the paper's setting
//      (blended_levels 0) 0.025-0.028 / -0.011..-0.012 / 0.86-0.91; the default 0.011-0.015 /
//      -0.001..-0.003 / 0.86-0.90 (blend shape's detail ratio 0.72-0.74). On stock-emotions-a (1024 by 1280,
//      skin texture that no alignment lines up) the gap stays 0.029 and blurred SSIM -0.008 (paper: -0.012).
//      The paper's setting: blended_levels = 0, restored_levels = 0.
//   All layers of one size are added row by row together (each row of the sums stays in cache). The per-cell
//   weights are interpolated separably: each grid row's weights along the width are built once, and a pixel
//   row blends the two grid rows around it, so only the prototypes those use are read.
//   5. The layers are summed (the pyramid collapsed: collapse is linear) in the neutral geometry — each row of
//      a size's sum written from the upsampled sum below, then its layers added — and the result is
//      post-warped to the new points through the exact inverse of the warp that would align a prototype
//      with those points (alignment.h post_warp_bands), head pose included, resampled once with Lanczos-4:
//      a prototype synthesised at its own points comes back from where alignment took it.
//
// Method "blendshape" (Zhang et al.): the same per-pixel weights W_i(x) blend every layer — i.e. the whole
// aligned images — then the same post-warp.
// Colour (model.h, colour.h): the layers hold the luminance; the chroma, at half size, is blended with the
// lowpass's weights W_i(x) by both methods and post-warped at half size through the 2 by 2 means of the
// same map, then upsampled and recombined. So detail (a luminance signal) never shifts hue, and a colour
// frame reads and resamples 1.5 planes, not 3 (1024² from 22 prototypes, one core: 36 -> 26 ms).
#pragma once

#include <facesynth/model.h>
#include <facesynth/uv_maps.h>
#include <facesynth/region_weights.h>
#include <facesynth/warp.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <opencv2/core.hpp>

namespace facesynth {

enum class SynthesisMethod { multilayer, blendshape };

// Who gives the outside of the face and its rim (step 3): always the neutral, or the prototype that
// dominates the whole face when one does.
enum class OutsideSource { neutral, dominant };

struct SynthesisOptions {
  SynthesisMethod method = SynthesisMethod::multilayer;
  double threshold = 0.65;           // maximum-effect enhancement (§4.5)
  double threshold_softness = 0.05;  // the switch ramps over [threshold - s, threshold + s]
  double selection_softness = 0.005; // softmin temperature of the σ match (relative σ distance)
  double candidate_weight = 0.0;     // σ-match candidates: prototypes with w_i >= this times the largest w
  int selection_smoothing = 2;       // σ distances averaged over cells this close (0: per cell, the paper)
  int blended_levels = 3;            // coarsest band levels blended like the lowpass (paper: 0; more than
                                     // the model's levels: all)
  int restored_levels = 2;           // of those, the finest this many energy-restored (step 4b; more: all)
  double restore_limit = 2.0;        // largest gain of the energy restoration (>= 1)
  bool post_warp = true;             // false: the expression texture in the neutral geometry (paper Fig. 7)
  OutsideSource outside = OutsideSource::neutral;  // step 3: neutral (no ghost between prototypes) or dominant
                                                   // (a prototype at its own points comes back whole)
  double weight_floor = 0.02;         // soft threshold of the region weights (step 2), in [0, 1)
  RegionWeightOptions weights;
};

// The defaults for a model's kind: photos SynthesisOptions{}; UV maps (uv_analysis.h) blend only the coarsest
// level (blended_levels 1, restored_levels 1). Why: step 4b blends mid levels because a tile picked from a
// photo's skin texture never lines up with the truth's and costs SSIM; UV maps are in correspondence, and
// the mid levels are where a mesh's wrinkles live — blended, out-of-phase wrinkles cancel (procedural test,
// uv_analysis_test: high-frequency energy 0.48 of the truth's blended and restored, 1.07 picked, coarse
// error alike).
SynthesisOptions recommended_synthesis_options(const Model& model);

constexpr double kPhotoRimFraction = 0.07;
constexpr double kDefaultFeatherCells = 1.5;

class Synthesizer {
 public:
  // Precomputes what does not depend on the points: the feathered region maps per cell and, per level, the
  // cell covariances of the prototypes (P² / 2 products per pixel: loading a 1024² model of 11 prototypes takes
  // 0.35 s in all, this included).
  // rim_fraction: step 3's rim, in [0, 0.5] of the face's size; unset: kPhotoRimFraction for photos (8 and
  // 16-bit prototypes), 0 for float maps (displacement in UV space has no silhouette against a background).
  explicit Synthesizer(std::shared_ptr<const Model> model, double feather_cells = kDefaultFeatherCells,
                       std::optional<double> rim_fraction = std::nullopt);

  const Model& model() const { return *model_; }

  // How far in from the face's border the outside's source shows through a synthesis (step 3: the rim's
  // cells plus 2σ of the feathering, where the outside's weight has fallen to about 2 %), in pixels of the
  // neutral's frame. Inside it a prototype synthesised at its own points comes back as itself
  // (evaluate_in_sample's inside scores); by default the band keeps the neutral's silhouette.
  int neutral_band_pixels() const { return neutral_band_pixels_; }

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
  std::shared_ptr<const Model> model_;
  std::vector<float> sigma_;                      // [cell][high sub-band][prototype]: σ(P_i^f, k)
  std::vector<cv::Size> sizes_;                   // the distinct layer sizes, smallest first
  std::vector<int> size_index_;                   // [layer]: its index in sizes_
  std::vector<cv::Mat> cell_feather_;             // [region + 1]: f_R per cell (last: outside the face), G by G CV_32F
  std::vector<std::vector<float>> covariance_;    // [layer][cell][packed i <= j]: smoothed cell covariances
                                                  // of the prototypes' luminance (levels only)
  std::shared_ptr<const GutterPadding> padding_;  // UV maps, else null
  std::shared_ptr<const SeamStitcher> stitcher_;  // UV maps with seams, else null
  int neutral_band_pixels_ = 0;
  // Photos: the neutral's planes' (and half chroma's) frame edges, which the post-warp extends where a dominant
  // prototype's would be hair (step 3); made on first use, so the default outside costs nothing.
  struct NeutralEdges;
  std::shared_ptr<NeutralEdges> neutral_edges_;
  const NeutralEdges& neutral_edges() const;
};

// Where the post-warp to `points` (N by 2, as synthesize takes them) moves positions of the neutral's frame
// (M by 2 in, M by 2 out): alignment_warp_positions, the forward map the post-warp inverts. A renderer that
// shows synthesize's post_warp = false texture on a mesh whose vertices it moves there puts the features where
// the post-warp would, resampling the pixels once instead of twice.
Points post_warp_positions(const Model& model, const Points& points, const Points& positions);

}  // namespace facesynth
