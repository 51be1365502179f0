#include "layer_accumulation.h"

#include <facesynth/colour.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>

#include "cpu_features.h"

namespace facesynth::detail {
namespace {

// Weight of the next cell at position u (cell units, centres at integers): flat over the middle half of a
// cell, a C1 ramp over the half around its border — short cross-fades, so two tiles' details are averaged
// (and lose contrast) over a quarter of the area only, yet no border shows.
double cell_ramp(double u, int cells) {
  if (u <= 0 || u >= cells - 1) return 0.0;
  return smoothstep((u - std::floor(u) - 0.25) / 0.5);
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

}  // namespace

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

}  // namespace facesynth::detail
