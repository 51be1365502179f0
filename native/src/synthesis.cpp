#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/synthesis.h>

#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <opencv2/imgproc.hpp>

#include "energy_restoring.h"
#include "layer_accumulation.h"
#include "post_warp_compensation.h"
#include "sigma_matched_pick.h"
#include "weights_shaping.h"

namespace facesynth {

using detail::blend_chroma;
using detail::blend_weights;
using detail::CellWeights;
using detail::cell_picks;
using detail::collapse_layers;
using detail::compensate_post_warp;
using detail::OutsideMix;
using detail::outside_mix;
using detail::restore_energy;
using detail::soft_threshold;

namespace {

// A UV map's gutter padding (GutterPadding): a bilinear read on an island's border reaches one texel out;
// three leave room for a renderer's filter footprint.
constexpr int kGutterPaddingTexels = 3;

// Which layers are picked per cell (eqs. 11-12) and each layer's per-cell weights: the feathered region
// weights `blended` (eq. 9) shared by the plainly blended layers, own ones for the picked layers and for the
// energy-restored ones (step 4b). own: L entries, some used; cell_weights: L pointers into own or to blended.
void choose_layer_weights(const Model& m, const std::vector<float>& sigma,
                          const std::vector<std::vector<float>>& covariance, const Eigen::MatrixXd& w,
                          const OutsideMix& outside, const CellWeights& blended, const SynthesisOptions& options,
                          std::vector<CellWeights>& own, std::vector<const CellWeights*>& cell_weights,
                          std::vector<bool>& tiles) {
  const int L = m.layout.layer_count(), prototypes = int(m.prototypes.size());
  // Counts beyond the model's levels mean all of them.
  const int blended_levels = std::min(options.blended_levels, m.layout.levels);
  const int restored_levels = std::min(options.restored_levels, blended_levels);
  const bool multilayer = options.method == SynthesisMethod::multilayer;
  own.assign(size_t(L), CellWeights{});
  cell_weights.assign(size_t(L), nullptr);
  tiles.assign(size_t(L), false);
  for (int g = 0; g < L; ++g) {
    tiles[size_t(g)] = multilayer && g < L - 1 - blended_levels;
    cell_weights[size_t(g)] = &own[size_t(g)];
    if (tiles[size_t(g)]) {
      own[size_t(g)] = cell_picks(m, sigma, w, outside, g, options);
    } else if (multilayer && g < L - 1 - blended_levels + restored_levels) {
      own[size_t(g)] = blended;
      restore_energy(covariance[size_t(g)], size_t(prototypes), options.restore_limit, own[size_t(g)]);
    } else {
      cell_weights[size_t(g)] = &blended;
    }
  }
}

}  // namespace

// What a Synthesizer precomputes from its model, and the caches first uses fill (each behind its own lock:
// any number of threads synthesise from one Synthesizer).
struct Synthesizer::State {
  State(const Model& model, double feather_cells);

  // The region maps f_R per cell (last: outside the face), G by G CV_32F, feathered: per rim width in cells.
  struct Feathering {
    std::vector<cv::Mat> maps;  // [region + 1]
    int band_pixels = 0;        // neutral_band_pixels for this rim
  };
  int rim_cells(const SynthesisOptions& options) const;
  Feathering make_feathering(int rim_cells) const;
  const Feathering& feathering(const SynthesisOptions& options) const;
  // Photos: the neutral's planes' (and half chroma's) frame edges, which the post-warp extends where a
  // dominant prototype's would be hair (step 3); made on first use, so the default outside costs nothing.
  struct NeutralEdges {
    std::once_flag made;
    FrameEdges planes, half_planes;
  };
  const NeutralEdges& neutral_edges() const;
  // Step 5: `full` (C planes in the neutral's geometry) and colour's half-size `chroma` warped through `map`.
  void post_warp(const BandedWarpMap& map, double outside_share, const std::vector<cv::Mat>& full,
                 const std::vector<cv::Mat>* chroma, cv::Mat& warped_luma, std::vector<cv::Mat>& warped_chroma,
                 cv::Mat& out) const;

  const Model& m;
  const double feather_cells;
  std::vector<float> sigma;                      // [cell][high sub-band][prototype]: σ(P_i^f, k)
  std::vector<cv::Size> sizes;                   // the distinct layer sizes, smallest first
  std::vector<int> size_index;                   // [layer]: its index in sizes
  double face_px = 0, cell_px = 1;  // the face's size (√ of its mask's area) and a grid cell's, in pixels
  std::vector<std::vector<float>> covariance;    // [layer][cell][packed i <= j]: smoothed cell covariances
                                                 // of the prototypes' luminance (levels only)
  std::vector<PostWarpGain> post_warp_gains;     // [prototype]: photos with one layer plane, else empty
  std::shared_ptr<const GutterPadding> padding;  // UV maps, else null
  std::shared_ptr<const SeamStitcher> stitcher;  // UV maps with seams, else null
  mutable std::mutex feathering_mutex;
  mutable std::map<int, std::unique_ptr<const Feathering>> feathering_by_rim_cells;  // node-based: references stay valid
  mutable NeutralEdges edges;
};

Synthesizer::State::State(const Model& model, double feather_cells_) : m(model), feather_cells(feather_cells_) {
  // σ of every high sub-band, laid out [cell][sub-band][prototype] so a cell's match reads one block.
  const int cells = m.grid * m.grid, bands = m.layout.subband_count() - 1, count = int(m.prototypes.size());
  sigma.resize(size_t(cells) * size_t(bands) * size_t(count));
  for (int k = 0; k < cells; ++k)
    for (int f = 0; f < bands; ++f)
      for (int i = 0; i < count; ++i)
        sigma[(size_t(k) * size_t(bands) + size_t(f)) * size_t(count) + size_t(i)] =
            m.prototypes[size_t(i)].sigma[size_t(f)].at<float>(k);
  // The distinct layer sizes, smallest first: the collapse runs through them.
  for (int g = 0; g < m.layout.layer_count(); ++g) sizes.push_back(m.layout.layer_size(g));
  std::sort(sizes.begin(), sizes.end(), [](cv::Size a, cv::Size b) { return a.area() < b.area(); });
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  for (int g = 0; g < m.layout.layer_count(); ++g)
    size_index.push_back(int(std::find(sizes.begin(), sizes.end(), m.layout.layer_size(g)) - sizes.begin()));
  // Per level (not the high-pass residual or the lowpass) the cell covariances energy restoration reads.
  const int L = m.layout.layer_count();
  covariance.resize(size_t(L));
  for (int g = 1; g < L - 1; ++g) covariance[size_t(g)] = detail::cell_covariances(m, g);
  if (m.kind == ModelKind::photo && m.layer_planes() == 1) post_warp_gains = detail::post_warp_gains(m);
  // The face's size (√ of its mask's area) and a cell's, in pixels: a rim fraction's width in cells.
  face_px = std::sqrt(double(cv::countNonZero(m.face_mask)));
  cell_px = std::sqrt(double(m.image_size.area())) / m.grid;
  if (m.kind == ModelKind::uv_map) {
    padding = std::make_shared<const GutterPadding>(m.face_mask, kGutterPaddingTexels);
    if (m.seams.rows() > 0)
      stitcher = std::make_shared<const SeamStitcher>(m.seams, m.face_mask,
                                                       std::max(1.5, 0.5 * m.image_size.width / double(m.grid)));
  }
}

int Synthesizer::State::rim_cells(const SynthesisOptions& options) const {
  const double rim_fraction = options.rim_fraction.value_or(m.source_depth == CV_32F ? 0.0 : kPhotoRimFraction);
  check_option(synthesis_option_fields(), "rim_fraction", rim_fraction);
  return int(std::lround(rim_fraction * face_px / cell_px));
}


Synthesizer::State::Feathering Synthesizer::State::make_feathering(int rim_cells) const {
  // The region maps f_R at cell resolution (plus outside the face), feathered by a Gaussian and normalised
  // to sum to one: interpolated linearly between cell centres, they give the blend weights W_i(x).
  const int regions = m.segmentation.region_count;
  cv::Mat cell_labels = m.segmentation.cell_labels.reshape(1, m.grid), total = cv::Mat::zeros(m.grid, m.grid, CV_32F);
  cv::Mat outside;
  cv::compare(cell_labels, -1, outside, cv::CMP_EQ);
  // The rim (step 3 of synthesis.h): face cells this close to the outside count as outside.
  Feathering feathering;
  feathering.band_pixels = int(std::lround((rim_cells + 2 * feather_cells) * cell_px));
  if (rim_cells > 0)
    cv::dilate(outside, outside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * rim_cells + 1, 2 * rim_cells + 1)));
  for (int r = 0; r <= regions; ++r) {
    cv::Mat indicator;
    if (r < regions) {
      cv::compare(cell_labels, r, indicator, cv::CMP_EQ);
      indicator.setTo(0, outside);
    } else {
      indicator = outside;  // convertTo below makes a float copy
    }
    indicator.convertTo(indicator, CV_32F, 1.0 / 255);
    cv::GaussianBlur(indicator, indicator, cv::Size(0, 0), feather_cells, 0, cv::BORDER_REPLICATE);
    total += indicator;
    feathering.maps.push_back(indicator);
  }
  for (cv::Mat& map : feathering.maps) map /= total;
  return feathering;
}

const Synthesizer::State::Feathering& Synthesizer::State::feathering(const SynthesisOptions& options) const {
  const int cells = rim_cells(options);
  const std::lock_guard<std::mutex> lock(feathering_mutex);
  std::unique_ptr<const Feathering>& entry = feathering_by_rim_cells[cells];
  if (!entry) entry = std::make_unique<const Feathering>(make_feathering(cells));
  return *entry;
}

const Synthesizer::State::NeutralEdges& Synthesizer::State::neutral_edges() const {
  std::call_once(edges.made, [this] {
  cv::Mat neutral;
  m.neutral_image.convertTo(neutral, CV_32F);
  std::vector<cv::Mat> planes, half;
  if (m.channels == 3 && m.layer_planes() == 1) {  // colour: luminance and half-size chroma, as synthesised
    planes.resize(1);
    split_luma_chroma(neutral, planes[0], half);
    edges.half_planes = frame_edges(half);
  } else {
    cv::split(neutral, planes);
  }
  edges.planes = frame_edges(planes);
  });
  return edges;
}

void Synthesizer::State::post_warp(const BandedWarpMap& map, double outside_share, const std::vector<cv::Mat>& full,
                                   const std::vector<cv::Mat>* chroma, cv::Mat& warped_luma,
                                   std::vector<cv::Mat>& warped_chroma, cv::Mat& out) const {
  // Resampled once, straight from the planes (in place when `out` is preallocated), each band of the warp
  // map made just before it is used; colour's chroma at half size through the same map's 2 by 2 means.
  // Past the frame's edge, where the post-warp uncovers it, the outside's source is extended: the neutral's
  // edge for its share (step 3), not a dominant prototype's hair (a laugh moved down grew a plume above the
  // head from it).
  const auto extended_edges = [&](const std::vector<cv::Mat>& planes, bool half) {
    const FrameEdges own_edges = frame_edges(planes);
    if (outside_share == 0) return own_edges;
    const NeutralEdges& neutral = neutral_edges();
    return mix_frame_edges(own_edges, half ? neutral.half_planes : neutral.planes, outside_share);
  };
  if (!chroma) {
    std::vector<cv::Mat> no_half_targets;
    remap_planes(full, {}, map, extended_edges(full, false), FrameEdges{}, out, no_half_targets);
    return;
  }
  remap_planes(full, *chroma, map, extended_edges(full, false), extended_edges(*chroma, true), warped_luma,
               warped_chroma);
  merge_luma_chroma(warped_luma, warped_chroma, out);
}


Synthesizer::Synthesizer(std::shared_ptr<const Model> model, double feather_cells) : model_(std::move(model)) {
  if (!model_) throw InvalidArgument("synthesizer: no model");
  if (!(feather_cells > 0)) throw InvalidArgument("synthesizer: feather_cells must be > 0");
  state_ = std::make_shared<State>(*model_, feather_cells);
  state_->feathering(SynthesisOptions{});  // the default rim's, made now
}

int Synthesizer::neutral_band_pixels(const SynthesisOptions& options) const {
  return state_->feathering(options).band_pixels;
}

Eigen::MatrixXd Synthesizer::weights(const Eigen::MatrixXd& points, const SynthesisOptions& options) const {
  const Model& m = *model_;
  if (points.rows() != m.point_count() || points.cols() != m.point_dimensions())
    throw InvalidArgument("synthesis: " + std::to_string(points.rows()) + " by " + std::to_string(points.cols()) +
                          " points given, the model has " + std::to_string(m.point_count()) + " (a " +
                          m.description() + ": it takes " + std::to_string(m.point_count()) + " by " +
                          std::to_string(m.point_dimensions()) + ")");
  check_finite(points, "synthesis points");
  if (m.kind != ModelKind::uv_map) check_near_frame(points, m.image_size.width, m.image_size.height, "synthesis points");
  check_synthesis_options(options);
  std::vector<Eigen::MatrixXd> prototype_points;
  Eigen::MatrixXd w;
  if (m.kind == ModelKind::uv_map) {
    // The mesh's local frame: no head motion to remove. Ties go to the neutral: a mesh's expressions often
    // act on one part of the face only, and leave the rest where the neutral has it.
    for (const ModelPrototype& p : m.prototypes) prototype_points.push_back(p.positions);
    RegionWeightOptions weight_options = options.weights;
    if (weight_options.anchor < 0) weight_options.anchor = m.neutral_index;
    w = region_weights(points, prototype_points, m.segmentation.region_points, weight_options);
  } else {
    const Points given = points;
    const Points head_free = apply_similarity(fit_similarity(given, m.neutral_points), given);
    for (const ModelPrototype& p : m.prototypes) prototype_points.push_back(p.aligned_points);
    w = region_weights(Eigen::MatrixXd(head_free), prototype_points, m.segmentation.region_points, options.weights);
  }
  for (Eigen::Index r = 0; r < w.rows(); ++r) soft_threshold(w.row(r), options.weight_floor);
  return w;
}

void Synthesizer::synthesize(const Eigen::MatrixXd& points, const SynthesisOptions& options, cv::Mat& out) const {
  const Model& m = *model_;
  check_synthesis_options(options);
  const Eigen::MatrixXd w = weights(points, options);
  // C: the planes the pyramid's layers hold (colour: the luminance alone, its chroma blended beside; a
  // vector map: its components).
  const int C = m.layer_planes();
  const bool colour = m.channels == 3 && C == 1;
  const OutsideMix outside = outside_mix(m, w, options);
  const CellWeights blended = blend_weights(m, state_->feathering(options).maps, w, outside);
  std::vector<CellWeights> own;  // layers plainly blended share `blended`; picked and restored ones own theirs
  std::vector<const CellWeights*> cell_weights;
  std::vector<bool> tiles;
  choose_layer_weights(m, state_->sigma, state_->covariance, w, outside, blended, options, own, cell_weights, tiles);
  const bool warped = options.post_warp && m.kind != ModelKind::uv_map;  // a UV map is in its own geometry
  std::optional<BandedWarpMap> map;
  if (warped) map.emplace(post_warp_bands(Points(points), m.neutral_points, m.image_size, m.options.alignment));
  if (warped && options.method == SynthesisMethod::multilayer && options.compensate_post_warp &&
      !state_->post_warp_gains.empty()) {
    if (cell_weights[0] != &own[0]) own[0] = *cell_weights[0], cell_weights[0] = &own[0];
    const int stride = std::clamp(int(state_->cell_px / 2), 1, 8);
    compensate_post_warp(m, *map, state_->post_warp_gains, stride, own[0]);
  }
  thread_local detail::Workspace work;
  collapse_layers(m, state_->sizes, state_->size_index, cell_weights, tiles, work);
  std::vector<cv::Mat>& full = work.planes.back();
  if (colour) blend_chroma(m, blended, work.chroma);

  if (!warped) {
    if (colour) merge_luma_chroma(full[0], work.chroma, out);
    else if (C == 1) full[0].copyTo(out);
    else cv::merge(full, out);
    if (state_->padding) state_->padding->pad(out);  // first: the stitch reads the seams' borders as a renderer does
    if (state_->stitcher) state_->stitcher->stitch(out);
    return;
  }
  state_->post_warp(*map, outside.share, full, colour ? &work.chroma : nullptr, work.warped_luma, work.warped_chroma, out);
}

Points post_warp_positions(const Model& model, const Points& points, const Points& positions) {
  if (points.rows() != model.point_count() || points.cols() != 2)
    throw InvalidArgument("post_warp_positions: points must be " + std::to_string(model.point_count()) + " by 2");
  check_finite(points, "post-warp points");
  check_near_frame(points, model.image_size.width, model.image_size.height, "post-warp points");
  return alignment_warp_positions(points, model.neutral_points, model.image_size, model.options.alignment, positions);
}

}  // namespace facesynth
