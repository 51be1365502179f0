#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/lanczos_remap.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "cpu_features.h"

namespace facesynth {
namespace {

// Lanczos-4 (sinc(d) sinc(d / 4), |d| < 4): 8 taps per axis, at floor(x) - 3 .. floor(x) + 4, tabulated at
// kLanczosPhases sub-pixel positions (0.001 px apart; OpenCV's remap uses 32) and normalised to sum to one.
constexpr int kLanczosTaps = 8;
constexpr int kLanczosPhases = 1024;
using LanczosWeights = std::array<float, kLanczosTaps>;

const std::vector<LanczosWeights>& lanczos_table() {
  static const std::vector<LanczosWeights> table = [] {
    std::vector<LanczosWeights> rows(kLanczosPhases + 1);
    for (int p = 0; p <= kLanczosPhases; ++p) {
      double weights[kLanczosTaps], total = 0;
      for (int k = 0; k < kLanczosTaps; ++k) {
        const double d = double(p) / kLanczosPhases + 3 - k;
        weights[k] = std::abs(d) < 1e-12 ? 1.0 : 4 * std::sin(M_PI * d) * std::sin(M_PI * d / 4) / (M_PI * M_PI * d * d);
        total += weights[k];
      }
      for (int k = 0; k < kLanczosTaps; ++k) rows[size_t(p)][size_t(k)] = float(weights[k] / total);
    }
    return rows;
  }();
  return table;
}

// Where the taps of a run of output pixels start: for each position (interleaved x, y), the source index of
// tap 0 and the sub-pixel phase along each axis. Positions are first clamped into the source's pixel range
// [0, size - 1] (NaN to 0): a position outside the source reads its nearest edge point, whose taps then
// mirror (remap_image's boundary policy). Portable and AVX2 builds compute the same integers.
constexpr int kTapRun = 256;  // pixels per call
struct TapRun {
  int first_x[kTapRun], phase_x[kTapRun], first_y[kTapRun], phase_y[kTapRun];
  int offset[kTapRun];  // of tap (0, 0) in the plane when all 8 by 8 taps lie inside it, else -1 (remap_row)
};

// Positions [begin, count) of the run (the AVX2 build hands its tail to this one).
inline void tap_run_portable(const float* xy, int begin, int count, int width, int height, TapRun& run) {
  const auto one = [](float coordinate, float high, int& first, int& phase) {
    const float c = !(coordinate >= 0.0f) ? 0.0f : coordinate > high ? high : coordinate;
    const float whole = std::floor(c);
    phase = int((c - whole) * float(kLanczosPhases) + 0.5f);
    first = int(whole) - 3;
  };
  for (int i = begin; i < count; ++i) {
    one(xy[2 * i], float(width - 1), run.first_x[i], run.phase_x[i]);
    one(xy[2 * i + 1], float(height - 1), run.first_y[i], run.phase_y[i]);
  }
}

#if FACESYNTH_X86_SIMD
__attribute__((target("avx2"))) inline void tap_run_avx2(const float* xy, int begin, int count, int width, int height,
                                                         TapRun& run) {
  const __m256 low = _mm256_setzero_ps(), high_x = _mm256_set1_ps(float(width - 1)),
               high_y = _mm256_set1_ps(float(height - 1)), phases = _mm256_set1_ps(float(kLanczosPhases)),
               half = _mm256_set1_ps(0.5f);
  const __m256i three = _mm256_set1_epi32(3);
  const auto one = [&](__m256 coordinate, __m256 high, int* first, int* phase) __attribute__((target("avx2"))) {
    // max(c, low) gives low for NaN (the second operand), as the portable build's comparison does.
    const __m256 c = _mm256_min_ps(_mm256_max_ps(coordinate, low), high);
    const __m256 whole = _mm256_floor_ps(c);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(phase),
                        _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(_mm256_sub_ps(c, whole), phases), half)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(first), _mm256_sub_epi32(_mm256_cvttps_epi32(whole), three));
  };
  int i = begin;
  for (; i + 8 <= count; i += 8) {
    const __m256 a = _mm256_loadu_ps(xy + 2 * i), b = _mm256_loadu_ps(xy + 2 * i + 8);
    // [x0 y0 .. x3 y3], [x4 y4 .. x7 y7] -> [x0 .. x7], [y0 .. y7]
    const __m256 xs = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0x88)), 0xD8));
    const __m256 ys = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0xDD)), 0xD8));
    one(xs, high_x, run.first_x + i, run.phase_x + i);
    one(ys, high_y, run.first_y + i, run.phase_y + i);
  }
  tap_run_portable(xy, i, count, width, height, run);
}
#endif

// For each of `lanes` (1 to 4) sums — the channels of one pixel, or one plane at up to four pixels —
// out[l] = Σ_k wx[l][k] Σ_r wy[l][r] base[l][r * step[l] + k] (step[0] for all lanes if one_step: a
// constant, after inlining, that keeps the row addresses in registers), in one fixed order of IEEE operations: the 8 rows
// in two chains of fused multiply-adds, even rows and odd rows (each c = fma(wy[r], row r, c) from wy[0 or 1] row 0
// or 1: 9 operations per column vector, two chains to overlap their latency), the chains added; then the 8
// columns' products as a tree ((0+1) + (2+3)) + ((4+5) + (6+7)) — the order of the AVX2 + FMA build (a tree
// keeps its dependency chains short), so both builds agree to the bit.
inline float tree_sum(const float v[8]) { return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7])); }

__attribute__((always_inline)) inline void lanczos_portable(const float* const* bases, const size_t* steps,
                                                            bool one_step, const float* const* wx,
                                                            const float* const* wy, int lanes, float* out) {
  for (int l = 0; l < lanes; ++l) {
    float s[kLanczosTaps];
    const size_t step = steps[one_step ? 0 : l];
    for (int k = 0; k < kLanczosTaps; ++k) {
      const float* v = bases[l] + k;
      const float* w = wy[l];
      const auto chain = [&](int r) {  // rows r, r + 2, r + 4, r + 6
        float sum = w[r] * v[size_t(r) * step];
        for (int q = r + 2; q < kLanczosTaps; q += 2) sum = std::fma(w[q], v[size_t(q) * step], sum);
        return sum;
      };
      s[k] = (chain(0) + chain(1)) * wx[l][k];
    }
    out[l] = tree_sum(s);
  }
}

#if FACESYNTH_X86_SIMD
__attribute__((target("avx2,fma"))) inline void lanczos_avx2(const float* const* bases, const size_t* steps,
                                                             bool one_step, const float* const* wx,
                                                             const float* const* wy, int lanes, float* out) {
  __m256 s[4] = {_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()};
  for (int l = 0; l < lanes; ++l) {
    const float* base = bases[l];
    const float* w = wy[l];
    const size_t step = steps[one_step ? 0 : l];
    __m256 chain[2];
    for (int r = 0; r < 2; ++r) {
      chain[r] = _mm256_mul_ps(_mm256_set1_ps(w[r]), _mm256_loadu_ps(base + size_t(r) * step));
      for (int q = r + 2; q < kLanczosTaps; q += 2)
        chain[r] = _mm256_fmadd_ps(_mm256_set1_ps(w[q]), _mm256_loadu_ps(base + size_t(q) * step), chain[r]);
    }
    const __m256 column = _mm256_add_ps(chain[0], chain[1]);
    s[l] = _mm256_mul_ps(column, _mm256_loadu_ps(wx[l]));
  }
  // All lanes' 8-term sums at once: two rounds of pairwise adds within 128-bit halves, then the halves.
  const __m256 pairs = _mm256_hadd_ps(_mm256_hadd_ps(s[0], s[1]), _mm256_hadd_ps(s[2], s[3]));
  const __m128 sums = _mm_add_ps(_mm256_castps256_ps128(pairs), _mm256_extractf128_ps(pairs, 1));
  if (lanes == 4) {
    _mm_storeu_ps(out, sums);
  } else {
    float all[4];
    _mm_storeu_ps(all, sums);
    for (int l = 0; l < lanes; ++l) out[l] = all[l];
  }
}
#endif

// Index i of an axis n long, mirrored about its end pixels (... 2 1 | 0 1 2 ... n-1 | n-2 ...).
int reflect_101(int i, int n) {
  if (n == 1) return 0;
  if (i >= -(n - 1) && i <= 2 * n - 2) return i < 0 ? -i : i < n ? i : 2 * n - 2 - i;  // within one mirror
  const int period = 2 * n - 2;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - i;
}


// One output row of remap_planes, with the kernel inlined: each build instantiates it for 1 and 3 planes
// (the channel loops then unroll and the sums stay in registers) and for any count (Fixed = 0). One plane is
// resampled four pixels per kernel call, so the horizontal sums are shared as they are between channels.
// Pixels whose 8 by 8 taps lie inside the source (nearly all) take a path with no per-tap bookkeeping: their
// taps are read in place at one row stride; the others copy their mirrored taps into a patch first.
// One output row of remap_planes, with the kernel inlined: each build instantiates it for 1 and 3 planes
// (the channel loops then unroll and the sums stay in registers) and for any count (Fixed = 0). One plane is
// resampled four pixels per kernel call, so the horizontal sums are shared as they are between channels.
// Pixels whose 8 by 8 taps lie inside the source (nearly all) take a path with no per-tap bookkeeping: their
// taps are read in place at one row stride (offsets fit an int for any plane under 2^31 floats, 8 GB; a
// larger one takes the patch path throughout); the others copy their taps, mirrored where they leave the
// source (BORDER_REFLECT_101), into a patch first: lane `lane` (the first of pixel i's channels) reads pixel
// i's taps in place, or from its patch.
template <void (*Kernel)(const float* const*, const size_t*, bool, const float* const*, const float* const*, int,
                         float*),
          void (*Taps)(const float*, int, int, int, int, TapRun&), int Fixed>
__attribute__((always_inline)) inline void remap_row(const std::vector<cv::Mat>& planes, const cv::Vec2f* position,
                                                     int count, float* out) {
  const int channels = Fixed > 0 ? Fixed : int(planes.size()), width = planes.front().cols,
            height = planes.front().rows;
  const size_t step = planes.front().step1();
  constexpr bool batched = Fixed == 1;  // lanes are pixels, not channels
  float patch[4][kLanczosTaps * kLanczosTaps];
  const float *bases[4], *wx[4], *wy[4], *origin[4];
  size_t steps[4];
  for (int c = 0; c < channels; ++c) origin[c] = planes[size_t(c)].ptr<float>();
  const LanczosWeights* table = lanczos_table().data();
  TapRun run;
  const bool compact = size_t(height) * step < (size_t(1) << 31);
  const int stride = compact ? int(step) : 0;
  const auto inside = [&](int i) { return run.offset[i] >= 0; };
  const auto point_lanes = [&](int i, int lane) {
    for (int l = lane; l < lane + (batched ? 1 : channels); ++l)
      wx[l] = table[run.phase_x[i]].data(), wy[l] = table[run.phase_y[i]].data();
    if (inside(i)) {
      for (int c = 0; c < channels; ++c) bases[lane + c] = origin[c] + run.offset[i], steps[lane + c] = step;
      return;
    }
    int columns[kLanczosTaps], rows[kLanczosTaps];
    for (int k = 0; k < kLanczosTaps; ++k)
      columns[k] = reflect_101(run.first_x[i] + k, width), rows[k] = reflect_101(run.first_y[i] + k, height);
    for (int c = 0; c < channels; ++c) {
      float* copy = patch[lane + c];
      for (int r = 0; r < kLanczosTaps; ++r) {
        const float* row = planes[size_t(c)].ptr<float>(rows[r]);
        for (int k = 0; k < kLanczosTaps; ++k) copy[r * kLanczosTaps + k] = row[columns[k]];
      }
      bases[lane + c] = copy, steps[lane + c] = kLanczosTaps;
    }
  };
  for (int start = 0; start < count; start += kTapRun) {
    const int n = std::min(kTapRun, count - start);
    Taps(position[start].val, 0, n, width, height, run);
    for (int i = 0; i < n; ++i) {  // a loop the compiler vectorises
      const int fx = run.first_x[i], fy = run.first_y[i];
      const bool in_place = compact && fx >= 0 && fx <= width - kLanczosTaps && fy >= 0 && fy <= height - kLanczosTaps;
      run.offset[i] = in_place ? fy * stride + fx : -1;
    }
    float* run_out = out + size_t(start) * size_t(channels);
    if (batched) {
      int i = 0;
      for (; i + 4 <= n; i += 4) {
        if ((run.offset[i] | run.offset[i + 1] | run.offset[i + 2] | run.offset[i + 3]) >= 0) {
          for (int l = 0; l < 4; ++l) {
            bases[l] = origin[0] + run.offset[i + l];
            wx[l] = table[run.phase_x[i + l]].data(), wy[l] = table[run.phase_y[i + l]].data();
          }
          Kernel(bases, &step, true, wx, wy, 4, run_out + i);  // a constant lane count: sums stay in registers
        } else {
          for (int l = 0; l < 4; ++l) point_lanes(i + l, l);
          Kernel(bases, steps, false, wx, wy, 4, run_out + i);
        }
      }
      if (i < n) {
        for (int l = 0; l < n - i; ++l) point_lanes(i + l, l);
        Kernel(bases, steps, false, wx, wy, n - i, run_out + i);
      }
    } else {
      for (int i = 0; i < n; ++i) {
        float* pixel_out = run_out + size_t(i) * size_t(channels);
        if (inside(i)) {
          for (int c = 0; c < channels; ++c) bases[c] = origin[c] + run.offset[i];
          wx[0] = table[run.phase_x[i]].data(), wy[0] = table[run.phase_y[i]].data();
          for (int c = 1; c < channels; ++c) wx[c] = wx[0], wy[c] = wy[0];
          Kernel(bases, &step, true, wx, wy, channels, pixel_out);
        } else {
          point_lanes(i, 0);
          Kernel(bases, steps, false, wx, wy, channels, pixel_out);
        }
      }
    }
  }
}

template <int Fixed>
void remap_row_portable(const std::vector<cv::Mat>& planes, const cv::Vec2f* position, int count, float* out) {
  remap_row<lanczos_portable, tap_run_portable, Fixed>(planes, position, count, out);
}
#if FACESYNTH_X86_SIMD
template <int Fixed>
__attribute__((target("avx2,fma"))) void remap_row_avx2(const std::vector<cv::Mat>& planes, const cv::Vec2f* position,
                                                    int count, float* out) {
  remap_row<lanczos_avx2, tap_run_avx2, Fixed>(planes, position, count, out);
}
#endif

using RemapRow = void (*)(const std::vector<cv::Mat>&, const cv::Vec2f*, int, float*);

// What a position outside the source reads (remap_image's boundary policy): the source's nearest edge
// line averaged over a window as wide on each side as the position is far outside, so the edge's colours
// extend outwards ever smoother instead of repeating each edge pixel as a streak. Within kFillRamp px of
// the edge the average is faded in from the Lanczos value at the nearest edge point, so the frame's edge
// shows no seam; off a corner the row's and the column's averages are mixed by the two distances.
constexpr double kFillRamp = 4.0;
class EdgeFill {
 public:
  // Planes first .. first + count - 1 of `edges`.
  EdgeFill(const FrameEdges& edges, int first, int count)
      : width_(edges.size.width), height_(edges.size.height), channels_(count) {
    for (size_t k = size_t(4 * first); k < size_t(4 * (first + count)); ++k) {
      const std::vector<float>& line = edges.lines[k];
      std::vector<double> sums(line.size() + 1, 0.0), values(line.begin(), line.end());
      for (size_t i = 0; i < line.size(); ++i) sums[i + 1] = sums[i] + values[i];
      sums_.push_back(std::move(sums));
      values_.push_back(std::move(values));
    }
  }

  // Row `out` (count pixels by the planes' channels) at `position`: the values of positions outside replaced.
  void apply(const cv::Vec2f* position, int count, float* out) const {
    const float high_x = float(width_ - 1), high_y = float(height_ - 1);
    // Which positions lie outside, in a loop the compiler vectorises; then only those are visited (nearly
    // every position of a frame is inside).
    thread_local std::vector<unsigned char> outside;
    outside.resize(size_t(count));
    unsigned char* const flags = outside.data();  // hoisted: a store through the vector would reload it
    const float* const xy = position[0].val;
    for (int i = 0; i < count; ++i) {
      const float x = xy[2 * i], y = xy[2 * i + 1];
      flags[i] = (unsigned char)((x < 0) | (y < 0) | (x > high_x) | (y > high_y));  // NaN: inside, reads (0, 0)
    }
    for (const void* next = std::memchr(flags, 1, size_t(count)); next;
         next = std::memchr(static_cast<const unsigned char*>(next) + 1, 1,
                            size_t(count) - size_t(static_cast<const unsigned char*>(next) + 1 - flags))) {
      const int i = int(static_cast<const unsigned char*>(next) - flags);
      const float x = position[i][0], y = position[i][1];
      if (!(std::isfinite(x) && std::isfinite(y))) continue;
      const double ex = x < 0 ? -x : x > high_x ? x - high_x : 0.0, ey = y < 0 ? -y : y > high_y ? y - high_y : 0.0;
      const double d = std::max(ex, ey), fade = std::min(1.0, d / kFillRamp), half_width = std::max(d, 1.0);
      const double cx = std::clamp(double(x), 0.0, double(high_x)), cy = std::clamp(double(y), 0.0, double(high_y));
      const double row_share = ey / (ex + ey);
      for (int c = 0; c < channels_; ++c) {
        double edge = 0;
        if (row_share > 0) edge += row_share * mean(size_t(4 * c + (y < 0 ? 0 : 1)), cx, half_width);
        if (row_share < 1) edge += (1 - row_share) * mean(size_t(4 * c + (x < 0 ? 2 : 3)), cy, half_width);
        float& value = out[size_t(i) * size_t(channels_) + size_t(c)];
        value = float((1 - fade) * value + fade * edge);
      }
    }
  }

 private:
  // Mean of edge line `k` over [centre - half_width, centre + half_width] within the line (pixel j covering
  // [j - 0.5, j + 0.5]): the integral of the piecewise-constant line, from its prefix sums.
  double mean(size_t k, double centre, double half_width) const {
    const std::vector<double>& sums = sums_[k];
    const std::vector<double>& values = values_[k];
    const int n = int(values.size());
    const auto integral = [&](double t) {  // of the line over [-0.5, t]
      const double u = std::clamp(t + 0.5, 0.0, double(n));
      const int j = std::min(int(u), n - 1);
      return sums[size_t(j)] + (u - j) * values[size_t(j)];
    };
    const double a = std::max(-0.5, centre - half_width), b = std::min(n - 0.5, centre + half_width);
    return (integral(b) - integral(a)) / (b - a);
  }

  int width_, height_, channels_;
  std::vector<std::vector<double>> sums_, values_;  // [plane * 4 + line]
};

template <int Fixed>
RemapRow remap_row_build() {
  return detail::fastest_build<RemapRow>(remap_row_portable<Fixed>, FACESYNTH_X86_BUILD(remap_row_avx2<Fixed>));
}
RemapRow remap_row_kernel(int channels) {
  return channels == 1 ? remap_row_build<1>() : channels == 3 ? remap_row_build<3>() : remap_row_build<0>();
}

// One plane set's rows resampled: the Lanczos kernel, then the fill of positions outside the source.
class RowResampler {
 public:
  explicit RowResampler(std::vector<cv::Mat> planes) : RowResampler(planes, frame_edges(planes), 0) {}
  // Extending planes first .. of `edges` past the source instead of the planes' own edges.
  RowResampler(std::vector<cv::Mat> planes, const FrameEdges& edges, int first)
      : planes_(std::move(planes)), kernel_(remap_row_kernel(int(planes_.size()))),
        fill_(edges, first, int(planes_.size())) {}
  void operator()(const cv::Vec2f* position, int count, float* out) const {
    kernel_(planes_, position, count, out);
    fill_.apply(position, count, out);
  }

 private:
  std::vector<cv::Mat> planes_;  // headers: the pixels stay the caller's
  RemapRow kernel_;
  EdgeFill fill_;
};

void check_planes(const std::vector<cv::Mat>& planes, const cv::Mat& target) {
  if (planes.empty() || planes.size() > 4) throw InvalidArgument("remap: 1 to 4 source planes");
  for (const cv::Mat& plane : planes) {
    if (plane.type() != CV_32FC1 || plane.size() != planes.front().size() || plane.empty() ||
        plane.step != planes.front().step)
      throw InvalidArgument("remap: source planes must be non-empty CV_32FC1 of one size and layout");
    if (!target.empty() && plane.data == target.data) throw InvalidArgument("remap: target must not alias source");
  }
}

}  // namespace

FrameEdges frame_edges(const std::vector<cv::Mat>& planes) {
  if (planes.empty()) throw InvalidArgument("frame edges: no planes");
  for (const cv::Mat& plane : planes)
    if (plane.type() != CV_32FC1 || plane.empty() || plane.size() != planes.front().size())
      throw InvalidArgument("frame edges: planes must be non-empty CV_32FC1 of one size");
  FrameEdges edges{planes.front().size(), {}};
  const int width = edges.size.width, height = edges.size.height;
  for (const cv::Mat& plane : planes) {
    const int lines[4][2] = {{0, -1}, {height - 1, -1}, {-1, 0}, {-1, width - 1}};  // top, bottom, left, right
    for (const auto& line : lines) {
      const bool row = line[0] >= 0;
      std::vector<float> values(size_t(row ? width : height));
      for (int i = 0; i < int(values.size()); ++i)
        values[size_t(i)] = row ? plane.at<float>(line[0], i) : plane.at<float>(i, line[1]);
      edges.lines.push_back(std::move(values));
    }
  }
  return edges;
}

FrameEdges mix_frame_edges(const FrameEdges& a, const FrameEdges& b, double share) {
  if (a.size != b.size || a.lines.size() != b.lines.size())
    throw InvalidArgument("frame edges: mixing edges of different sizes or plane counts");
  FrameEdges mixed = a;
  for (size_t k = 0; k < mixed.lines.size(); ++k)
    for (size_t i = 0; i < mixed.lines[k].size(); ++i)
      mixed.lines[k][i] = float(a.lines[k][i] + share * (b.lines[k][i] - a.lines[k][i]));
  return mixed;
}

namespace {

// remap_image's resampling of C planes through a whole map.
void remap_planes_through(const std::vector<cv::Mat>& planes, const cv::Mat& map, cv::Mat& target) {
  check_planes(planes, target);
  if (map.type() != CV_32FC2) throw InvalidArgument("remap: map must be CV_32FC2");
  const int channels = int(planes.size());
  target.create(map.size(), CV_32FC(channels));  // kept when already of this size and type
  const RowResampler row(planes);
  cv::parallel_for_(cv::Range(0, map.rows), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) row(map.ptr<cv::Vec2f>(y), map.cols, target.ptr<float>(y));
  });
}

}  // namespace

void remap_planes(const std::vector<cv::Mat>& planes, const std::vector<cv::Mat>& half_planes, const BandedWarpMap& map,
                  const FrameEdges& edges, const FrameEdges& half_edges, cv::Mat& target,
                  std::vector<cv::Mat>& half_targets) {
  check_planes(planes, target);
  const auto check_edges = [](const FrameEdges& e, const std::vector<cv::Mat>& of) {
    if (of.empty()) return;
    bool fits = e.size == of.front().size() && e.lines.size() == 4 * of.size();
    for (size_t k = 0; fits && k < e.lines.size(); ++k)
      fits = e.lines[k].size() == size_t(k % 4 < 2 ? e.size.width : e.size.height);
    if (!fits) throw InvalidArgument("remap: the frame edges must be those of planes of the source's size and count");
  };
  check_edges(edges, planes);
  check_edges(half_edges, half_planes);
  const cv::Size half_source = chroma_size(planes.front().size()), half = chroma_size(map.size());
  for (const cv::Mat& plane : half_planes) {
    if (plane.type() != CV_32FC1 || plane.size() != half_source)
      throw InvalidArgument("remap: half-size planes must be CV_32FC1 of ⌈W/2⌉ by ⌈H/2⌉ of the full planes");
  }
  for (const cv::Mat& out : half_targets)
    for (const cv::Mat& plane : half_planes)
      if (!out.empty() && out.data == plane.data) throw InvalidArgument("remap: a half target must not alias a source");
  const int channels = int(planes.size()), band = map.band_rows(), width = map.size().width, height = map.size().height;
  target.create(map.size(), CV_32FC(channels));  // kept when already of this size and type
  half_targets.resize(half_planes.size());
  for (cv::Mat& out : half_targets) out.create(half, CV_32FC1);
  const RowResampler row(planes, edges, 0);
  std::vector<RowResampler> half_rows;  // each half plane alone takes the one-plane kernel, the fastest
  for (size_t c = 0; c < half_planes.size(); ++c)
    half_rows.emplace_back(std::vector<cv::Mat>{half_planes[c]}, half_edges, int(c));
  cv::parallel_for_(cv::Range(0, (height + band - 1) / band), [&](const cv::Range& range) {
    // One band of the map (W by band_rows() by 8 bytes, in L2), kept per worker thread: a fresh one per call
    // of this body (OpenCV's default striping makes each band a call) would allocate 128 KB — glibc's mmap
    // threshold — for every band of every frame.
    thread_local cv::Mat rows, straddling;
    thread_local std::vector<cv::Vec2f> positions;
    positions.resize(size_t(half.width));
    for (int b = range.start; b < range.end; ++b) {
      const int y0 = b * band, y1 = std::min(y0 + band, height);
      map.rows(y0, y1, rows);
      for (int y = y0; y < y1; ++y) row(rows.ptr<cv::Vec2f>(y - y0), width, target.ptr<float>(y));
      // The half rows whose first full row is in this band (with an odd band, the second may be the next
      // band's: made apart).
      for (int j = (y0 + 1) / 2; !half_rows.empty() && 2 * j < y1; ++j) {
        const int second = std::min(2 * j + 1, height - 1);
        const cv::Vec2f *a = rows.ptr<cv::Vec2f>(2 * j - y0), *c = nullptr;
        if (second < y1) {
          c = rows.ptr<cv::Vec2f>(second - y0);
        } else {
          map.rows(2 * j, second + 1, straddling);
          a = straddling.ptr<cv::Vec2f>(0), c = straddling.ptr<cv::Vec2f>(1);
        }
        for (int i = 0; i < half.width; ++i) {
          const int x0 = 2 * i, x1 = std::min(2 * i + 1, width - 1);
          const cv::Vec2f mean = 0.25f * ((a[x0] + a[x1]) + (c[x0] + c[x1]));
          positions[size_t(i)] = cv::Vec2f(0.5f * mean[0] - 0.25f, 0.5f * mean[1] - 0.25f);
        }
        for (size_t k = 0; k < half_rows.size(); ++k) half_rows[k](positions.data(), half.width, half_targets[k].ptr<float>(j));
      }
    }
  });
}

void remap_image(const cv::Mat& source, const cv::Mat& map, cv::Mat& target) {
  if (source.empty() || source.depth() != CV_32F) throw InvalidArgument("remap: source must be a float32 image");
  if (target.data == source.data && !target.empty()) throw InvalidArgument("remap: target must not alias source");
  std::vector<cv::Mat> planes;
  if (source.channels() == 1) planes.push_back(source);  // already a plane: no copy
  else cv::split(source, planes);
  remap_planes_through(planes, map, target);
}

double lanczos_energy_response(double phase, double frequency) {
  if (!(phase >= 0 && phase <= 1) || !(std::abs(frequency) <= 0.5))
    throw InvalidArgument("lanczos_energy_response: phase must be in [0, 1] and |frequency| <= 0.5");
  const LanczosWeights& w = lanczos_table()[size_t(std::lround(phase * kLanczosPhases))];
  const double t = std::round(phase * kLanczosPhases) / kLanczosPhases;
  double re = 0, im = 0;
  for (int k = 0; k < kLanczosTaps; ++k) {
    const double angle = -2 * M_PI * frequency * (k - 3 - t);
    re += w[size_t(k)] * std::cos(angle), im += w[size_t(k)] * std::sin(angle);
  }
  return re * re + im * im;
}

namespace {

// remap_image_band_limited's half-sample interpolator: a sinc under a Kaiser window (β 5), 64 taps at
// distances k - 0.5 (k = -31 .. 32) from the half-sample point. Its energy response is flat within 0.4 % up to
// 0.45 cycles per pixel (Lanczos-4's falls to 0.6 there) and 0.89 at 0.48. Shorter, it fell off before the
// finest band of small photos (48 taps: 0.60 at 0.48, and yalefaces' alignment kept 0.96-0.97 of the band
// instead of 0.97-0.98).
constexpr int kHalfSampleTaps = 64;
const cv::Mat& half_sample_kernel() {
  static const cv::Mat kernel = [] {
    cv::Mat k(1, kHalfSampleTaps, CV_32F);
    constexpr double beta = 5.0;
    const auto bessel_i0 = [](double x) {  // the series of I0: 30 terms reach double precision for x <= 6
      double sum = 1, term = 1;
      for (int n = 1; n < 30; ++n) term *= (x / (2 * n)) * (x / (2 * n)), sum += term;
      return sum;
    };
    double total = 0;
    std::vector<double> taps(kHalfSampleTaps);
    for (int i = 0; i < kHalfSampleTaps; ++i) {
      const double d = (i - (kHalfSampleTaps / 2 - 1)) - 0.5;  // -31.5 .. 31.5
      const double r = 2.0 * (i + 0.5) / kHalfSampleTaps - 1;  // -1 .. 1 across the window
      taps[size_t(i)] = std::sin(M_PI * d) / (M_PI * d) * bessel_i0(beta * std::sqrt(std::max(0.0, 1 - r * r)));
      total += taps[size_t(i)];
    }
    for (int i = 0; i < kHalfSampleTaps; ++i) k.at<float>(i) = float(taps[size_t(i)] / total);
    return k;
  }();
  return kernel;
}

// `plane` (H by W CV_32FC1) upsampled 2x: sample (x, y) lands on (2x, 2y) unchanged, the samples between by
// the half-sample interpolator, rows then columns (taps past the edge mirror it).
cv::Mat upsampled_twice_band_limited(const cv::Mat& plane) {
  const cv::Mat& kernel = half_sample_kernel();
  const cv::Mat one = cv::Mat::ones(1, 1, CV_32F);
  const cv::Point anchor(kHalfSampleTaps / 2 - 1, 0);
  cv::Mat between;
  cv::sepFilter2D(plane, between, CV_32F, kernel, one, anchor, 0, cv::BORDER_REFLECT_101);
  cv::Mat wide(plane.rows, 2 * plane.cols, CV_32F);
  for (int y = 0; y < plane.rows; ++y) {
    const float* a = plane.ptr<float>(y);
    const float* b = between.ptr<float>(y);
    float* out = wide.ptr<float>(y);
    for (int x = 0; x < plane.cols; ++x) out[2 * x] = a[x], out[2 * x + 1] = b[x];
  }
  cv::sepFilter2D(wide, between, CV_32F, one, kernel.t(), cv::Point(0, kHalfSampleTaps / 2 - 1), 0,
                  cv::BORDER_REFLECT_101);
  cv::Mat fine(2 * plane.rows, 2 * plane.cols, CV_32F);
  for (int y = 0; y < plane.rows; ++y) {
    wide.row(y).copyTo(fine.row(2 * y));
    between.row(y).copyTo(fine.row(2 * y + 1));
  }
  return fine;
}

}  // namespace

void remap_image_band_limited(const cv::Mat& source, const cv::Mat& map, cv::Mat& target) {
  if (source.empty() || source.depth() != CV_32F) throw InvalidArgument("remap: source must be a float32 image");
  if (target.data == source.data && !target.empty()) throw InvalidArgument("remap: target must not alias source");
  if (map.type() != CV_32FC2) throw InvalidArgument("remap: the map must be CV_32FC2");
  std::vector<cv::Mat> planes;
  cv::split(source, planes);
  for (cv::Mat& plane : planes) plane = upsampled_twice_band_limited(plane);
  const cv::Mat fine_map = map * 2.0;
  remap_planes_through(planes, fine_map, target);
}

}  // namespace facesynth
