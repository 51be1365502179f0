#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/synthesis.h>

#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <opencv2/imgproc.hpp>

#include "cpu_features.h"

namespace facesynth {
namespace {

// σ of the Gaussian, in cells, over which energy restoration (synthesis.h, step 4b) measures deviations.
constexpr double kEnvelopeCells = 1.0;
// Soft threshold of the blend weights per cell (blend_weights).
constexpr double kCellWeightFloor = 0.01;

// Soft threshold (synthesis.h, step 2): max(0, v - floor) renormalised to sum to one, the floor capped at
// half the largest value so that one always survives; continuous in the values, unlike a hard cut.
void soft_threshold(Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> values, double floor) {
  const double capped = std::min(floor, 0.5 * values.maxCoeff());
  const Eigen::RowVectorXd kept = (values.array() - capped).max(0.0);
  values = kept / kept.sum();
}

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// The maximum-effect switch (§4.5): 0 below threshold - softness, 1 above threshold + softness, C1 between.
double dominance(double largest, const SynthesisOptions& options) {
  return smoothstep((largest - (options.threshold - options.threshold_softness)) /
                    std::max(2 * options.threshold_softness, 1e-9));
}

// Step 3's outside of the face and its rim (SynthesisOptions::outside): the neutral's, or a share of the
// prototype that dominates the whole face (its region weights' mean past the threshold, through the
// maximum-effect switch) with the neutral's for the rest. Why the neutral's by default: after alignment the
// prototypes' silhouettes lie apart, and on the way to a dominant prototype (its share 0 -> 1 while its mean
// weight crosses 0.60-0.70) the two dissolve into each other — franck's laugh, reached from the neutral,
// shows a see-through second head of hair and ear for a tenth of the way. At its own points the share is 1,
// and the prototype comes back whole (in-sample face SSIM 0.976-0.997 on the five sets, 0.86-0.95 with the
// neutral's rim).
struct OutsideMix {
  int dominant;
  double share;  // of the dominant prototype; the neutral has the rest
};
OutsideMix outside_mix(const Model& m, const Eigen::MatrixXd& w, const SynthesisOptions& options) {
  if (options.outside == OutsideSource::neutral) return {m.neutral_index, 0.0};
  Eigen::Index dominant;
  const double largest = w.colwise().mean().maxCoeff(&dominant);
  return {int(dominant), dominant == m.neutral_index ? 0.0 : dominance(largest, options)};
}

// Weight of the next cell at position u (cell units, centres at integers): flat over the middle half of a
// cell, a C1 ramp over the half around its border — short cross-fades, so two tiles' details are averaged
// (and lose contrast) over a quarter of the area only, yet no border shows.
double cell_ramp(double u, int cells) {
  if (u <= 0 || u >= cells - 1) return 0.0;
  return smoothstep((u - std::floor(u) - 0.25) / 0.5);
}

// One contribution to a cell: prototype index and weight.
struct Pick {
  int prototype;
  float weight;
};

// Per grid cell, the prototypes a layer takes there and their weights: for a picked layer its tiles, for a
// blended one the feathered region weights W_i(k) (times the energy gain when restored). Flat — all cells'
// picks in one array, cell k's at [first[k], first[k + 1]) — so a frame's weights cost a few allocations,
// not one per cell and layer. Cells are appended in order: add() their picks, then close_cell().
class CellWeights {
 public:
  template <typename P>
  struct Range {
    P* first;
    P* last;
    P* begin() const { return first; }
    P* end() const { return last; }
  };
  CellWeights() = default;
  explicit CellWeights(size_t cells) { first_.reserve(cells + 1); }
  void add(int prototype, float weight) { picks_.push_back({prototype, weight}); }
  void close_cell() { first_.push_back(picks_.size()); }
  size_t size() const { return first_.size() - 1; }
  Range<Pick> operator[](size_t k) { return {picks_.data() + first_[k], picks_.data() + first_[k + 1]}; }
  Range<const Pick> operator[](size_t k) const { return {picks_.data() + first_[k], picks_.data() + first_[k + 1]}; }

 private:
  std::vector<size_t> first_{0};
  std::vector<Pick> picks_;
};

// Per grid cell of a high layer g (0 .. L-2), the tiles to take (eq. 11-12, §4.5 and the stability rule of
// synthesis.h): a softmin over the σ distance of the candidates, blended with the dominant prototype.
// sigma: [cell][sub-band f][prototype] (Synthesizer::sigma_), contiguous per cell; outside: the face's
// outside and rim (outside_mix).
CellWeights cell_picks(const Model& m, const std::vector<float>& sigma, const Eigen::MatrixXd& w,
                       const OutsideMix& outside, int g, const SynthesisOptions& options) {
  const int G = m.grid, prototypes = int(m.prototypes.size()), per_layer = m.layout.orientations;
  const size_t P = static_cast<size_t>(prototypes);
  const size_t bands = sigma.size() / size_t(G * G) / P;
  // Pass 1, per face cell: the σ distance of every prototype over this layer's orientations (sub-bands
  // g*K .. g*K+K-1), relative to the expected σ: r_i(k) = Σ_f |Sigma_f - σ_i^f| / Σ_f Sigma_f.
  std::vector<double> relative(size_t(G * G) * P, 0.0);
  for (int k = 0; k < G * G; ++k) {
    const int region = m.segmentation.cell_labels.at<int>(k);
    if (region < 0) continue;
    double* r = relative.data() + size_t(k) * P;
    double expected_total = 1e-12;
    for (int o = 0; o < per_layer; ++o) {
      const float* s = sigma.data() + (size_t(k) * bands + size_t(g * per_layer + o)) * P;
      double expected = 0;
      for (int i = 0; i < prototypes; ++i) expected += w(region, i) * s[i];
      expected_total += expected;
      for (int i = 0; i < prototypes; ++i) r[i] += std::abs(expected - s[i]);
    }
    for (int i = 0; i < prototypes; ++i) r[i] /= expected_total;
  }
  // Pass 2: the distances averaged over the face cells within `selection_smoothing` cells, so neighbours
  // tend to pick the same prototype (fewer tile borders where different details meet), then the softmin.
  const int radius = std::max(0, options.selection_smoothing);
  CellWeights picks(size_t(G * G));
  std::vector<double> mix(P), distance(P);
  std::vector<Pick> chosen;
  for (int k = 0; k < G * G; ++k) {
    const int region = m.segmentation.cell_labels.at<int>(k);
    if (region < 0) {
      if (outside.share < 1) picks.add(m.neutral_index, float(1 - outside.share));
      if (outside.share > 0) picks.add(outside.dominant, float(outside.share));
      picks.close_cell();
      continue;
    }
    std::fill(distance.begin(), distance.end(), 0.0);
    int neighbours = 0;
    const int row = k / G, column = k % G;
    for (int y = std::max(0, row - radius); y <= std::min(G - 1, row + radius); ++y)
      for (int x = std::max(0, column - radius); x <= std::min(G - 1, column + radius); ++x) {
        if (m.segmentation.cell_labels.at<int>(y * G + x) < 0) continue;
        const double* r = relative.data() + size_t(y * G + x) * P;
        for (size_t i = 0; i < P; ++i) distance[i] += r[i];
        ++neighbours;
      }
    for (double& d : distance) d /= neighbours;
    // Candidates: the prototypes that take part in the region's expression (weight at least
    // `candidate_weight` of the largest), so a tile never comes from an unrelated expression.
    Eigen::Index dominant;
    const double largest = w.row(region).maxCoeff(&dominant);
    const auto candidate = [&](int i) { return w(region, i) >= options.candidate_weight * largest; };
    double closest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < prototypes; ++i)
      if (candidate(i)) closest = std::min(closest, distance[size_t(i)]);
    double sum = 0;
    for (int i = 0; i < prototypes; ++i) {
      // exp(-40) is far below the 1e-3 a pick needs: skip the call.
      const double exponent = (distance[size_t(i)] - closest) / options.selection_softness;
      mix[size_t(i)] = candidate(i) && exponent < 40 ? std::exp(-exponent) : 0.0;
      sum += mix[size_t(i)];
    }
    const double beta = dominance(largest, options);
    for (double& value : mix) value = value / sum * (1 - beta);
    mix[size_t(dominant)] += beta;
    chosen.clear();
    for (int i = 0; i < prototypes; ++i)
      if (mix[size_t(i)] > 1e-3) chosen.push_back({i, float(mix[size_t(i)])});
    float kept = 0;
    for (const Pick& p : chosen) kept += p.weight;
    for (const Pick& p : chosen) picks.add(p.prototype, p.weight / kept);
    picks.close_cell();
  }
  return picks;
}

// Where each pixel of an axis `pixels` long falls among `cells` grid cells: the cell before it (centres at
// integers) and the cross-fade weight of the next one.
struct AxisPlan {
  std::vector<int> cell;
  std::vector<float> ramp;
};

// tiles: the C1 cross-fade of picked tiles (cell_ramp); otherwise linear, for weights that are themselves
// smooth across cells (feathered region weights), so they are interpolated without plateaus.
AxisPlan axis_plan(int pixels, int cells, bool tiles) {
  AxisPlan plan{std::vector<int>(size_t(pixels)), std::vector<float>(size_t(pixels))};
  for (int x = 0; x < pixels; ++x) {
    const double u = (x + 0.5) * cells / pixels - 0.5;
    plan.cell[size_t(x)] = std::clamp(int(std::floor(u)), 0, cells - 1);
    plan.ramp[size_t(x)] = float(tiles ? cell_ramp(u, cells) : (u <= 0 || u >= cells - 1 ? 0.0 : u - std::floor(u)));
  }
  return plan;
}

// The inner loop of the detail synthesis, over float16 layers: a portable build, and an AVX2 + F16C one
// (8 lanes, float16 to float in hardware) chosen once from what the CPU supports (cpu_features.h).
namespace portable {
// dst[x] += (above[x] + t (below[x] - above[x])) src[x]: one prototype's layer along a row, its weight
// interpolated between the rows of weights of the cell rows above and below.
void add_weighted(float* dst, const cv::float16_t* src, const float* above, const float* below, float t, int n,
                  const cv::float16_t*) {
  for (int x = 0; x < n; ++x) dst[x] += (above[x] + t * (below[x] - above[x])) * float(src[x]);
}
}  // namespace portable

#if FACESYNTH_X86_SIMD
namespace avx2 {
__attribute__((target("avx2,f16c"))) inline __m256 load_half(const cv::float16_t* p) {
  return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));  // IEEE half, as cv::float16_t
}
__attribute__((target("avx2,f16c"))) void add_weighted(float* dst, const cv::float16_t* src, const float* above,
                                                        const float* below, float t, int n,
                                                        const cv::float16_t* prefetch) {
  const __m256 t8 = _mm256_set1_ps(t);
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    // The next row of this layer is read next: its spans are short, so the hardware prefetcher would not
    // have it in time (the loop is bound by memory latency without this).
    if (prefetch && x % 32 == 0) _mm_prefetch(reinterpret_cast<const char*>(prefetch + x), _MM_HINT_T0);
    const __m256 a = _mm256_loadu_ps(above + x);
    const __m256 weight = _mm256_add_ps(a, _mm256_mul_ps(t8, _mm256_sub_ps(_mm256_loadu_ps(below + x), a)));
    _mm256_storeu_ps(dst + x, _mm256_add_ps(_mm256_loadu_ps(dst + x), _mm256_mul_ps(weight, load_half(src + x))));
  }
  for (; x < n; ++x) dst[x] += (above[x] + t * (below[x] - above[x])) * float(src[x]);
}
}  // namespace avx2
#endif

struct Loops {
  void (*add_weighted)(float*, const cv::float16_t*, const float*, const float*, float, int,
                       const cv::float16_t* prefetch);
};

const Loops& loops() {
  static const Loops chosen{detail::fastest_build<decltype(Loops::add_weighted)>(
      portable::add_weighted, FACESYNTH_X86_BUILD(avx2::add_weighted))};
  return chosen;
}

const cv::float16_t* half_row(const cv::Mat& layer, int y) { return layer.ptr<cv::float16_t>(y); }


// One grid row's weights along a layer's rows: per prototype, the per-cell weights of that grid row
// interpolated across the columns (C1 cross-fade for tiles, linear for blends), over the span of columns
// where it is non-zero. Rows are full width and zero outside their span.
struct CellRowWeights {
  int grid_row = -1;
  std::vector<int> present;               // prototypes with a non-zero weight in this grid row
  std::vector<int> begin, end;            // [prototype]: the span
  std::vector<std::vector<float>> values;  // [prototype]: layer width
};

// What a WeightedLayer keeps between rows, reused from call to call by one thread: the weights of the two
// grid rows the current pixel rows lie between, and the union of their prototypes.
struct LayerScratch {
  CellRowWeights slots[2];
  std::vector<int> in_row;
  std::vector<char> seen;
};

// What a WeightedLayer reads of prototype p: planes (p.*member)[first + c], c < count, all of one size.
struct LayerSource {
  std::vector<cv::Mat> ModelPrototype::*member;
  int first, count;
  cv::Size size;
};
LayerSource pyramid_layer(const Model& m, int g) {
  return {&ModelPrototype::layers, g * m.layer_planes(), m.layer_planes(), m.layout.layer_size(g)};
}
LayerSource chroma_planes(const Model& m) { return {&ModelPrototype::chroma, 0, 2, chroma_size(m.image_size)}; }

// planes[c] += Σ_i W_i(x) source_{i,c}(x) (a pyramid layer g, or the chroma), one row at a time (so the rows of all layers of one
// size are added while the row is in cache), with W_i the interpolation of the per-cell weights between
// cell centres (C1 cross-fade for tiles, linear for blends). The interpolation is separable: a pixel row
// between grid rows r and r + 1 takes (1 - t) times grid row r's weights plus t times row r + 1's, so each
// grid row's weights along the width are built once (the pixel rows of a cell reuse them) and only the
// prototypes of those two grid rows (usually a few) are read, each over its span in one vectorised pass
// per channel.
class WeightedLayer {
 public:
  WeightedLayer(const Model& m, const LayerSource& source, const CellWeights& cells, bool tiles, LayerScratch& scratch)
      : m_(m), source_(source), cells_(cells), size_(source.size), rows_(axis_plan(size_.height, m.grid, tiles)),
        columns_(axis_plan(size_.width, m.grid, tiles)), s_(scratch) {
    const size_t P = m.prototypes.size();
    for (CellRowWeights& slot : s_.slots) {
      slot.grid_row = -1;  // weights change from call to call
      const bool reusable = slot.values.size() == P && (P == 0 || slot.values.front().size() == size_t(size_.width));
      if (reusable) {
        clear(slot);  // only the spans the last use wrote
      } else {
        slot.begin.assign(P, 0), slot.end.assign(P, 0), slot.present.clear();
        slot.values.assign(P, std::vector<float>(size_t(size_.width), 0.0f));
      }
    }
    s_.seen.assign(P, 0);
  }

  void add_row(int y, std::vector<cv::Mat>& planes) const {
    const int G = m_.grid;
    const int r0 = rows_.cell[size_t(y)], r1 = std::min(r0 + 1, G - 1);
    const float t = rows_.ramp[size_t(y)];
    const CellRowWeights& above = grid_row(r0, r1);
    const CellRowWeights& below = grid_row(r1, r0);
    s_.in_row.clear();
    for (const CellRowWeights* side : {&above, &below})
      for (int i : side->present)
        if (!s_.seen[size_t(i)]) s_.seen[size_t(i)] = 1, s_.in_row.push_back(i);
    for (int i : s_.in_row) {
      s_.seen[size_t(i)] = 0;
      const size_t p = size_t(i);
      const int begin = std::min(above.end[p] > above.begin[p] ? above.begin[p] : size_.width,
                                 below.end[p] > below.begin[p] ? below.begin[p] : size_.width);
      const int end = std::max(above.end[p], below.end[p]);
      if (end <= begin) continue;
      for (int c = 0; c < source_.count; ++c) {
        const cv::Mat& layer = (m_.prototypes[p].*source_.member)[size_t(source_.first + c)];
        loops().add_weighted(planes[size_t(c)].ptr<float>(y) + begin, half_row(layer, y) + begin,
                             above.values[p].data() + begin, below.values[p].data() + begin, t, end - begin,
                             y + 1 < size_.height ? half_row(layer, y + 1) + begin : nullptr);
      }
    }
  }

 private:
  // The slot holding grid row `r`, built if neither does (into the slot not holding `keep`).
  const CellRowWeights& grid_row(int r, int keep) const {
    for (CellRowWeights& slot : s_.slots)
      if (slot.grid_row == r) return slot;
    CellRowWeights& slot = s_.slots[0].grid_row == keep && keep != r ? s_.slots[1] : s_.slots[0];
    clear(slot);
    slot.grid_row = r;
    const int G = m_.grid;
    for (int x0 = 0; x0 < size_.width;) {
      const int c0 = columns_.cell[size_t(x0)], c1 = std::min(c0 + 1, G - 1);
      int x1 = x0;
      while (x1 < size_.width && columns_.cell[size_t(x1)] == c0) ++x1;
      // Each prototype of the two cells (left and right of this run) ramps from its left weight to its right.
      for (int side = 0; side < 2; ++side)
        for (const Pick& pick : cells_[size_t(r * G + (side ? c1 : c0))]) {
          const size_t p = size_t(pick.prototype);
          float* values = slot.values[p].data();
          if (slot.end[p] == slot.begin[p]) slot.present.push_back(pick.prototype), slot.begin[p] = x0;
          slot.end[p] = x1;
          for (int x = x0; x < x1; ++x) {
            const float ramp = columns_.ramp[size_t(x)];
            values[x] += pick.weight * (side ? ramp : 1 - ramp);
          }
        }
      x0 = x1;
    }
    return slot;
  }

  // Back to all zeros, rewriting only the spans in use.
  static void clear(CellRowWeights& slot) {
    for (int i : slot.present) {
      const size_t p = size_t(i);
      std::fill(slot.values[p].begin() + slot.begin[p], slot.values[p].begin() + slot.end[p], 0.0f);
      slot.begin[p] = slot.end[p] = 0;
    }
    slot.present.clear();
  }

  const Model& m_;
  const LayerSource source_;
  const CellWeights& cells_;
  const cv::Size size_;
  const AxisPlan rows_, columns_;
  LayerScratch& s_;
};

// The feathered region weights per cell, W_i(k) = Σ_R f_R(k) w_i^R plus the outside's source (the neutral,
// or a dominant prototype: outside_mix) outside the face (f: Synthesizer::cell_feather_),
// soft-thresholded at kCellWeightFloor.
CellWeights blend_weights(const Model& m, const std::vector<cv::Mat>& cell_feather, const Eigen::MatrixXd& w,
                          const OutsideMix& outside) {
  const int G = m.grid, regions = m.segmentation.region_count;
  const size_t P = m.prototypes.size();
  CellWeights cells(size_t(G * G));
  std::vector<double> mix(P);
  for (int k = 0; k < G * G; ++k) {
    std::fill(mix.begin(), mix.end(), 0.0);
    const double outside_feather = cell_feather[size_t(regions)].at<float>(k);
    mix[size_t(m.neutral_index)] = (1 - outside.share) * outside_feather;
    mix[size_t(outside.dominant)] += outside.share * outside_feather;
    for (int r = 0; r < regions; ++r) {
      const double f = cell_feather[size_t(r)].at<float>(k);
      if (f > 0)
        for (size_t i = 0; i < P; ++i) mix[i] += f * w(r, Eigen::Index(i));
    }
    // Soft-thresholded like the region weights: the feathering mixes the prototypes of neighbouring
    // regions, and a weight of a percent costs a pass and adds nothing visible.
    soft_threshold(Eigen::Map<Eigen::RowVectorXd>(mix.data(), Eigen::Index(P)), kCellWeightFloor);
    for (size_t i = 0; i < P; ++i)
      if (mix[i] > 0) cells.add(int(i), float(mix[i]));
    cells.close_cell();
  }
  return cells;
}

// Step 4b of synthesis.h: each cell's blend weights scaled by gain(k) = clamp(Sigma(k) / σ_blend(k), 1,
// limit). covariance: [cell][packed i <= j] the smoothed cell covariances of the prototypes' luminance
// layers (Synthesizer::covariance_), so σ_blend² = Σ_ab W_a W_b C_ab without touching a pixel.
void restore_energy(const std::vector<float>& covariance, size_t P, double limit, CellWeights& cells) {
  const size_t pairs = P * (P + 1) / 2;
  const auto index = [P](size_t i, size_t j) { return i <= j ? i * P - i * (i - 1) / 2 + (j - i) : j * P - j * (j - 1) / 2 + (i - j); };
  std::vector<double> expected(cells.size()), actual(cells.size());
  double mean_expected = 0;
  for (size_t k = 0; k < cells.size(); ++k) {
    const float* c = covariance.data() + k * pairs;
    double variance = 0, sigma = 0;
    for (const Pick& a : cells[k]) {
      sigma += a.weight * std::sqrt(std::max(0.0f, c[index(size_t(a.prototype), size_t(a.prototype))]));
      for (const Pick& b : cells[k]) variance += double(a.weight) * b.weight * c[index(size_t(a.prototype), size_t(b.prototype))];
    }
    expected[k] = sigma, actual[k] = std::sqrt(std::max(0.0, variance));
    mean_expected += sigma / double(cells.size());
  }
  // A floor keeps flat cells (background: both deviations near zero) at gain 1.
  const double floor = 1e-2 * mean_expected + 1e-12;
  for (size_t k = 0; k < cells.size(); ++k) {
    const float gain = float(std::clamp((expected[k] + floor) / (actual[k] + floor), 1.0, limit));
    for (Pick& p : cells[k]) p.weight *= gain;
  }
}

// Scratch buffers one thread reuses from call to call (a model's sizes rarely change between calls).
struct Workspace {
  std::vector<std::vector<cv::Mat>> planes;  // [size index][channel]
  std::vector<TwiceUpsampler> upsamplers;  // [channel]
  std::vector<cv::Mat> direct;             // [channel]: partial sums FFT-upsampled straight to full size
  cv::Mat upsampled;
  std::vector<cv::Mat> chroma, warped_chroma;  // colour: the blended {U, V} at half size, before and after the warp
  cv::Mat warped_luma;
};

// The smoothed cell covariances of the prototypes' luminance in layer g: [cell][packed pair i <= j],
// E_k[l_i l_j] averaged over each cell's pixels, then smoothed over the cell grid by a Gaussian of
// kEnvelopeCells (the layers are band-pass: their means are near zero, so these are covariances).
std::vector<float> cell_covariances(const Model& m, int g) {
  const int G = m.grid, P = int(m.prototypes.size());
  const cv::Size size = m.layout.layer_size(g);
  const size_t pairs = size_t(P) * size_t(P + 1) / 2;
  std::vector<Eigen::MatrixXf> sums(size_t(G * G), Eigen::MatrixXf::Zero(P, P));
  std::vector<int> counts(size_t(G * G), 0);
  const int planes = m.layer_planes();  // a vector's components: covariance of the dot product
  Eigen::MatrixXf row(P, size.width);  // luminance of every prototype along one row
  for (int y = 0; y < size.height * planes; ++y) {
    for (int i = 0; i < P; ++i) {
      const cv::float16_t* v =
          m.prototypes[size_t(i)].layers[size_t(g * planes + y % planes)].ptr<cv::float16_t>(y / planes);
      for (int x = 0; x < size.width; ++x) row(i, x) = float(v[x]);
    }
    const int cy = std::min(G - 1, int((y / planes + 0.5) * G / size.height));
    for (int x0 = 0; x0 < size.width;) {
      const int cx = std::min(G - 1, int((x0 + 0.5) * G / size.width));
      int x1 = x0;
      while (x1 < size.width && std::min(G - 1, int((x1 + 0.5) * G / size.width)) == cx) ++x1;
      const auto block = row.middleCols(x0, x1 - x0);
      sums[size_t(cy * G + cx)].noalias() += block * block.transpose();
      counts[size_t(cy * G + cx)] += x1 - x0;
      x0 = x1;
    }
  }
  std::vector<float> covariance(size_t(G * G) * pairs);
  cv::Mat plane(G, G, CV_32F);
  for (int i = 0, pair = 0; i < P; ++i)
    for (int j = i; j < P; ++j, ++pair) {
      for (int k = 0; k < G * G; ++k) plane.at<float>(k) = sums[size_t(k)](i, j) / float(std::max(1, counts[size_t(k)]));
      cv::GaussianBlur(plane, plane, cv::Size(0, 0), kEnvelopeCells, 0, cv::BORDER_REFLECT);
      for (int k = 0; k < G * G; ++k) covariance[size_t(k) * pairs + size_t(pair)] = plane.at<float>(k);
    }
  return covariance;
}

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

// Per prototype, the terms of post-warp compensation (post_warp_gain.h), from a patch of the neutral's face
// (its bounding box, at most 256 by 256 pixels about its centre: the background's smooth spectrum would
// understate the face's loss): the sum of its full-size layers and its finest layer. About 10 ms per prototype.
std::vector<PostWarpGain> post_warp_gains(const Model& m) {
  constexpr int kPatch = 256;
  const cv::Rect face = cv::boundingRect(m.face_mask) & cv::Rect(cv::Point(0, 0), m.image_size);
  const cv::Size size(std::min({kPatch, m.image_size.width, std::max(face.width, 8)}),
                      std::min({kPatch, m.image_size.height, std::max(face.height, 8)}));
  const cv::Point centre = face.area() > 0 ? (face.tl() + face.br()) / 2
                                           : cv::Point(m.image_size.width / 2, m.image_size.height / 2);
  const cv::Rect patch(std::clamp(centre.x - size.width / 2, 0, m.image_size.width - size.width),
                       std::clamp(centre.y - size.height / 2, 0, m.image_size.height - size.height), size.width,
                       size.height);
  std::vector<PostWarpGain> gains;
  for (const ModelPrototype& p : m.prototypes) {
    cv::Mat full = cv::Mat::zeros(size, CV_32F), finest, layer;
    for (int g = 0; g < m.layout.layer_count(); ++g) {
      if (m.layout.layer_size(g) != m.image_size) continue;
      p.layers[size_t(g)](patch).convertTo(layer, CV_32F);
      full += layer;
      if (g == 0) layer.copyTo(finest);
    }
    gains.emplace_back(full, finest);
  }
  return gains;
}

// The largest gain post-warp compensation gives (PostWarpGain::gain's limit): the resampling keeps at least
// 0.6 of any frequency the finest band weighs (lanczos_energy_response), so this is never reached on faces.
constexpr double kPostWarpGainLimit = 2.0;

// Step 5's compensation (post_warp_gain.h): each cell's picks of layer `finest` scaled by the gain of its
// prototype over the phases the post-warp `map` reads in that cell (its positions sampled every `stride`
// pixels along both axes; a cell read nowhere keeps gain 1).
void compensate_post_warp(const Model& m, const BandedWarpMap& map, const std::vector<PostWarpGain>& gains, int stride,
                          CellWeights& finest) {
  const int G = m.grid, W = m.image_size.width, H = m.image_size.height;
  std::vector<PostWarpGain::Terms> sums;  // per pick, in CellWeights' flat order
  std::vector<int> counts(size_t(G * G), 0);
  const Pick* first_pick = finest[0].begin();
  sums.assign(size_t(finest[finest.size() - 1].end() - first_pick), PostWarpGain::Terms{0, 0, 0});
  cv::Mat row;
  for (int y = stride / 2; y < map.size().height; y += stride) {
    map.rows(y, y + 1, row);
    const cv::Vec2f* positions = row.ptr<cv::Vec2f>(0);
    for (int x = stride / 2; x < map.size().width; x += stride) {
      const double sx = positions[x][0], sy = positions[x][1];
      if (!(sx >= 0 && sx <= W - 1 && sy >= 0 && sy <= H - 1)) continue;  // read off the frame: edge fill
      const int k = std::min(G - 1, int((sy + 0.5) * G / H)) * G + std::min(G - 1, int((sx + 0.5) * G / W));
      ++counts[size_t(k)];
      for (const Pick& pick : finest[size_t(k)]) {
        const PostWarpGain::Terms& t = gains[size_t(pick.prototype)].terms(sx, sy);
        PostWarpGain::Terms& sum = sums[size_t(&pick - first_pick)];
        sum.a += t.a, sum.b += t.b, sum.c += t.c;
      }
    }
  }
  for (size_t k = 0; k < finest.size(); ++k) {
    if (counts[k] == 0) continue;
    for (Pick& pick : finest[k]) {
      const PostWarpGain::Terms& sum = sums[size_t(&pick - first_pick)];
      const PostWarpGain::Terms mean{sum.a / counts[k], sum.b / counts[k], sum.c / counts[k]};
      pick.weight *= float(PostWarpGain::gain(mean, kPostWarpGainLimit));
    }
  }
}

// Every layer summed with its weights and the pyramid collapsed, into work.planes.back() (C full-size planes).
// sizes: the distinct layer sizes, smallest first; size_index: each layer's.
void collapse_layers(const Model& m, const std::vector<cv::Size>& sizes, const std::vector<int>& size_index,
                     const std::vector<const CellWeights*>& cell_weights, const std::vector<bool>& tiles,
                     Workspace& work) {
  const int L = m.layout.layer_count(), C = m.layer_planes();
  work.planes.resize(sizes.size());
  for (size_t s = 0; s < sizes.size(); ++s) {
    work.planes[s].resize(size_t(C));
    for (cv::Mat& plane : work.planes[s]) plane.create(sizes[s], CV_32FC1);
  }
  work.upsamplers.resize(size_t(C));
  work.direct.resize(size_t(C));
  // The collapse, fused with the layers' sums, from the smallest size up: each row of a size's partial sum
  // is first written from the partial sum below (each is 2x oversampled, so a short interpolator doubles it
  // exactly enough), then every layer of that size adds to it while the row is in cache. A size that is not
  // twice the one below (odd image sizes) starts from zero and the one below goes straight to full size
  // through the exact FFT upsampling.
  const auto doubled = [&](size_t s) { return sizes[s + 1] == cv::Size(2 * sizes[s].width, 2 * sizes[s].height); };
  bool any_direct = false;
  for (size_t index = 0; index < sizes.size(); ++index) {
    std::vector<cv::Mat>& planes = work.planes[index];
    const bool from_below = index > 0 && doubled(index - 1);
    for (int c = 0; c < C; ++c) {
      if (from_below)
        work.upsamplers[size_t(c)].prepare(work.planes[index - 1][size_t(c)]);
      else
        planes[size_t(c)].setTo(0);
    }
    // Bands of rows in parallel (a host with cores to spare, such as Blender, gets them; one core runs the
    // bands in turn): rows are independent, and each band builds its grid rows' weights in its thread's
    // scratch.
    // (A thread_local named inside the lambda would be the worker's own: the caller's upsamplers by reference.)
    const std::vector<TwiceUpsampler>& upsamplers = work.upsamplers;
    const auto add_rows = [&](const cv::Range& rows) {
      thread_local std::vector<LayerScratch> scratch;
      scratch.resize(size_t(L));
      std::vector<WeightedLayer> layers;
      for (int g = 0; g < L; ++g)
        if (size_index[size_t(g)] == int(index))
          layers.emplace_back(m, pyramid_layer(m, g), *cell_weights[size_t(g)], tiles[size_t(g)], scratch[size_t(g)]);
      for (int y = rows.start; y < rows.end; ++y) {
        if (from_below)
          for (int c = 0; c < C; ++c) upsamplers[size_t(c)].row(y, planes[size_t(c)].ptr<float>(y), false);
        for (const WeightedLayer& layer : layers) layer.add_row(y, planes);
      }
    };
    cv::parallel_for_(cv::Range(0, sizes[index].height), add_rows, double(std::max(1, cv::getNumThreads())));
    if (index + 1 < sizes.size() && !doubled(index)) {
      const int layer = int(std::find(size_index.begin(), size_index.end(), int(index)) - size_index.begin());
      for (int c = 0; c < C; ++c) {
        upsample_layer(planes[size_t(c)], m.layout, layer, work.upsampled);
        if (any_direct)
          work.direct[size_t(c)] += work.upsampled;
        else
          work.upsampled.copyTo(work.direct[size_t(c)]);
      }
      any_direct = true;
    }
  }
  std::vector<cv::Mat>& full = work.planes.back();
  if (any_direct)
    for (int c = 0; c < C; ++c) full[size_t(c)] += work.direct[size_t(c)];
}

// Colour: the chroma at half size, blended with the lowpass's weights (both methods: colour carries no detail).
void blend_chroma(const Model& m, const CellWeights& blended, std::vector<cv::Mat>& chroma) {
  const LayerSource source = chroma_planes(m);
  chroma.resize(2);
  for (cv::Mat& plane : chroma) plane.create(source.size, CV_32FC1), plane.setTo(0);
  cv::parallel_for_(cv::Range(0, source.size.height), [&](const cv::Range& rows) {
    thread_local LayerScratch scratch;
    const WeightedLayer layer(m, source, blended, false, scratch);
    for (int y = rows.start; y < rows.end; ++y) layer.add_row(y, chroma);
  }, double(std::max(1, cv::getNumThreads())));
}

}  // namespace


struct Synthesizer::FeatheringCache {
  std::mutex mutex;
  std::map<int, std::unique_ptr<const Feathering>> by_rim_cells;  // node-based: references stay valid
};

Synthesizer::Synthesizer(std::shared_ptr<const Model> model, double feather_cells)
    : model_(std::move(model)), feather_cells_(feather_cells), feathering_(std::make_shared<FeatheringCache>()) {
  if (!model_) throw InvalidArgument("synthesizer: no model");
  if (!(feather_cells > 0)) throw InvalidArgument("synthesizer: feather_cells must be > 0");
  const Model& m = *model_;
  // σ of every high sub-band, laid out [cell][sub-band][prototype] so a cell's match reads one block.
  const int cells = m.grid * m.grid, bands = m.layout.subband_count() - 1, count = int(m.prototypes.size());
  sigma_.resize(size_t(cells) * size_t(bands) * size_t(count));
  for (int k = 0; k < cells; ++k)
    for (int f = 0; f < bands; ++f)
      for (int i = 0; i < count; ++i)
        sigma_[(size_t(k) * size_t(bands) + size_t(f)) * size_t(count) + size_t(i)] =
            m.prototypes[size_t(i)].sigma[size_t(f)].at<float>(k);
  // The distinct layer sizes, smallest first: the collapse runs through them.
  for (int g = 0; g < m.layout.layer_count(); ++g) sizes_.push_back(m.layout.layer_size(g));
  std::sort(sizes_.begin(), sizes_.end(), [](cv::Size a, cv::Size b) { return a.area() < b.area(); });
  sizes_.erase(std::unique(sizes_.begin(), sizes_.end()), sizes_.end());
  for (int g = 0; g < m.layout.layer_count(); ++g)
    size_index_.push_back(int(std::find(sizes_.begin(), sizes_.end(), m.layout.layer_size(g)) - sizes_.begin()));
  // Per level (not the high-pass residual or the lowpass) the cell covariances energy restoration reads.
  const int L = m.layout.layer_count();
  covariance_.resize(size_t(L));
  for (int g = 1; g < L - 1; ++g) covariance_[size_t(g)] = cell_covariances(m, g);
  if (m.kind == ModelKind::photo && m.layer_planes() == 1) post_warp_gains_ = post_warp_gains(m);
  // The face's size (√ of its mask's area) and a cell's, in pixels: a rim fraction's width in cells.
  face_px_ = std::sqrt(double(cv::countNonZero(m.face_mask)));
  cell_px_ = std::sqrt(double(m.image_size.area())) / m.grid;
  feathering(SynthesisOptions{});  // the default rim's, made now
  neutral_edges_ = std::make_shared<NeutralEdges>();
  if (m.kind == ModelKind::uv_map) {
    padding_ = std::make_shared<const GutterPadding>(m.face_mask, kGutterPaddingTexels);
    if (m.seams.rows() > 0)
      stitcher_ = std::make_shared<const SeamStitcher>(m.seams, m.face_mask,
                                                       std::max(1.5, 0.5 * m.image_size.width / double(m.grid)));
  }
}

int Synthesizer::rim_cells(const SynthesisOptions& options) const {
  const Model& m = *model_;
  const double rim_fraction = options.rim_fraction.value_or(m.source_depth == CV_32F ? 0.0 : kPhotoRimFraction);
  if (const std::string why = synthesis_option_field("rim_fraction").problem(rim_fraction); !why.empty())
    throw InvalidArgument("synthesis: " + why);
  return int(std::lround(rim_fraction * face_px_ / cell_px_));
}

Synthesizer::Feathering Synthesizer::make_feathering(int rim_cells) const {
  // The region maps f_R at cell resolution (plus outside the face), feathered by a Gaussian and normalised
  // to sum to one: interpolated linearly between cell centres, they give the blend weights W_i(x).
  const Model& m = *model_;
  const int regions = m.segmentation.region_count;
  cv::Mat cell_labels = m.segmentation.cell_labels.reshape(1, m.grid), total = cv::Mat::zeros(m.grid, m.grid, CV_32F);
  cv::Mat outside;
  cv::compare(cell_labels, -1, outside, cv::CMP_EQ);
  // The rim (step 3 of synthesis.h): face cells this close to the outside count as outside.
  Feathering feathering;
  feathering.band_pixels = int(std::lround((rim_cells + 2 * feather_cells_) * cell_px_));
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
    cv::GaussianBlur(indicator, indicator, cv::Size(0, 0), feather_cells_, 0, cv::BORDER_REPLICATE);
    total += indicator;
    feathering.maps.push_back(indicator);
  }
  for (cv::Mat& map : feathering.maps) map /= total;
  return feathering;
}

const Synthesizer::Feathering& Synthesizer::feathering(const SynthesisOptions& options) const {
  const int cells = rim_cells(options);
  const std::lock_guard<std::mutex> lock(feathering_->mutex);
  std::unique_ptr<const Feathering>& entry = feathering_->by_rim_cells[cells];
  if (!entry) entry = std::make_unique<const Feathering>(make_feathering(cells));
  return *entry;
}

int Synthesizer::neutral_band_pixels(const SynthesisOptions& options) const { return feathering(options).band_pixels; }

struct Synthesizer::NeutralEdges {
  std::once_flag made;
  FrameEdges planes, half_planes;
};

const Synthesizer::NeutralEdges& Synthesizer::neutral_edges() const {
  std::call_once(neutral_edges_->made, [this] {
    const Model& m = *model_;
    cv::Mat neutral;
    m.neutral_image.convertTo(neutral, CV_32F);
    std::vector<cv::Mat> planes, half;
    if (m.channels == 3 && m.layer_planes() == 1) {  // colour: luminance and half-size chroma, as synthesised
      planes.resize(1);
      split_luma_chroma(neutral, planes[0], half);
      neutral_edges_->half_planes = frame_edges(half);
    } else {
      cv::split(neutral, planes);
    }
    neutral_edges_->planes = frame_edges(planes);
  });
  return *neutral_edges_;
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
  const CellWeights blended = blend_weights(m, feathering(options).maps, w, outside);
  std::vector<CellWeights> own;  // layers plainly blended share `blended`; picked and restored ones own theirs
  std::vector<const CellWeights*> cell_weights;
  std::vector<bool> tiles;
  choose_layer_weights(m, sigma_, covariance_, w, outside, blended, options, own, cell_weights, tiles);
  const bool warped = options.post_warp && m.kind != ModelKind::uv_map;  // a UV map is in its own geometry
  std::optional<BandedWarpMap> map;
  if (warped) map.emplace(post_warp_bands(Points(points), m.neutral_points, m.image_size, m.options.alignment));
  if (warped && options.method == SynthesisMethod::multilayer && options.compensate_post_warp &&
      !post_warp_gains_.empty()) {
    if (cell_weights[0] != &own[0]) own[0] = *cell_weights[0], cell_weights[0] = &own[0];
    const int stride = std::clamp(int(cell_px_ / 2), 1, 8);
    compensate_post_warp(m, *map, post_warp_gains_, stride, own[0]);
  }
  thread_local Workspace work;
  collapse_layers(m, sizes_, size_index_, cell_weights, tiles, work);
  std::vector<cv::Mat>& full = work.planes.back();
  if (colour) blend_chroma(m, blended, work.chroma);

  if (!warped) {
    if (colour) merge_luma_chroma(full[0], work.chroma, out);
    else if (C == 1) full[0].copyTo(out);
    else cv::merge(full, out);
    if (padding_) padding_->pad(out);  // first: the stitch reads the seams' borders as a renderer does
    if (stitcher_) stitcher_->stitch(out);
    return;
  }
  post_warp(*map, outside.share, full, colour ? &work.chroma : nullptr, work.warped_luma, work.warped_chroma, out);
}

void Synthesizer::post_warp(const BandedWarpMap& map, double outside_share, const std::vector<cv::Mat>& full,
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

Points post_warp_positions(const Model& model, const Points& points, const Points& positions) {
  if (points.rows() != model.point_count() || points.cols() != 2)
    throw InvalidArgument("post_warp_positions: points must be " + std::to_string(model.point_count()) + " by 2");
  check_finite(points, "post-warp points");
  check_near_frame(points, model.image_size.width, model.image_size.height, "post-warp points");
  return alignment_warp_positions(points, model.neutral_points, model.image_size, model.options.alignment, positions);
}

}  // namespace facesynth
