#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/synthesis.h>

#include <cmath>
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#include <limits>
#include <opencv2/imgproc.hpp>

#include "cpu_features.h"

namespace facesynth {
namespace {

// σ of the Gaussian, in cells, over which energy restoration (synthesis.h, step 4b) measures deviations.
constexpr double kEnvelopeCells = 1.0;

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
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

// Per grid cell of a high layer g (0 .. L-2), the tiles to take (eq. 11-12, §4.5 and the stability rule of
// synthesis.h): a softmin over the σ distance of the candidates, blended with the dominant prototype.
// sigma: [cell][sub-band f][prototype] (Synthesizer::sigma_), contiguous per cell.
std::vector<std::vector<Pick>> cell_picks(const Model& m, const std::vector<float>& sigma, const Eigen::MatrixXd& w,
                                          int g, const SynthesisOptions& options) {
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
  std::vector<std::vector<Pick>> picks(size_t(G * G));
  std::vector<double> mix(P), distance(P);
  for (int k = 0; k < G * G; ++k) {
    const int region = m.segmentation.cell_labels.at<int>(k);
    std::vector<Pick>& chosen = picks[size_t(k)];
    if (region < 0) {
      chosen.push_back({m.neutral_index, 1.0f});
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
    const double beta = smoothstep((largest - (options.threshold - options.threshold_softness)) /
                                   std::max(2 * options.threshold_softness, 1e-9));
    for (double& value : mix) value = value / sum * (1 - beta);
    mix[size_t(dominant)] += beta;
    for (int i = 0; i < prototypes; ++i)
      if (mix[size_t(i)] > 1e-3) chosen.push_back({i, float(mix[size_t(i)])});
    float kept = 0;
    for (const Pick& p : chosen) kept += p.weight;
    for (Pick& p : chosen) p.weight /= kept;
  }
  return picks;
}

// Where each pixel of an axis `pixels` long falls among `cells` grid cells: the cell before it (centres at
// integers) and the cross-fade weight of the next one.
struct AxisPlan {
  std::vector<int> cell;
  std::vector<float> ramp;
};

AxisPlan axis_plan(int pixels, int cells) {
  AxisPlan plan{std::vector<int>(size_t(pixels)), std::vector<float>(size_t(pixels))};
  for (int x = 0; x < pixels; ++x) {
    const double u = (x + 0.5) * cells / pixels - 0.5;
    plan.cell[size_t(x)] = std::clamp(int(std::floor(u)), 0, cells - 1);
    plan.ramp[size_t(x)] = float(cell_ramp(u, cells));
  }
  return plan;
}

// The inner loop of the detail synthesis, over float16 layers: a portable build, and an AVX2 + F16C one
// (8 lanes, float16 to float in hardware) chosen once from what the CPU supports (cpu_features.h).
namespace portable {
// dst[x] += weight[x] src[x]: one prototype's layer along a row.
void add_weighted(float* dst, const cv::float16_t* src, const float* weight, int n, const cv::float16_t*) {
  for (int x = 0; x < n; ++x) dst[x] += weight[x] * float(src[x]);
}
}  // namespace portable

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
namespace avx2 {
__attribute__((target("avx2,f16c"))) inline __m256 load_half(const cv::float16_t* p) {
  return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));  // IEEE half, as cv::float16_t
}
__attribute__((target("avx2,f16c"))) void add_weighted(float* dst, const cv::float16_t* src, const float* weight, int n,
                                                        const cv::float16_t* prefetch) {
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    // The next row of this layer is read next: its spans are short, so the hardware prefetcher would not
    // have it in time (the loop is bound by memory latency without this).
    if (prefetch && x % 32 == 0) _mm_prefetch(reinterpret_cast<const char*>(prefetch + x), _MM_HINT_T0);
    _mm256_storeu_ps(dst + x, _mm256_add_ps(_mm256_loadu_ps(dst + x),
                                            _mm256_mul_ps(_mm256_loadu_ps(weight + x), load_half(src + x))));
  }
  for (; x < n; ++x) dst[x] += weight[x] * float(src[x]);
}
}  // namespace avx2
#endif

struct Loops {
  void (*add_weighted)(float*, const cv::float16_t*, const float*, int, const cv::float16_t* prefetch);
};

const Loops& loops() {
  static const Loops chosen = [] {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    if (detail::has_avx2_f16c()) return Loops{avx2::add_weighted};
#endif
    return Loops{portable::add_weighted};
  }();
  return chosen;
}

const cv::float16_t* half_row(const cv::Mat& layer, int y) { return layer.ptr<cv::float16_t>(y); }

// planes[c] += Σ_i W_i(x) layer_{i,c}(x) for high layer g, with W_i the bilinear C1 cross-fade of the cells'
// picks. Per row, each run of pixels between two cell centres takes the (usually one or two) prototypes
// its four surrounding cells picked; each prototype's weights along the row are gathered first, so its
// layer is read in one long vectorised pass per row and channel, and the other prototypes cost nothing.
void add_picked_layer(const Model& m, int g, const std::vector<std::vector<Pick>>& picks,
                      std::vector<std::vector<float>>& weight_rows, std::vector<cv::Mat>& planes) {
  const cv::Size size = m.layout.layer_size(g);
  const int G = m.grid, L = m.layout.layer_count(), prototypes = int(m.prototypes.size());
  const AxisPlan rows = axis_plan(size.height, G), columns = axis_plan(size.width, G);
  weight_rows.resize(size_t(prototypes));
  for (auto& row : weight_rows) row.resize(size_t(size.width));
  std::vector<float> a(static_cast<size_t>(prototypes)), b(static_cast<size_t>(prototypes));
  std::vector<int> span_begin(static_cast<size_t>(prototypes)), span_end(static_cast<size_t>(prototypes));
  std::vector<int> in_run, in_row;
  std::vector<bool> seen_in_run(static_cast<size_t>(prototypes)), seen_in_row(static_cast<size_t>(prototypes));
  const auto add = [&](const std::vector<Pick>& cell, float weight, std::vector<float>& side) {
    if (weight == 0) return;
    for (const Pick& p : cell) {
      if (!seen_in_run[size_t(p.prototype)]) seen_in_run[size_t(p.prototype)] = true, in_run.push_back(p.prototype);
      side[size_t(p.prototype)] += weight * p.weight;
    }
  };
  for (int y = 0; y < size.height; ++y) {
    const int r0 = rows.cell[size_t(y)], r1 = std::min(r0 + 1, G - 1);
    const float ty = rows.ramp[size_t(y)];
    in_row.clear();
    for (int x0 = 0; x0 < size.width;) {
      const int c0 = columns.cell[size_t(x0)], c1 = std::min(c0 + 1, G - 1);
      int x1 = x0;
      while (x1 < size.width && columns.cell[size_t(x1)] == c0) ++x1;
      in_run.clear();
      add(picks[size_t(r0 * G + c0)], 1 - ty, a);
      add(picks[size_t(r1 * G + c0)], ty, a);
      add(picks[size_t(r0 * G + c1)], 1 - ty, b);
      add(picks[size_t(r1 * G + c1)], ty, b);
      for (int i : in_run) {
        float* weight = weight_rows[size_t(i)].data();
        if (!seen_in_row[size_t(i)]) {
          seen_in_row[size_t(i)] = true, in_row.push_back(i), span_begin[size_t(i)] = x0;
        } else {
          std::fill(weight + span_end[size_t(i)], weight + x0, 0.0f);  // runs in between without it
        }
        const float slope = b[size_t(i)] - a[size_t(i)];
        for (int x = x0; x < x1; ++x) weight[x] = a[size_t(i)] + slope * columns.ramp[size_t(x)];
        span_end[size_t(i)] = x1;
        a[size_t(i)] = b[size_t(i)] = 0;
        seen_in_run[size_t(i)] = false;
      }
      x0 = x1;
    }
    for (int i : in_row) {
      const int begin = span_begin[size_t(i)], count = span_end[size_t(i)] - begin;
      for (int c = 0; c < m.channels; ++c)
      {
        const cv::Mat& layer = m.prototypes[size_t(i)].layers[size_t(c * L + g)];
        loops().add_weighted(planes[size_t(c)].ptr<float>(y) + begin, half_row(layer, y) + begin,
                             weight_rows[size_t(i)].data() + begin, count,
                             y + 1 < size.height ? half_row(layer, y + 1) + begin : nullptr);
      }
      seen_in_row[size_t(i)] = false;
    }
  }
}

// Scratch buffers one thread reuses from call to call (a model's sizes rarely change between calls).
struct Workspace {
  std::vector<std::vector<cv::Mat>> planes;  // [size index][channel]
  std::vector<std::vector<float>> weight_rows;  // [prototype]: weights along one row
  std::vector<cv::Mat> blend;                 // [channel]: a level's blend before its energy is restored
  cv::Mat weight, upsampled, squared, gain;
};

// The luminance of a layer held as planes (1 or 3), squared, averaged over each of the G by G cells and
// smoothed over kEnvelopeCells: G by G CV_32F. `squared` is scratch of the planes' size.
cv::Mat cell_energy(const std::vector<cv::Mat>& planes, int G, cv::Mat& squared) {
  squared.create(planes[0].size(), CV_32FC1);
  for (int y = 0; y < squared.rows; ++y) {
    float* out = squared.ptr<float>(y);
    if (planes.size() == 1) {
      const float* v = planes[0].ptr<float>(y);
      for (int x = 0; x < squared.cols; ++x) out[x] = v[x] * v[x];
    } else {
      const float *r = planes[0].ptr<float>(y), *g = planes[1].ptr<float>(y), *b = planes[2].ptr<float>(y);
      for (int x = 0; x < squared.cols; ++x) {
        const float l = kLuminanceWeights[0] * r[x] + kLuminanceWeights[1] * g[x] + kLuminanceWeights[2] * b[x];
        out[x] = l * l;
      }
    }
  }
  cv::Mat cells;
  cv::resize(squared, cells, cv::Size(G, G), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(cells, cells, cv::Size(0, 0), kEnvelopeCells, 0, cv::BORDER_REFLECT);
  return cells;
}

// Step 4b of synthesis.h: planes += gain .* blend, the gain per cell the expected over the blend's deviation.
// envelope: [cell][prototype] s_i(k) of this level; cell_feather: f_R at cell resolution (Synthesizer).
void add_restored(const Model& m, const std::vector<float>& envelope, const std::vector<cv::Mat>& cell_feather,
                  const Eigen::MatrixXd& w, double limit, Workspace& work, std::vector<cv::Mat>& planes) {
  const int G = m.grid, regions = m.segmentation.region_count;
  const size_t P = m.prototypes.size();
  // Expected: Σ_i W_i(k) s_i(k), W_i the feathered region weights (the neutral outside the face).
  cv::Mat expected = cv::Mat::zeros(G, G, CV_32F);
  for (int k = 0; k < G * G; ++k) {
    const float* s = envelope.data() + size_t(k) * P;
    double sum = cell_feather[size_t(regions)].at<float>(k) * s[m.neutral_index];
    for (int r = 0; r < regions; ++r) {
      const double f = cell_feather[size_t(r)].at<float>(k);
      if (f <= 0) continue;
      for (size_t i = 0; i < P; ++i) sum += f * w(r, Eigen::Index(i)) * s[i];
    }
    expected.at<float>(k) = float(sum);
  }
  cv::Mat actual = cell_energy(work.blend, G, work.squared);
  cv::sqrt(actual, actual);
  // A floor keeps flat cells (background, both deviations near zero) at gain 1.
  const double floor = 1e-2 * cv::mean(expected)[0] + 1e-12;
  cv::Mat gain_cells(G, G, CV_32F);
  for (int k = 0; k < G * G; ++k)
    gain_cells.at<float>(k) = float(std::clamp((expected.at<float>(k) + floor) / (actual.at<float>(k) + floor), 1.0, limit));
  cv::resize(gain_cells, work.gain, planes[0].size(), 0, 0, cv::INTER_LINEAR);
  for (size_t c = 0; c < planes.size(); ++c)
    for (int y = 0; y < work.gain.rows; ++y) {
      const float *gain = work.gain.ptr<float>(y), *blend = work.blend[c].ptr<float>(y);
      float* out = planes[c].ptr<float>(y);
      for (int x = 0; x < work.gain.cols; ++x) out[x] += gain[x] * blend[x];
    }
}

}  // namespace

Synthesizer::Synthesizer(std::shared_ptr<const Model> model, double feather_cells) : model_(std::move(model)) {
  if (!model_) throw InvalidArgument("synthesizer: no model");
  if (!(feather_cells > 0)) throw InvalidArgument("synthesizer: feather_cells must be > 0");
  const Model& m = *model_;
  const int regions = m.segmentation.region_count;
  const cv::Mat labels = m.segmentation.pixel_labels();
  const double cell_pixels = double(std::max(m.image_size.width, m.image_size.height)) / m.grid;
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
  for (const cv::Size size : sizes_) {
    const double scale = double(size.width) / m.image_size.width;
    cv::Mat small;
    cv::resize(labels, small, size, 0, 0, cv::INTER_NEAREST);
    std::vector<cv::Mat> maps;
    cv::Mat total = cv::Mat::zeros(size, CV_32FC1);
    for (int r = 0; r <= regions; ++r) {
      const int label = r < regions ? r : -1;
      cv::Mat indicator;
      cv::compare(small, label, indicator, cv::CMP_EQ);
      indicator.convertTo(indicator, CV_32F, 1.0 / 255);
      cv::GaussianBlur(indicator, indicator, cv::Size(0, 0), feather_cells * cell_pixels * scale, 0, cv::BORDER_REPLICATE);
      total += indicator;
      maps.push_back(indicator);
    }
    // Each map is kept only over the box where it is non-zero (the blur's kernel is finite): blending then
    // costs the area each region really touches.
    std::vector<FeatherMap> cropped;
    for (cv::Mat& map : maps) {
      map /= total;
      cv::Mat nonzero;
      cv::findNonZero(map > 0, nonzero);
      const cv::Rect box = nonzero.empty() ? cv::Rect() : cv::boundingRect(nonzero);
      cropped.push_back({box, map(box).clone()});
    }
    feather_.push_back(std::move(cropped));
  }
  // Per level (not the high-pass residual or the lowpass), each prototype's deviation per cell, s_i(k), and
  // the region maps at cell resolution: what energy restoration compares a blend with.
  const int L = m.layout.layer_count();
  envelope_.resize(size_t(L));
  cv::Mat squared;
  for (int g = 1; g < L - 1; ++g) {
    envelope_[size_t(g)].resize(size_t(cells) * size_t(count));
    for (int i = 0; i < count; ++i) {
      std::vector<cv::Mat> planes(size_t(m.channels));
      for (int c = 0; c < m.channels; ++c) m.prototypes[size_t(i)].layers[size_t(c * L + g)].convertTo(planes[size_t(c)], CV_32F);
      cv::Mat energy = cell_energy(planes, m.grid, squared);
      cv::sqrt(energy, energy);
      for (int k = 0; k < cells; ++k) envelope_[size_t(g)][size_t(k) * size_t(count) + size_t(i)] = energy.at<float>(k);
    }
  }
  cv::Mat cell_labels = m.segmentation.cell_labels.reshape(1, m.grid), total = cv::Mat::zeros(m.grid, m.grid, CV_32F);
  for (int r = 0; r <= regions; ++r) {
    cv::Mat indicator;
    cv::compare(cell_labels, r < regions ? r : -1, indicator, cv::CMP_EQ);
    indicator.convertTo(indicator, CV_32F, 1.0 / 255);
    cv::GaussianBlur(indicator, indicator, cv::Size(0, 0), feather_cells, 0, cv::BORDER_REPLICATE);
    total += indicator;
    cell_feather_.push_back(indicator);
  }
  for (cv::Mat& map : cell_feather_) map /= total;
}

Eigen::MatrixXd Synthesizer::weights(const Points& points, const SynthesisOptions& options) const {
  const Model& m = *model_;
  if (points.rows() != m.point_count())
    throw InvalidArgument("synthesis: " + std::to_string(points.rows()) + " points given, the model has " +
                          std::to_string(m.point_count()));
  check_finite(points, "synthesis points");
  const Points head_free = apply_similarity(fit_similarity(points, m.neutral_points), points);
  std::vector<Points> aligned;
  for (const ModelPrototype& p : m.prototypes) aligned.push_back(p.aligned_points);
  if (!(options.weight_floor >= 0 && options.weight_floor < 1))
    throw InvalidArgument("synthesis: weight_floor must be in [0, 1)");
  Eigen::MatrixXd w = region_weights(head_free, aligned, m.segmentation.region_points, options.weights);
  for (Eigen::Index r = 0; r < w.rows(); ++r) {
    // max(0, w - floor) renormalised; the largest weight is >= 1/m, so at least one survives unless all
    // are within the floor of the largest — then the threshold is lowered to keep the largest's margin.
    const double floor = std::min(options.weight_floor, 0.5 * w.row(r).maxCoeff());
    const Eigen::RowVectorXd kept = (w.row(r).array() - floor).max(0.0);
    w.row(r) = kept / kept.sum();
  }
  return w;
}

void Synthesizer::synthesize(const Points& points, const SynthesisOptions& options, cv::Mat& out) const {
  const Model& m = *model_;
  if (options.blended_levels < 0 || options.restored_levels < 0)
    throw InvalidArgument("synthesis: blended_levels and restored_levels must be >= 0");
  if (!(options.restore_limit >= 1 && std::isfinite(options.restore_limit)))
    throw InvalidArgument("synthesis: restore_limit must be a finite gain >= 1, got " + std::to_string(options.restore_limit));
  // Counts beyond the model's levels mean all of them.
  const int blended_levels = std::min(options.blended_levels, m.layout.levels);
  const int restored_levels = std::min(options.restored_levels, blended_levels);
  const Eigen::MatrixXd w = weights(points, options);
  const int regions = m.segmentation.region_count, prototypes = int(m.prototypes.size());
  const int L = m.layout.layer_count(), C = m.channels;
  thread_local Workspace work;
  work.planes.resize(sizes_.size());
  for (size_t s = 0; s < sizes_.size(); ++s) {
    work.planes[s].resize(size_t(C));
    for (cv::Mat& plane : work.planes[s]) plane.create(sizes_[s], CV_32FC1), plane.setTo(0);
  }

  for (int g = 0; g < L; ++g) {
    std::vector<cv::Mat>& planes = work.planes[size_t(size_index_[size_t(g)])];
    const bool blend = g >= L - 1 - blended_levels || options.method == SynthesisMethod::blendshape;
    if (!blend) {
      add_picked_layer(m, g, cell_picks(m, sigma_, w, g, options), work.weight_rows, planes);
      continue;
    }
    const bool restore = options.method == SynthesisMethod::multilayer && g < L - 1 - blended_levels + restored_levels;
    if (restore) {
      work.blend.resize(size_t(C));
      for (cv::Mat& plane : work.blend) plane.create(planes[0].size(), CV_32FC1), plane.setTo(0);
    }
    std::vector<cv::Mat>& into = restore ? work.blend : planes;
    // Blended (eq. 9): W_i(x) = Σ_R f_R(x) w_i^R, plus the neutral outside the face, over the box it covers.
    const std::vector<FeatherMap>& feather = feather_[size_t(size_index_[size_t(g)])];
    const auto coefficient = [&](int r, int i) { return r < regions ? w(r, i) : (i == m.neutral_index ? 1.0 : 0.0); };
    for (int i = 0; i < prototypes; ++i) {
      cv::Rect box;
      for (int r = 0; r <= regions; ++r)
        if (coefficient(r, i) > 0) box |= feather[size_t(r)].box;
      if (box.empty()) continue;
      work.weight.create(planes[0].size(), CV_32FC1);
      work.weight(box).setTo(0);
      for (int r = 0; r <= regions; ++r) {
        if (coefficient(r, i) <= 0) continue;
        cv::Mat target = work.weight(feather[size_t(r)].box);
        cv::scaleAdd(feather[size_t(r)].map, coefficient(r, i), target, target);
      }
      for (int c = 0; c < C; ++c) {
        const cv::Mat& layer = m.prototypes[size_t(i)].layers[size_t(c * L + g)];
        for (int y = box.y; y < box.y + box.height; ++y)
          loops().add_weighted(into[size_t(c)].ptr<float>(y) + box.x, half_row(layer, y) + box.x,
                               work.weight.ptr<float>(y) + box.x, box.width,
                               y + 1 < box.y + box.height ? half_row(layer, y + 1) + box.x : nullptr);
      }
    }
    if (restore) add_restored(m, envelope_[size_t(g)], cell_feather_, w, options.restore_limit, work, planes);
  }

  // The collapse, from the smallest layer size up: each partial sum is 2x oversampled, so a short
  // interpolator doubles it exactly enough; a size that is not twice the last (odd image sizes) goes
  // straight to full size through the exact FFT upsampling.
  std::vector<cv::Mat>& full = work.planes.back();
  for (size_t s = 0; s + 1 < sizes_.size(); ++s) {
    const bool doubled = sizes_[s + 1] == cv::Size(2 * sizes_[s].width, 2 * sizes_[s].height);
    const int layer = int(std::find(size_index_.begin(), size_index_.end(), int(s)) - size_index_.begin());
    for (int c = 0; c < C; ++c) {
      if (doubled) {
        add_upsampled_twice(work.planes[s][size_t(c)], work.planes[s + 1][size_t(c)]);
      } else {
        upsample_layer(work.planes[s][size_t(c)], m.layout, layer, work.upsampled);
        full[size_t(c)] += work.upsampled;
      }
    }
  }

  if (!options.post_warp) {
    cv::merge(full, out);
    return;
  }
  // Resampled once, straight from the planes into `out` (in place when preallocated).
  const AlignmentWarp warp = alignment_warp(m.neutral_points, points, m.image_size, m.options.alignment);
  remap_planes(full, warp.map, out);
}

}  // namespace facesynth
