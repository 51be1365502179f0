#include <facesynth/errors.h>
#include <facesynth/steerable_pyramid.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>

#include "cpu_features.h"
#include "fft.h"

namespace facesynth {
namespace {

using detail::Complex;
constexpr double kPi = 3.14159265358979323846;

// Signed frequency index of row r in a DFT of n rows (numpy's fftfreq convention: Nyquist negative).
int signed_frequency(int index, int n) { return index < (n + 1) / 2 ? index : index - n; }

// Raised-cosine transition: 0 for t <= 0, 1 for t >= 1, sin(π/2 t) between; its partner is sqrt(1 - value²).
double rising(double t) { return t <= 0 ? 0.0 : t >= 1 ? 1.0 : std::sin(0.5 * kPi * t); }
double falling(double t) { return t <= 0 ? 1.0 : t >= 1 ? 0.0 : std::cos(0.5 * kPi * t); }

// A real frequency mask times a constant phase, stored compactly: the gains (CV_32F half spectrum), the span
// of non-zero gains on each row (the masks are zero on large discs and corners), and the bins whose phase is
// 1 instead (self-conjugate bins, whose coefficients must stay real).
struct Mask {
  cv::Mat gain;
  std::vector<std::pair<int, int>> spans;  // per row: [begin, end) columns with non-zero gain
  Complex phase{1.0f, 0.0f};
  std::vector<int> real_bins;               // flat bin indices where the phase is 1
};

// The precomputed masks of one layout, per grid (half spectra).
struct MaskSet {
  std::vector<Mask> highpass;            // K, grid 0: (-i)^n A_k H0
  Mask lowpass0;                         // grid 0: L0
  std::vector<std::vector<Mask>> bands;  // [level][k], grid j: (-i)^n A_k B_j
  std::vector<Mask> lowpass;             // [level], grid j: L_j
};

// Frequency geometry of bin (row, column) of a half spectrum on a grid of `grid` size, in the physical units
// of the original image: radius r (1 at 0.5 cycles/pixel), angle θ, and whether the bin is its own conjugate.
struct Bin {
  double log_radius, angle;
  bool self_conjugate;
};

Bin bin_geometry(int row, int column, cv::Size grid, cv::Size image) {
  const int fy = signed_frequency(row, grid.height);
  int fx = column;
  const bool nyquist_column = grid.width % 2 == 0 && column == grid.width / 2;
  // In the Nyquist column, rows fy and -fy are each other's conjugates only if fx is taken as -W/2 for the
  // negative rows: this keeps the masks Hermitian, so real bands carry exactly the masked spectrum.
  if (nyquist_column && fy < 0) fx = -fx;
  const double u = static_cast<double>(fx) / image.width, v = static_cast<double>(fy) / image.height;
  const double radius = 2.0 * std::hypot(u, v);
  const bool nyquist_row = grid.height % 2 == 0 && row == grid.height / 2;
  return {radius > 0 ? std::log2(radius) : -1e9, std::atan2(v, u),
          (column == 0 || nyquist_column) && (row == 0 || nyquist_row)};
}

double angular_gain(int orientations) {
  const int n = orientations - 1;
  // α² = 2^{2n} (n!)² / (K (2n)!), computed in logs to stay finite for K up to 16.
  const double log_alpha2 = 2 * n * std::log(2.0) + 2 * std::lgamma(n + 1.0) - std::log(double(orientations)) -
                            std::lgamma(2 * n + 1.0);
  return std::exp(0.5 * log_alpha2);
}

void finish_mask(Mask& mask) {
  mask.spans.resize(static_cast<size_t>(mask.gain.rows));
  for (int row = 0; row < mask.gain.rows; ++row) {
    const float* gain = mask.gain.ptr<float>(row);
    int begin = 0, end = mask.gain.cols;
    while (begin < end && gain[begin] == 0.0f) ++begin;
    while (end > begin && gain[end - 1] == 0.0f) --end;
    mask.spans[static_cast<size_t>(row)] = {begin, end};
  }
}

// Mask of radial(ρ) * angular(θ), angular = A_k with phase (-i)^n when `orientation` >= 0, else 1.
Mask make_mask(cv::Size grid, const PyramidLayout& layout, double (*radial)(double log_radius, int level), int level,
               int orientation) {
  const int K = layout.orientations, n = K - 1;
  const double alpha = angular_gain(K);
  const cv::Size half = detail::half_spectrum_size(grid);
  Mask mask;
  mask.gain.create(half, CV_32FC1);
  if (orientation >= 0) {
    static const Complex powers[4] = {{1, 0}, {0, -1}, {-1, 0}, {0, 1}};
    mask.phase = powers[n % 4];
  }
  for (int row = 0; row < half.height; ++row) {
    for (int column = 0; column < half.width; ++column) {
      const Bin bin = bin_geometry(row, column, grid, layout.image_size);
      double gain = radial(bin.log_radius, level);
      if (orientation >= 0) gain *= alpha * std::pow(std::cos(bin.angle - kPi * orientation / K), n);
      mask.gain.at<float>(row, column) = static_cast<float>(gain);
      if (bin.self_conjugate && gain != 0 && mask.phase != Complex(1.0f, 0.0f))
        mask.real_bins.push_back(row * half.width + column);
    }
  }
  finish_mask(mask);
  return mask;
}

double highpass0(double rho, int) { return rising(rho + 1); }
double lowpass0(double rho, int) { return falling(rho + 1); }
double band_radial(double rho, int level) { return rising(rho + level + 2); }
double band_lowpass(double rho, int level) { return falling(rho + level + 2); }

std::shared_ptr<const MaskSet> build_masks(const PyramidLayout& layout) {
  auto masks = std::make_shared<MaskSet>();
  const cv::Size grid0 = layout.image_size;
  for (int k = 0; k < layout.orientations; ++k) masks->highpass.push_back(make_mask(grid0, layout, highpass0, 0, k));
  masks->lowpass0 = make_mask(grid0, layout, lowpass0, 0, -1);
  for (int j = 0; j < layout.levels; ++j) {
    const cv::Size grid = layout.level_size(j);
    masks->bands.emplace_back();
    for (int k = 0; k < layout.orientations; ++k) masks->bands[j].push_back(make_mask(grid, layout, band_radial, j, k));
    masks->lowpass.push_back(make_mask(grid, layout, band_lowpass, j, -1));
  }
  return masks;
}

// Masks depend only on the layout; a handful of recent layouts are kept (2048² costs ~35 MB of masks).
std::shared_ptr<const MaskSet> masks_for(const PyramidLayout& layout) {
  using Key = std::tuple<int, int, int, int>;
  static std::mutex mutex;
  static std::list<std::pair<Key, std::shared_ptr<const MaskSet>>> cache;
  const Key key{layout.image_size.height, layout.image_size.width, layout.levels, layout.orientations};
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->first == key) {
        cache.splice(cache.begin(), cache, it);
        return cache.front().second;
      }
    }
  }
  auto masks = build_masks(layout);  // outside the lock: other layouts need not wait
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace_front(key, masks);
  if (cache.size() > 4) cache.pop_back();
  return masks;
}

// out = scale * phase * gain ∘ spectrum (zero outside the mask's support).
void apply_mask(const cv::Mat& spectrum, const Mask& mask, float scale, cv::Mat& out) {
  out.create(spectrum.size(), CV_32FC2);
  const Complex phase = mask.phase * scale;
  for (int row = 0; row < spectrum.rows; ++row) {
    const Complex* s = spectrum.ptr<Complex>(row);
    const float* g = mask.gain.ptr<float>(row);
    Complex* o = out.ptr<Complex>(row);
    const auto [begin, end] = mask.spans[static_cast<size_t>(row)];
    std::fill(o, o + begin, Complex(0.0f, 0.0f));
    if (phase.imag() == 0.0f) {
      const float p = phase.real();
      for (int i = begin; i < end; ++i) o[i] = Complex(p * g[i] * s[i].real(), p * g[i] * s[i].imag());
    } else {  // purely imaginary phase p·i: (a + ib)·i·p·g = p·g·(-b + ia)
      const float p = phase.imag();
      for (int i = begin; i < end; ++i) o[i] = Complex(-p * g[i] * s[i].imag(), p * g[i] * s[i].real());
    }
    std::fill(o + end, o + spectrum.cols, Complex(0.0f, 0.0f));
  }
  for (int bin : mask.real_bins)
    out.ptr<Complex>()[bin] = scale * mask.gain.ptr<float>()[bin] * spectrum.ptr<Complex>()[bin];
}

// out += scale * conj(phase) * gain ∘ spectrum: the synthesis (adjoint) side of apply_mask.
void accumulate_adjoint(const cv::Mat& spectrum, const Mask& mask, float scale, cv::Mat& out) {
  const Complex phase = std::conj(mask.phase) * scale;
  for (int row = 0; row < spectrum.rows; ++row) {
    const Complex* s = spectrum.ptr<Complex>(row);
    const float* g = mask.gain.ptr<float>(row);
    Complex* o = out.ptr<Complex>(row);
    const auto [begin, end] = mask.spans[static_cast<size_t>(row)];
    if (phase.imag() == 0.0f) {
      const float p = phase.real();
      for (int i = begin; i < end; ++i) o[i] += Complex(p * g[i] * s[i].real(), p * g[i] * s[i].imag());
    } else {
      const float p = phase.imag();
      for (int i = begin; i < end; ++i) o[i] += Complex(-p * g[i] * s[i].imag(), p * g[i] * s[i].real());
    }
  }
  for (int bin : mask.real_bins) {
    Complex& o = out.ptr<Complex>()[bin];
    // Undo the general term added above for this bin, then add the real-phase one.
    const Complex value = spectrum.ptr<Complex>()[bin] * mask.gain.ptr<float>()[bin];
    o += scale * value - phase * value;
  }
}

// spectrum ∘= scale * gain, in place (radial masks: phase 1).
void scale_by(const Mask& mask, float scale, cv::Mat& spectrum) {
  for (int row = 0; row < spectrum.rows; ++row) {
    Complex* s = spectrum.ptr<Complex>(row);
    const float* g = mask.gain.ptr<float>(row);
    for (int i = 0; i < spectrum.cols; ++i) s[i] *= scale * g[i];
  }
}

// Copies the low frequencies of a fine half spectrum into a coarse one (crop), or back (zero-padding).
// The masks vanish on the coarse grid's Nyquist bins, so which side those are assigned to does not matter.
void crop_spectrum(const cv::Mat& fine, cv::Size fine_grid, cv::Size coarse_grid, cv::Mat& coarse) {
  coarse.create(detail::half_spectrum_size(coarse_grid), CV_32FC2);
  for (int row = 0; row < coarse_grid.height; ++row) {
    const int fy = signed_frequency(row, coarse_grid.height);
    const int fine_row = fy >= 0 ? fy : fine_grid.height + fy;
    std::copy_n(fine.ptr<Complex>(fine_row), coarse.cols, coarse.ptr<Complex>(row));
  }
}

void pad_spectrum(const cv::Mat& coarse, cv::Size coarse_grid, cv::Size fine_grid, cv::Mat& fine) {
  fine.create(detail::half_spectrum_size(fine_grid), CV_32FC2);
  fine.setTo(cv::Scalar::all(0));
  for (int row = 0; row < coarse_grid.height; ++row) {
    const int fy = signed_frequency(row, coarse_grid.height);
    const int fine_row = fy >= 0 ? fy : fine_grid.height + fy;
    std::copy_n(coarse.ptr<Complex>(row), coarse.cols, fine.ptr<Complex>(fine_row));
  }
}

}  // namespace

void PyramidLayout::validate() const {
  if (image_size.width < 1 || image_size.height < 1)
    throw InvalidArgument("steerable pyramid: image must be non-empty, got " + std::to_string(image_size.width) +
                          " by " + std::to_string(image_size.height));
  if (orientations < 1 || orientations > 16)
    throw InvalidArgument("steerable pyramid: orientations must be in [1, 16], got " + std::to_string(orientations));
  const int limit = max_levels(image_size);
  if (levels < 1 || levels > limit)
    throw InvalidArgument("steerable pyramid: levels must be in [1, floor(log2(min(H, W))) - 2] = [1, " +
                          std::to_string(limit) + "] for a " + std::to_string(image_size.width) + " by " +
                          std::to_string(image_size.height) + " image, got " + std::to_string(levels));
}

cv::Size PyramidLayout::layer_size(int layer) const {
  if (layer < 0 || layer >= layer_count())
    throw InvalidArgument("steerable pyramid: layer must be in [0, " + std::to_string(layer_count()) + ")");
  if (layer == 0) return level_size(0);
  if (layer == levels + 1) return level_size(levels - 1);
  return level_size(std::max(0, layer - 2));
}

cv::Size PyramidLayout::level_size(int level) const {
  cv::Size size = image_size;
  for (int j = 0; j < level; ++j) size = {(size.width + 1) / 2, (size.height + 1) / 2};
  return size;
}

int PyramidLayout::max_levels(cv::Size size) {
  const int side = std::min(size.width, size.height);
  return side < 1 ? 0 : static_cast<int>(std::floor(std::log2(double(side)))) - 2;
}

SteerablePyramid::SteerablePyramid(const PyramidLayout& layout) : layout_(layout) {
  layout_.validate();
  const int K = layout_.orientations;
  for (int k = 0; k < K; ++k) highpass_bands_.emplace_back(cv::Mat::zeros(layout_.image_size, CV_32FC1));
  for (int j = 0; j < layout_.levels; ++j)
    for (int k = 0; k < K; ++k) bands_.emplace_back(cv::Mat::zeros(layout_.level_size(j), CV_32FC1));
  lowpass_ = cv::Mat::zeros(layout_.level_size(layout_.levels), CV_32FC1);
}

namespace {
// Per-thread spectra reused across calls: fresh multi-megabyte buffers cost more in page faults than the
// arithmetic done in them.
struct Workspace {
  cv::Mat spectrum, scratch;
  std::vector<cv::Mat> levels;
};
Workspace& workspace() {
  thread_local Workspace instance;
  return instance;
}
}  // namespace

SteerablePyramid::SteerablePyramid(const cv::Mat& image, int levels, int orientations)
    : layout_{image.size(), levels, orientations} {
  layout_.validate();
  build(image);
}

void SteerablePyramid::build(const cv::Mat& image) {
  if (image.type() != CV_32FC1)
    throw InvalidArgument("steerable pyramid: image must be one channel of float32 (CV_32FC1)");
  if (image.size() != layout_.image_size)
    throw InvalidArgument("steerable pyramid: image is " + std::to_string(image.cols) + " by " +
                          std::to_string(image.rows) + ", the pyramid's layout " +
                          std::to_string(layout_.image_size.width) + " by " +
                          std::to_string(layout_.image_size.height));
  const auto masks = masks_for(layout_);
  const int K = layout_.orientations;
  Workspace& work = workspace();
  work.levels.resize(static_cast<size_t>(layout_.levels) + 1);
  detail::forward_fft(image, work.levels[0]);
  cv::Mat* spectrum = &work.levels[0];
  highpass_bands_.resize(K);
  for (int k = 0; k < K; ++k) {
    apply_mask(*spectrum, masks->highpass[k], 1.0f / layout_.image_size.area(), work.scratch);
    detail::inverse_fft(work.scratch, layout_.image_size, highpass_bands_[k]);
  }
  scale_by(masks->lowpass0, 1.0f / layout_.image_size.area(), *spectrum);  // now L0 F / N0
  bands_.resize(static_cast<size_t>(layout_.levels) * K);
  for (int j = 0; j < layout_.levels; ++j) {
    const cv::Size grid = layout_.level_size(j);
    for (int k = 0; k < K; ++k) {
      apply_mask(*spectrum, masks->bands[j][k], 1.0f, work.scratch);
      detail::inverse_fft(work.scratch, grid, bands_[static_cast<size_t>(j) * K + k]);
    }
    scale_by(masks->lowpass[j], 1.0f, *spectrum);
    cv::Mat& coarse = work.levels[static_cast<size_t>(j) + 1];
    crop_spectrum(*spectrum, grid, layout_.level_size(j + 1), coarse);
    spectrum = &coarse;
  }
  detail::inverse_fft(*spectrum, layout_.level_size(layout_.levels), lowpass_);
}

void SteerablePyramid::reconstruct(cv::Mat& image) const {
  const auto masks = masks_for(layout_);
  const int K = layout_.orientations;
  Workspace& work = workspace();
  work.levels.resize(static_cast<size_t>(layout_.levels) + 1);
  cv::Size grid = layout_.level_size(layout_.levels);
  cv::Mat* spectrum = &work.levels[static_cast<size_t>(layout_.levels)];
  detail::forward_fft(lowpass_, *spectrum);
  *spectrum *= 1.0 / grid.area();
  for (int j = layout_.levels - 1; j >= 0; --j) {
    const cv::Size fine = layout_.level_size(j);
    cv::Mat& padded = work.levels[static_cast<size_t>(j)];
    pad_spectrum(*spectrum, grid, fine, padded);
    scale_by(masks->lowpass[j], 1.0f, padded);
    for (int k = 0; k < K; ++k) {
      detail::forward_fft(bands_[static_cast<size_t>(j) * K + k], work.scratch);
      accumulate_adjoint(work.scratch, masks->bands[j][k], 1.0f / fine.area(), padded);
    }
    spectrum = &padded;
    grid = fine;
  }
  scale_by(masks->lowpass0, 1.0f, *spectrum);
  for (int k = 0; k < K; ++k) {
    detail::forward_fft(highpass_bands_[k], work.scratch);
    accumulate_adjoint(work.scratch, masks->highpass[k], 1.0f / layout_.image_size.area(), *spectrum);
  }
  detail::inverse_fft(*spectrum, layout_.image_size, image);
}

cv::Mat SteerablePyramid::reconstruct() const {
  cv::Mat image;
  reconstruct(image);
  return image;
}

namespace {

// The squared radial response of layer `layer` at log-radius ρ (see level_contributions).
double layer_response(const PyramidLayout& layout, int layer, double rho) {
  if (layer == 0) return std::pow(highpass0(rho, 0), 2);
  double pass = std::pow(lowpass0(rho, 0), 2);
  const int level = layer - 1;
  for (int j = 0; j < std::min(level, layout.levels); ++j) pass *= std::pow(band_lowpass(rho, j), 2);
  return level < layout.levels ? pass * std::pow(band_radial(rho, level), 2) : pass;
}

}  // namespace

void level_contributions(const cv::Mat& image, const PyramidLayout& layout, std::vector<cv::Mat>& layers) {
  layout.validate();
  if (image.type() != CV_32FC1 || image.size() != layout.image_size)
    throw InvalidArgument("level_contributions: image must be CV_32FC1 of the layout's size");
  cv::Mat spectrum, scratch;
  detail::forward_fft(image, spectrum);
  const float normalisation = 1.0f / layout.image_size.area();
  layers.resize(static_cast<size_t>(layout.layer_count()));
  for (int g = 0; g < layout.layer_count(); ++g) {
    const cv::Size grid = layout.layer_size(g);
    crop_spectrum(spectrum, layout.image_size, grid, scratch);
    for (int row = 0; row < scratch.rows; ++row) {
      Complex* bins = scratch.ptr<Complex>(row);
      for (int column = 0; column < scratch.cols; ++column)
        bins[column] *= normalisation *
                        float(layer_response(layout, g, bin_geometry(row, column, grid, layout.image_size).log_radius));
    }
    detail::inverse_fft(scratch, grid, layers[size_t(g)]);
  }
}

void upsample_layer(const cv::Mat& layer, const PyramidLayout& layout, int index, cv::Mat& out) {
  const cv::Size grid = layout.layer_size(index);
  if (layer.type() != CV_32FC1 || layer.size() != grid)
    throw InvalidArgument("upsample_layer: layer must be CV_32FC1 of its layer_size");
  cv::Mat spectrum, padded;
  detail::forward_fft(layer, spectrum);
  spectrum *= 1.0 / grid.area();
  pad_spectrum(spectrum, grid, layout.image_size, padded);
  detail::inverse_fft(padded, layout.image_size, out);
}

namespace {

// Lanczos-8 at the half-sample offsets 0.5, 1.5, ..., 7.5, normalised so the 16 taps sum to one.
constexpr int kHalfTaps = 8;
std::array<float, kHalfTaps> half_sample_taps() {
  std::array<double, kHalfTaps> taps{};
  double total = 0;
  for (int k = 0; k < kHalfTaps; ++k) {
    const double x = (k + 0.5) * M_PI;
    taps[size_t(k)] = std::sin(x) / x * std::sin(x / kHalfTaps) / (x / kHalfTaps);
    total += 2 * taps[size_t(k)];
  }
  std::array<float, kHalfTaps> out{};
  for (int k = 0; k < kHalfTaps; ++k) out[size_t(k)] = float(taps[size_t(k)] / total);
  return out;
}

}  // namespace

namespace {
// An odd fine row: out[x] (=|+=) Σ_k taps[k] (above[k][x] + below[k][x]), the sum in tap order — the portable
// build and the AVX2 one (8 samples per step, the 16 source rows held in registers' worth of loads) do the
// same IEEE operations in the same order, so they agree to the bit.
// Samples [begin, n) (the AVX2 build hands its tail to this one).
void odd_row_portable(const float* const* above, const float* const* below, const float* taps, int begin, int n,
                      bool accumulate, float* out) {
  for (int x = begin; x < n; ++x) {
    float sum = taps[0] * (above[0][x] + below[0][x]);
    for (int k = 1; k < kHalfTaps; ++k) sum = sum + taps[k] * (above[k][x] + below[k][x]);
    out[x] = accumulate ? out[x] + sum : sum;
  }
}

#if FACESYNTH_X86_SIMD
__attribute__((target("avx2"))) void odd_row_avx2(const float* const* above, const float* const* below,
                                                  const float* taps, int begin, int n, bool accumulate, float* out) {
  __m256 t[kHalfTaps];
  for (int k = 0; k < kHalfTaps; ++k) t[k] = _mm256_set1_ps(taps[k]);
  int x = begin;
  for (; x + 8 <= n; x += 8) {
    __m256 sum = _mm256_mul_ps(t[0], _mm256_add_ps(_mm256_loadu_ps(above[0] + x), _mm256_loadu_ps(below[0] + x)));
    for (int k = 1; k < kHalfTaps; ++k)
      sum = _mm256_add_ps(sum, _mm256_mul_ps(t[k], _mm256_add_ps(_mm256_loadu_ps(above[k] + x), _mm256_loadu_ps(below[k] + x))));
    _mm256_storeu_ps(out + x, accumulate ? _mm256_add_ps(_mm256_loadu_ps(out + x), sum) : sum);
  }
  odd_row_portable(above, below, taps, x, n, accumulate, out);
}
#endif

// A coarse row doubled along x: out[2j] = p[j], out[2j + 1] = Σ_k taps[k] (p[j - k] + p[j + 1 + k]) in tap
// order (p padded by kHalfTaps on both sides); portable and AVX2 builds agree to the bit.
void interleave_row_portable(const float* p, const float* taps, int n, float* out) {
  for (int j = 0; j < n; ++j) {
    float odd = taps[0] * (p[j] + p[j + 1]);
    for (int k = 1; k < kHalfTaps; ++k) odd = odd + taps[k] * (p[j - k] + p[j + 1 + k]);
    out[2 * j] = p[j];
    out[2 * j + 1] = odd;
  }
}

#if FACESYNTH_X86_SIMD
__attribute__((target("avx2"))) void interleave_row_avx2(const float* p, const float* taps, int n, float* out) {
  __m256 t[kHalfTaps];
  for (int k = 0; k < kHalfTaps; ++k) t[k] = _mm256_set1_ps(taps[k]);
  int j = 0;
  for (; j + 8 <= n; j += 8) {
    const __m256 even = _mm256_loadu_ps(p + j);
    __m256 odd = _mm256_mul_ps(t[0], _mm256_add_ps(even, _mm256_loadu_ps(p + j + 1)));
    for (int k = 1; k < kHalfTaps; ++k)
      odd = _mm256_add_ps(odd, _mm256_mul_ps(t[k], _mm256_add_ps(_mm256_loadu_ps(p + j - k), _mm256_loadu_ps(p + j + 1 + k))));
    const __m256 low = _mm256_unpacklo_ps(even, odd), high = _mm256_unpackhi_ps(even, odd);
    _mm256_storeu_ps(out + 2 * j, _mm256_permute2f128_ps(low, high, 0x20));
    _mm256_storeu_ps(out + 2 * j + 8, _mm256_permute2f128_ps(low, high, 0x31));
  }
  interleave_row_portable(p + j, taps, n - j, out + 2 * j);
}
#endif

using InterleaveRow = void (*)(const float*, const float*, int, float*);
InterleaveRow interleave_row_kernel() {
  return detail::fastest_build<InterleaveRow>(interleave_row_portable, FACESYNTH_X86_BUILD(interleave_row_avx2));
}

using OddRow = void (*)(const float* const*, const float* const*, const float*, int, int, bool, float*);
OddRow odd_row_kernel() { return detail::fastest_build<OddRow>(odd_row_portable, FACESYNTH_X86_BUILD(odd_row_avx2)); }
}  // namespace

void TwiceUpsampler::prepare(const cv::Mat& coarse) {
  if (coarse.type() != CV_32FC1 || coarse.empty()) throw InvalidArgument("TwiceUpsampler: coarse must be non-empty CV_32FC1");
  static const std::array<float, kHalfTaps> taps = half_sample_taps();
  const int h = coarse.rows, w = coarse.cols;
  thread_local std::vector<float> padded;
  along_x_.create(h, 2 * w, CV_32FC1);
  padded.resize(size_t(w + 2 * kHalfTaps));
  for (int y = 0; y < h; ++y) {
    const float* in = coarse.ptr<float>(y);
    // Periodic padding: only the 2 x kHalfTaps wrapped samples need the modulo (it was per sample).
    std::copy(in, in + w, padded.begin() + kHalfTaps);
    for (int k = 1; k <= kHalfTaps; ++k) {
      padded[size_t(kHalfTaps - k)] = in[((-k % w) + w) % w];
      padded[size_t(kHalfTaps + w - 1 + k)] = in[(w - 1 + k) % w];
    }
    interleave_row_kernel()(padded.data() + kHalfTaps, taps.data(), w, along_x_.ptr<float>(y));
  }
}

void TwiceUpsampler::row(int Y, float* out, bool accumulate) const {
  static const std::array<float, kHalfTaps> taps = half_sample_taps();
  const int h = along_x_.rows, W = along_x_.cols;
  if (Y < 0 || Y >= 2 * h) throw InvalidArgument("TwiceUpsampler: row " + std::to_string(Y) + " outside [0, " + std::to_string(2 * h) + ")");
  const int j = Y / 2;
  if (Y % 2 == 0) {
    const float* in = along_x_.ptr<float>(j);
    if (accumulate)
      for (int x = 0; x < W; ++x) out[x] += in[x];
    else
      std::copy(in, in + W, out);
    return;
  }
  const float* above[kHalfTaps];
  const float* below[kHalfTaps];
  for (int k = 0; k < kHalfTaps; ++k) above[k] = along_x_.ptr<float>(((j - k) % h + h) % h), below[k] = along_x_.ptr<float>((j + 1 + k) % h);
  odd_row_kernel()(above, below, taps.data(), 0, W, accumulate, out);
}

void add_upsampled_twice(const cv::Mat& coarse, cv::Mat& fine) {
  if (coarse.type() != CV_32FC1 || fine.type() != CV_32FC1 || fine.rows != 2 * coarse.rows ||
      fine.cols != 2 * coarse.cols)
    throw InvalidArgument("add_upsampled_twice: coarse h by w and fine 2h by 2w, both CV_32FC1");
  thread_local TwiceUpsampler upsampler;
  upsampler.prepare(coarse);
  for (int Y = 0; Y < fine.rows; ++Y) upsampler.row(Y, fine.ptr<float>(Y), true);
}

namespace {
void check_index(int value, int limit, const char* what) {
  if (value < 0 || value >= limit)
    throw InvalidArgument(std::string("steerable pyramid: ") + what + " must be in [0, " + std::to_string(limit) +
                          "), got " + std::to_string(value));
}
}  // namespace

const cv::Mat& SteerablePyramid::band(int level, int orientation) const {
  check_index(level, layout_.levels, "level");
  check_index(orientation, layout_.orientations, "orientation");
  return bands_[static_cast<size_t>(level) * layout_.orientations + orientation];
}
cv::Mat& SteerablePyramid::band(int level, int orientation) {
  return const_cast<cv::Mat&>(std::as_const(*this).band(level, orientation));
}
const cv::Mat& SteerablePyramid::highpass_band(int orientation) const {
  check_index(orientation, layout_.orientations, "orientation");
  return highpass_bands_[orientation];
}
cv::Mat& SteerablePyramid::highpass_band(int orientation) {
  return const_cast<cv::Mat&>(std::as_const(*this).highpass_band(orientation));
}
cv::Mat SteerablePyramid::highpass() const {
  cv::Mat sum = cv::Mat::zeros(layout_.image_size, CV_32FC1);
  for (const auto& band : highpass_bands_) sum += band;
  return sum;
}
const cv::Mat& SteerablePyramid::subband(int f) const {
  check_index(f, layout_.subband_count(), "sub-band");
  const int K = layout_.orientations;
  if (f < K) return highpass_bands_[f];
  if (f < (layout_.levels + 1) * K) return bands_[f - K];
  return lowpass_;
}
cv::Mat& SteerablePyramid::subband(int f) { return const_cast<cv::Mat&>(std::as_const(*this).subband(f)); }

}  // namespace facesynth
