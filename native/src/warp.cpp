#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/warp.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "cpu_features.h"

namespace facesynth {
namespace {

// The smallest local area ratio (target to source) a warp may have before the fold guard steps in.
constexpr double kFoldJacobian = 0.02;

// The groups of n points that `linked(i, j)` (i < j) joins, transitively (union-find): for each point the
// index of its group's representative, equal for all members.
template <typename Linked>
std::vector<Eigen::Index> transitive_groups(Eigen::Index n, Linked linked) {
  std::vector<Eigen::Index> parent(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) parent[size_t(i)] = i;
  const auto root = [&](Eigen::Index i) {
    while (parent[size_t(i)] != i) i = parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
    return i;
  };
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (linked(i, j)) parent[size_t(root(j))] = root(i);
  for (Eigen::Index i = 0; i < n; ++i) parent[size_t(i)] = root(i);
  return parent;
}

// The TPS kernel U(r) = r² log r² of the squared distance, with log computed by facesynth itself: a
// warp map evaluates it ~7 million times per 2048² frame, and glibc's scalar log was 94 % of the map's cost.
// log v = e ln 2 + 2 atanh((m - 1) / (m + 1)) for v = m 2^e, m in [√½, √2) (found from v's bits offset by
// √½'s, as fdlibm's log does, without a compare and select): |s| < 0.172, so nine terms of the atanh
// series are exact to 3e-16 relative, summed by Horner's rule in fused multiply-adds. Sums over centres
// accumulate in kKernelLanes lanes (centre i in lane i mod 8), reduced ((0+4) + (2+6)) + ((1+5) + (3+7)).
// The portable, AVX2 and AVX-512 builds below do the same IEEE operations in the same order (std::fma in the
// portable one; the core is built without contraction), so they agree to the bit.
constexpr int kKernelLanes = 8;
constexpr double kLn2 = 0.69314718055994530942;
constexpr uint64_t kSqrtHalfBits = 0x3FE6A09E667F3BCDull;           // √½, rounded down
constexpr uint64_t kReductionOffset = 0x3FF0000000000000ull - kSqrtHalfBits;
constexpr double kAtanhSeries[9] = {2.0, 2.0 / 3, 2.0 / 5, 2.0 / 7, 2.0 / 9, 2.0 / 11, 2.0 / 13, 2.0 / 15, 2.0 / 17};
constexpr double kTwo52Plus1023 = 4503599627371519.0;  // 2^52 + 1023: the double of bits 0x433 << 52 | (e + 1023), less e

namespace portable {
inline double tps_kernel(double squared_distance) {
  if (!(squared_distance >= std::numeric_limits<double>::min())) return 0.0;  // zero (and subnormals: U ≈ 0)
  uint64_t bits;
  std::memcpy(&bits, &squared_distance, sizeof bits);
  bits += kReductionOffset;  // carries into the exponent exactly when the mantissa is at least √2
  const uint64_t exponent_bits = (bits >> 52) | 0x4330000000000000ull;
  double exponent;
  std::memcpy(&exponent, &exponent_bits, sizeof exponent);
  exponent = exponent - kTwo52Plus1023;
  bits = (bits & 0x000FFFFFFFFFFFFFull) + kSqrtHalfBits;
  double m;
  std::memcpy(&m, &bits, sizeof m);
  const double t = (m - 1.0) / (m + 1.0), t2 = t * t;
  double series = kAtanhSeries[8];
  for (int k = 7; k >= 0; --k) series = std::fma(series, t2, kAtanhSeries[k]);
  return squared_distance * std::fma(exponent, kLn2, t * series);
}

inline double squared_distance(double dx, double dy) { return std::fma(dx, dx, dy * dy); }

inline double reduce_lanes(const double a[kKernelLanes]) {
  return ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]));
}

// Σ_i w_i U(|p - c_i|²) over `count` centres (a multiple of kKernelLanes).
void kernel_sum(const double* cx, const double* cy, const double* wx, const double* wy, int count, double px,
                double py, double* sum) {
  double ax[kKernelLanes] = {}, ay[kKernelLanes] = {};
  for (int i = 0; i < count; i += kKernelLanes)
    for (int l = 0; l < kKernelLanes; ++l) {
      const double u = tps_kernel(squared_distance(px - cx[i + l], py - cy[i + l]));
      ax[l] = std::fma(wx[i + l], u, ax[l]);
      ay[l] = std::fma(wy[i + l], u, ay[l]);
    }
  sum[0] = reduce_lanes(ax);
  sum[1] = reduce_lanes(ay);
}

// One centre's term at `count` positions (a multiple of kKernelLanes): ox[j] += wx U(|p_j - c|²), oy likewise.
void terms_at(const double* px, const double* py, int count, double cx, double cy, double wx, double wy, double* ox,
              double* oy) {
  for (int j = 0; j < count; ++j) {
    const double u = tps_kernel(squared_distance(px[j] - cx, py[j] - cy));
    ox[j] = std::fma(wx, u, ox[j]);
    oy[j] = std::fma(wy, u, oy[j]);
  }
}
}  // namespace portable

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
namespace avx2 {
__attribute__((target("avx2,fma"))) inline __m256d tps_kernel(__m256d d2) {
  const __m256i bits = _mm256_add_epi64(_mm256_castpd_si256(d2), _mm256_set1_epi64x(int64_t(kReductionOffset)));
  const __m256d exponent = _mm256_sub_pd(
      _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(bits, 52), _mm256_set1_epi64x(0x4330000000000000ll))),
      _mm256_set1_pd(kTwo52Plus1023));
  const __m256d m = _mm256_castsi256_pd(_mm256_add_epi64(
      _mm256_and_si256(bits, _mm256_set1_epi64x(0x000FFFFFFFFFFFFFll)), _mm256_set1_epi64x(int64_t(kSqrtHalfBits))));
  const __m256d one = _mm256_set1_pd(1.0);
  const __m256d t = _mm256_div_pd(_mm256_sub_pd(m, one), _mm256_add_pd(m, one)), t2 = _mm256_mul_pd(t, t);
  __m256d series = _mm256_set1_pd(kAtanhSeries[8]);
  for (int k = 7; k >= 0; --k) series = _mm256_fmadd_pd(series, t2, _mm256_set1_pd(kAtanhSeries[k]));
  const __m256d log = _mm256_fmadd_pd(exponent, _mm256_set1_pd(kLn2), _mm256_mul_pd(t, series));
  const __m256d normal = _mm256_cmp_pd(d2, _mm256_set1_pd(std::numeric_limits<double>::min()), _CMP_GE_OQ);
  return _mm256_and_pd(_mm256_mul_pd(d2, log), normal);
}

__attribute__((target("avx2,fma"))) inline __m256d squared_distance(__m256d dx, __m256d dy) {
  return _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy));
}

// ((0+4) + (2+6)) + ((1+5) + (3+7)) of lanes 0-3 in `low` and 4-7 in `high`.
__attribute__((target("avx2,fma"))) inline double reduce_lanes(__m256d low, __m256d high) {
  const __m256d s = _mm256_add_pd(low, high);  // 0+4, 1+5, 2+6, 3+7
  const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd(s, 1));  // (0+4)+(2+6), (1+5)+(3+7)
  return _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
}

__attribute__((target("avx2,fma"))) void kernel_sum(const double* cx, const double* cy, const double* wx,
                                                    const double* wy, int count, double px, double py, double* sum) {
  const __m256d x = _mm256_set1_pd(px), y = _mm256_set1_pd(py);
  __m256d ax[2] = {_mm256_setzero_pd(), _mm256_setzero_pd()}, ay[2] = {_mm256_setzero_pd(), _mm256_setzero_pd()};
  for (int i = 0; i < count; i += kKernelLanes)
    for (int h = 0; h < 2; ++h) {
      const int j = i + 4 * h;
      const __m256d u = tps_kernel(
          squared_distance(_mm256_sub_pd(x, _mm256_loadu_pd(cx + j)), _mm256_sub_pd(y, _mm256_loadu_pd(cy + j))));
      ax[h] = _mm256_fmadd_pd(_mm256_loadu_pd(wx + j), u, ax[h]);
      ay[h] = _mm256_fmadd_pd(_mm256_loadu_pd(wy + j), u, ay[h]);
    }
  sum[0] = reduce_lanes(ax[0], ax[1]);
  sum[1] = reduce_lanes(ay[0], ay[1]);
}

__attribute__((target("avx2,fma"))) void terms_at(const double* px, const double* py, int count, double cx,
                                                  double cy, double wx, double wy, double* ox, double* oy) {
  const __m256d x = _mm256_set1_pd(cx), y = _mm256_set1_pd(cy), weight_x = _mm256_set1_pd(wx),
                weight_y = _mm256_set1_pd(wy);
  for (int j = 0; j < count; j += 4) {
    const __m256d u = tps_kernel(
        squared_distance(_mm256_sub_pd(_mm256_loadu_pd(px + j), x), _mm256_sub_pd(_mm256_loadu_pd(py + j), y)));
    _mm256_storeu_pd(ox + j, _mm256_fmadd_pd(weight_x, u, _mm256_loadu_pd(ox + j)));
    _mm256_storeu_pd(oy + j, _mm256_fmadd_pd(weight_y, u, _mm256_loadu_pd(oy + j)));
  }
}
}  // namespace avx2

// The same with 8 lanes per instruction: twice the terms per operation, which is what bounds the map's nodes.
namespace avx512 {
// (The masked forms of the shift and the extract, with all lanes kept: GCC 12's unmasked ones warn of an
// uninitialised operand, GCC bug 105593.)
#define FACESYNTH_AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx2,fma")))
FACESYNTH_AVX512 inline __m512d tps_kernel(__m512d d2) {
  const __m512i bits = _mm512_add_epi64(_mm512_castpd_si512(d2), _mm512_set1_epi64(int64_t(kReductionOffset)));
  const __m512d exponent = _mm512_sub_pd(
      _mm512_castsi512_pd(_mm512_or_si512(_mm512_maskz_srli_epi64(0xFF, bits, 52), _mm512_set1_epi64(0x4330000000000000ll))),
      _mm512_set1_pd(kTwo52Plus1023));
  const __m512d m = _mm512_castsi512_pd(_mm512_add_epi64(
      _mm512_and_si512(bits, _mm512_set1_epi64(0x000FFFFFFFFFFFFFll)), _mm512_set1_epi64(int64_t(kSqrtHalfBits))));
  const __m512d one = _mm512_set1_pd(1.0);
  const __m512d t = _mm512_div_pd(_mm512_sub_pd(m, one), _mm512_add_pd(m, one)), t2 = _mm512_mul_pd(t, t);
  __m512d series = _mm512_set1_pd(kAtanhSeries[8]);
  for (int k = 7; k >= 0; --k) series = _mm512_fmadd_pd(series, t2, _mm512_set1_pd(kAtanhSeries[k]));
  const __m512d log = _mm512_fmadd_pd(exponent, _mm512_set1_pd(kLn2), _mm512_mul_pd(t, series));
  const __mmask8 normal = _mm512_cmp_pd_mask(d2, _mm512_set1_pd(std::numeric_limits<double>::min()), _CMP_GE_OQ);
  return _mm512_maskz_mul_pd(normal, d2, log);
}

FACESYNTH_AVX512 inline __m512d squared_distance(__m512d dx, __m512d dy) {
  return _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
}

FACESYNTH_AVX512 void kernel_sum(const double* cx, const double* cy, const double* wx, const double* wy, int count,
                                 double px, double py, double* sum) {
  const __m512d x = _mm512_set1_pd(px), y = _mm512_set1_pd(py);
  __m512d ax = _mm512_setzero_pd(), ay = _mm512_setzero_pd();
  for (int i = 0; i < count; i += kKernelLanes) {
    const __m512d u = tps_kernel(
        squared_distance(_mm512_sub_pd(x, _mm512_loadu_pd(cx + i)), _mm512_sub_pd(y, _mm512_loadu_pd(cy + i))));
    ax = _mm512_fmadd_pd(_mm512_loadu_pd(wx + i), u, ax);
    ay = _mm512_fmadd_pd(_mm512_loadu_pd(wy + i), u, ay);
  }
  sum[0] = avx2::reduce_lanes(_mm512_maskz_extractf64x4_pd(0xF, ax, 0), _mm512_maskz_extractf64x4_pd(0xF, ax, 1));
  sum[1] = avx2::reduce_lanes(_mm512_maskz_extractf64x4_pd(0xF, ay, 0), _mm512_maskz_extractf64x4_pd(0xF, ay, 1));
}

FACESYNTH_AVX512 void terms_at(const double* px, const double* py, int count, double cx, double cy, double wx,
                               double wy, double* ox, double* oy) {
  const __m512d x = _mm512_set1_pd(cx), y = _mm512_set1_pd(cy), weight_x = _mm512_set1_pd(wx),
                weight_y = _mm512_set1_pd(wy);
  for (int j = 0; j < count; j += kKernelLanes) {
    const __m512d u = tps_kernel(
        squared_distance(_mm512_sub_pd(_mm512_loadu_pd(px + j), x), _mm512_sub_pd(_mm512_loadu_pd(py + j), y)));
    _mm512_storeu_pd(ox + j, _mm512_fmadd_pd(weight_x, u, _mm512_loadu_pd(ox + j)));
    _mm512_storeu_pd(oy + j, _mm512_fmadd_pd(weight_y, u, _mm512_loadu_pd(oy + j)));
  }
}
#undef FACESYNTH_AVX512
}  // namespace avx512
#endif

using TermsAt = void (*)(const double*, const double*, int, double, double, double, double, double*, double*);

TermsAt terms_at() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (detail::has_avx512()) return avx512::terms_at;
  if (detail::has_avx2_fma_f16c()) return avx2::terms_at;
#endif
  return portable::terms_at;
}

using KernelSum = void (*)(const double*, const double*, const double*, const double*, int, double, double, double*);

KernelSum kernel_sum() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (detail::has_avx512()) return avx512::kernel_sum;
  if (detail::has_avx2_fma_f16c()) return avx2::kernel_sum;
#endif
  return portable::kernel_sum;
}

}  // namespace

ThinPlateSpline::ThinPlateSpline(const Points& from, const Points& to, double regularization) {
  const Eigen::Index n = from.rows();
  if (n < 3 || to.rows() != n)
    throw InvalidArgument("thin-plate spline: needs N >= 3 point pairs with equal counts, got " +
                          std::to_string(n) + " and " + std::to_string(to.rows()));
  if (!(regularization >= 0)) throw InvalidArgument("thin-plate spline: regularization must be >= 0");
  check_finite(from, "thin-plate spline source points");
  check_finite(to, "thin-plate spline target points");
  // Normalise to zero mean and unit RMS radius, so the system is well conditioned at any image size.
  offset_ = from.colwise().mean().transpose();
  centres_ = from.rowwise() - offset_.transpose();
  scale_ = std::sqrt(centres_.rowwise().squaredNorm().mean());
  if (!(scale_ > 0)) throw InvalidArgument("thin-plate spline: all points coincide");
  centres_ /= scale_;

  Eigen::MatrixXd P(n, 3);
  P << Eigen::VectorXd::Ones(n), centres_;
  if (Eigen::JacobiSVD<Eigen::MatrixXd>(P).singularValues()(2) < 1e-9 * std::sqrt(double(n)))
    throw InvalidArgument("thin-plate spline: the points are collinear; a 2-D warp needs points spanning an area");
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if ((centres_.row(i) - centres_.row(j)).squaredNorm() < 1e-18 && (to.row(i) - to.row(j)).norm() > 1e-9)
        throw InvalidArgument("thin-plate spline: points " + std::to_string(i) + " and " + std::to_string(j) +
                              " coincide but must move to different places");

  Eigen::MatrixXd system = Eigen::MatrixXd::Zero(n + 3, n + 3);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) system(i, j) = portable::tps_kernel((centres_.row(i) - centres_.row(j)).squaredNorm());
  system.topLeftCorner(n, n).diagonal().array() += regularization;
  system.topRightCorner(n, 3) = P;
  system.bottomLeftCorner(3, n) = P.transpose();
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 3, 2);
  rhs.topRows(n) = to;
  // Exact duplicates make the system singular yet consistent: a rank-revealing solver handles them.
  const Eigen::MatrixXd solution = system.colPivHouseholderQr().solve(rhs);
  weights_ = solution.topRows(n);
  affine_ = solution.bottomRows(3);
  // Structure-of-arrays copies padded to whole lanes (zero weight: the padding adds exact zeros).
  const size_t padded = size_t((n + kKernelLanes - 1) / kKernelLanes * kKernelLanes);
  lanes_.assign(4 * padded, 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    lanes_[size_t(i)] = centres_(i, 0);
    lanes_[padded + size_t(i)] = centres_(i, 1);
    lanes_[2 * padded + size_t(i)] = weights_(i, 0);
    lanes_[3 * padded + size_t(i)] = weights_(i, 1);
  }
}

Eigen::Vector2d ThinPlateSpline::operator()(const Eigen::Vector2d& x) const {
  const Eigen::Vector2d p = (x - offset_) / scale_;
  Eigen::Vector2d value = affine_.row(0).transpose() + p.x() * affine_.row(1).transpose() +
                          p.y() * affine_.row(2).transpose();
  static const KernelSum sum_kernel = kernel_sum();
  const size_t padded = lanes_.size() / 4;
  double sum[2];
  sum_kernel(lanes_.data(), lanes_.data() + padded, lanes_.data() + 2 * padded, lanes_.data() + 3 * padded,
             int(padded), p.x(), p.y(), sum);
  return value + Eigen::Vector2d(sum[0], sum[1]);
}

void ThinPlateSpline::sum_terms(const int* subset, int subset_size, const Eigen::Vector2d* x, int count,
                                Eigen::Vector2d* out) const {
  // Vectorised over the positions (a corrected cell has many pixels and few near centres), the centres
  // summed in subset order.
  static const TermsAt kernel = terms_at();
  const size_t padded = size_t((count + kKernelLanes - 1) / kKernelLanes * kKernelLanes);
  thread_local std::vector<double> lanes;  // x, y, sum x, sum y: 4 arrays of `padded`
  lanes.resize(4 * padded);
  double *px = lanes.data(), *py = px + padded, *ox = py + padded, *oy = ox + padded;
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector2d p = (x[j] - offset_) / scale_;
    px[j] = p.x(), py[j] = p.y();
  }
  // The padding lanes read the origin (finite; their sums are dropped); the sums start at zero.
  std::fill(px + count, px + padded, 0.0), std::fill(py + count, py + padded, 0.0);
  std::fill(ox, ox + 2 * padded, 0.0);
  for (int k = 0; k < subset_size; ++k) {
    const int i = subset[k];
    kernel(px, py, int(padded), centres_(i, 0), centres_(i, 1), weights_(i, 0), weights_(i, 1), ox, oy);
  }
  for (int j = 0; j < count; ++j) out[j] = Eigen::Vector2d(ox[j], oy[j]);
}

Eigen::Vector2d ThinPlateSpline::sum_terms_at(const int* subset, int subset_size, const Eigen::Vector2d& x) const {
  // The subset gathered into lanes (zero weight in the padding), then one vectorised kernel sum: Newton
  // on the inverse map calls this at every node near a centre.
  static const KernelSum kernel = kernel_sum();
  constexpr int kGathered = 64;
  const Eigen::Vector2d p = (x - offset_) / scale_;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int first = 0; first < subset_size; first += kGathered) {
    const int n = std::min(kGathered, subset_size - first);
    const int padded = (n + kKernelLanes - 1) / kKernelLanes * kKernelLanes;
    double cx[kGathered], cy[kGathered], wx[kGathered], wy[kGathered];
    for (int k = 0; k < n; ++k) {
      const int i = subset[first + k];
      cx[k] = centres_(i, 0), cy[k] = centres_(i, 1), wx[k] = weights_(i, 0), wy[k] = weights_(i, 1);
    }
    for (int k = n; k < padded; ++k) cx[k] = cy[k] = wx[k] = wy[k] = 0.0;
    double part[2];
    kernel(cx, cy, wx, wy, padded, p.x(), p.y(), part);
    sum += Eigen::Vector2d(part[0], part[1]);
  }
  return sum;
}

Points ThinPlateSpline::operator()(const Points& x) const {
  check_finite(x, "thin-plate spline positions");
  Points values(x.rows(), 2);
  cv::parallel_for_(cv::Range(0, int(x.rows())), [&](const cv::Range& rows) {
    for (int i = rows.start; i < rows.end; ++i) values.row(i) = (*this)(Eigen::Vector2d(x(i, 0), x(i, 1))).transpose();
  });
  return values;
}

namespace {

// Separable Keys cubic convolution (a = -1/2: exact for quadratics, C1) of the node grid, which has `ring`
// extra rings outside the image so the interpolation never clamps; the TPS is smooth, so the interpolation
// error is far below a pixel (tested against direct evaluation).
constexpr int kRing = 2;
void keys_weights(double t, double weights[4]) {
  weights[0] = ((-0.5 * t + 1.0) * t - 0.5) * t;
  weights[1] = (1.5 * t - 2.5) * t * t + 1.0;
  weights[2] = ((-1.5 * t + 2.0) * t + 0.5) * t;
  weights[3] = (0.5 * t - 0.5) * t * t;
}
// Their derivatives by t.
void keys_slopes(double t, double slopes[4]) {
  slopes[0] = (-1.5 * t + 2.0) * t - 0.5;
  slopes[1] = (4.5 * t - 5.0) * t;
  slopes[2] = (-4.5 * t + 4.0) * t + 0.5;
  slopes[3] = (1.5 * t - 1.0) * t;
}
void cubic_taps(int pixel, int step, int& first, double weights[4]) {
  const double u = double(pixel) / step + kRing;
  first = static_cast<int>(std::floor(u)) - 1;
  keys_weights(u - std::floor(u), weights);
}
int node_count(int pixels, int step) { return (pixels - 1) / step + 1 + 2 * kRing; }

// Cells within this many cells of a centre are corrected exactly (see near_centres).
constexpr int kNearCells = 3;

// What a map and its inverse are both made from: the point pairs after merging, the spline after the fold
// guard, and the spline at the grid's nodes (node (i, j) at ((j - kRing) step, (i - kRing) step)).
struct NodeGrid {
  Points target, source;
  std::unique_ptr<ThinPlateSpline> spline;
  cv::Mat nodes;  // rows by columns, CV_64FC2; empty at grid_step 1 (no grid)
};

NodeGrid fit_node_grid(const Points& target_points, const Points& source_points, cv::Size target_size,
                       const WarpOptions& options) {
  if (target_size.width < 1 || target_size.height < 1) throw InvalidArgument("warp: empty target size");
  if (options.grid_step < 1 || options.grid_step > 64)
    throw InvalidArgument("warp: grid_step must be in [1, 64], got " + std::to_string(options.grid_step));
  NodeGrid grid;
  grid.target = target_points, grid.source = source_points;
  if (options.merge_distance > 0)
    merge_close_points(target_points, source_points, options.merge_distance, options.merge_stretch, grid.target, grid.source);
  grid.spline = std::make_unique<ThinPlateSpline>(grid.target, grid.source, options.regularization);
  const int step = options.grid_step;
  if (step == 1) return grid;  // evaluated exactly at every pixel
  // Nodes every `step` pixels, with two extra rings outside the image so cubic interpolation never clamps.
  const int columns = node_count(target_size.width, step), rows = node_count(target_size.height, step);
  cv::Mat& coarse = grid.nodes;
  coarse.create(rows, columns, CV_64FC2);
  const auto evaluate_nodes = [&] {
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i)
        for (int j = 0; j < columns; ++j) {
          const Eigen::Vector2d s = (*grid.spline)(Eigen::Vector2d(double(j - kRing) * step, double(i - kRing) * step));
          coarse.at<cv::Vec2d>(i, j) = cv::Vec2d(s.x(), s.y());
        }
    });
  };
  evaluate_nodes();
  // Fold guard: points that cross each other (an edited jaw pulled into the eyes, empties dragged past one
  // another) make the interpolating spline fold the image over itself — ghost contours, torn skin. While the
  // map's Jacobian determinant at the nodes falls below kFoldJacobian, the spline is refitted with a
  // regularisation ten times larger (it then approximates the points instead of hitting them). Warps that do
  // not fold are untouched.
  if (options.fold_guard) {
    const auto smallest_jacobian = [&] {
      double smallest = std::numeric_limits<double>::infinity();
      for (int i = kRing; i + 1 < rows - kRing; ++i)
        for (int j = kRing; j + 1 < columns - kRing; ++j) {
          const cv::Vec2d here = coarse.at<cv::Vec2d>(i, j);
          const cv::Vec2d dx = (coarse.at<cv::Vec2d>(i, j + 1) - here) / step;
          const cv::Vec2d dy = (coarse.at<cv::Vec2d>(i + 1, j) - here) / step;
          smallest = std::min(smallest, dx[0] * dy[1] - dx[1] * dy[0]);
        }
      return smallest;
    };
    double lambda = std::max(options.regularization, 1e-6);
    for (int attempt = 0; attempt < 10 && smallest_jacobian() < kFoldJacobian; ++attempt, lambda *= 10) {
      grid.spline = std::make_unique<ThinPlateSpline>(grid.target, grid.source, lambda);
      evaluate_nodes();
    }
  }
  return grid;
}

// One output row from four node rows: out = (w0 r0 + w1 r1) + (w2 r2 + w3 r3), in that order on every
// path. The AVX2 build has no FMA, so it rounds as the portable one does (the frame is bit-identical).
__attribute__((always_inline)) inline void blend_rows_body(const float* const* r, const float* w, int count, float* out) {
  const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
  const float *r0 = r[0], *r1 = r[1], *r2 = r[2], *r3 = r[3];
  for (int x = 0; x < count; ++x) out[x] = ((w0 * r0[x] + w1 * r1[x]) + (w2 * r2[x] + w3 * r3[x]));
}
void blend_rows_portable(const float* const* r, const float* w, int count, float* out) { blend_rows_body(r, w, count, out); }
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) void blend_rows_avx2(const float* const* r, const float* w, int count, float* out) {
  blend_rows_body(r, w, count, out);
}
#endif
using BlendRows = void (*)(const float* const*, const float*, int, float*);
BlendRows blend_rows() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (detail::has_avx2_fma_f16c()) return blend_rows_avx2;
#endif
  return blend_rows_portable;
}

// The node rows interpolated along x once; rows() takes each pixel row from four of these, in float (the
// map is stored as float anyway: its step at 2048 pixels is 1e-4 pixel) so each pass is one vectorised loop.
cv::Mat rows_along_x(const cv::Mat& nodes, int width, int step) {
  std::vector<int> first_column(static_cast<size_t>(width));
  std::vector<std::array<float, 4>> column_weights(static_cast<size_t>(width));
  for (int x = 0; x < width; ++x) {
    double w[4];
    cubic_taps(x, step, first_column[size_t(x)], w);
    for (int k = 0; k < 4; ++k) column_weights[size_t(x)][size_t(k)] = float(w[k]);
  }
  cv::Mat along_x(nodes.rows, width, CV_32FC2);
  for (int i = 0; i < nodes.rows; ++i) {
    const cv::Vec2d* node = nodes.ptr<cv::Vec2d>(i);
    cv::Vec2f* out = along_x.ptr<cv::Vec2f>(i);
    for (int x = 0; x < width; ++x) {
      const cv::Vec2d* r = node + first_column[size_t(x)];
      const std::array<float, 4>& w = column_weights[size_t(x)];
      out[x] = cv::Vec2f(float(w[0] * r[0][0] + w[1] * r[1][0] + w[2] * r[2][0] + w[3] * r[3][0]),
                         float(w[0] * r[0][1] + w[1] * r[1][1] + w[2] * r[2][1] + w[3] * r[3][1]));
    }
  }
  return along_x;
}

// The kernel's second derivative is singular (logarithmically) at the centres, so near a centre with a
// large weight the interpolation can be off by a pixel. The interpolation is linear and reproduces the
// affine part, so its error is the sum of each centre's own: f(x) - I[f](x) = Σ_i w_i (U_i(x) - I[U_i](x)).
// Away from its centre U_i is analytic and I[U_i] is exact to far below a pixel, so in every cell within
// kNearCells cells of a centre the terms of those near centres are corrected exactly — a cost of a few
// centres per pixel there instead of all of them, and no cell's error depends on a threshold.
// Centres closer than a cell are corrected together or not at all: close pairs (inner lips) carry large
// opposite weights whose interpolation errors cancel only as a pair. `positions`: where the singularities
// lie in the frame the grid covers (the centres for a map, their images for its inverse). Per cell of a
// size.width by size.height frame, row by row: the indices of its near centres.
CellLists near_centres(const Points& positions, cv::Size size, int step) {
  const int cells_x = (size.width + step - 1) / step, cells_y = (size.height + step - 1) / step;
  const size_t cells = size_t(cells_x) * size_t(cells_y);
  const Eigen::Index n = positions.rows();
  const std::vector<Eigen::Index> group = transitive_groups(
      n, [&](Eigen::Index i, Eigen::Index j) { return (positions.row(i) - positions.row(j)).norm() < step; });
  // Each centre's window of cells, as (cell, group) pairs in centre order, bucketed by cell (a counting
  // sort keeps that order within a cell); then per cell each group's members once, groups in that order.
  std::vector<std::pair<int, int>> pairs;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double cx = std::floor(positions(i, 0) / step), cy = std::floor(positions(i, 1) / step);
    if (!(std::abs(cx) < 1e6 && std::abs(cy) < 1e6)) continue;  // far outside the frame: no cell is near
    for (int y = std::max(0, int(cy) - kNearCells); y <= std::min(cells_y - 1, int(cy) + kNearCells); ++y)
      for (int x = std::max(0, int(cx) - kNearCells); x <= std::min(cells_x - 1, int(cx) + kNearCells); ++x)
        pairs.emplace_back(y * cells_x + x, int(group[size_t(i)]));
  }
  std::vector<int> bucket_start(cells + 1, 0), bucketed(pairs.size());
  for (const auto& pair : pairs) ++bucket_start[size_t(pair.first) + 1];
  for (size_t c = 0; c < cells; ++c) bucket_start[c + 1] += bucket_start[c];
  {
    std::vector<int> fill(bucket_start.begin(), bucket_start.end() - 1);
    for (const auto& pair : pairs) bucketed[size_t(fill[size_t(pair.first)]++)] = pair.second;
  }
  std::vector<std::vector<int>> members(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) members[size_t(group[size_t(i)])].push_back(int(i));
  CellLists near;
  near.start.resize(cells + 1);
  std::vector<int> groups_here;
  for (size_t c = 0; c < cells; ++c) {
    near.start[c] = int(near.index.size());
    groups_here.clear();
    for (int k = bucket_start[c]; k < bucket_start[c + 1]; ++k) {
      const int g = bucketed[size_t(k)];
      if (std::find(groups_here.begin(), groups_here.end(), g) != groups_here.end()) continue;
      groups_here.push_back(g);
      near.index.insert(near.index.end(), members[size_t(g)].begin(), members[size_t(g)].end());
    }
  }
  near.start[cells] = int(near.index.size());
  return near;
}

// Newton's method for F(x) = y from `start`: `evaluate(x, value, jacobian)`. Stops after a step below 0.01
// pixel (or after 30 steps, or at a singular Jacobian); gives the last x and the inverse Jacobian there.
template <typename Evaluate>
Eigen::Vector2d solve_newton(const Evaluate& evaluate, const Eigen::Vector2d& y, Eigen::Vector2d x,
                             Eigen::Matrix2d& inverse_jacobian) {
  Eigen::Vector2d value;
  Eigen::Matrix2d jacobian;
  for (int iteration = 0; iteration < 30; ++iteration) {
    evaluate(x, value, jacobian);
    // The 2 by 2 inverse and the step in scalars: through Eigen's inverse the step read the inverse back
    // from memory just written (a store-forwarding stall on every node of the inverse map).
    const double a = jacobian(0, 0), b = jacobian(0, 1), c = jacobian(1, 0), d = jacobian(1, 1);
    const double determinant = a * d - b * c;
    if (!(std::abs(determinant) > 1e-12)) break;
    const double scale = 1.0 / determinant;
    const double ia = d * scale, ib = -b * scale, ic = -c * scale, id = a * scale;
    const double rx = y.x() - value.x(), ry = y.y() - value.y();
    const double step_x = ia * rx + ib * ry, step_y = ic * rx + id * ry;
    inverse_jacobian << ia, ib, ic, id;
    if (!(std::isfinite(step_x) && std::isfinite(step_y))) break;
    x.x() += step_x, x.y() += step_y;
    if (step_x * step_x + step_y * step_y < 1e-4) break;  // a step of 0.01 px leaves far less (Newton halves its digits)
  }
  return x;
}

// The spline at x with its Jacobian by central differences (h = 1/8 pixel: the TPS is smooth at that scale
// away from its centres, and Newton needs only a good slope).
void spline_with_jacobian(const ThinPlateSpline& spline, const Eigen::Vector2d& x, Eigen::Vector2d& value,
                          Eigen::Matrix2d& jacobian) {
  constexpr double h = 0.125;
  const auto at = [&](double dx, double dy) { return spline(Eigen::Vector2d(x.x() + dx, x.y() + dy)); };
  value = at(0, 0);
  jacobian.col(0) = (at(h, 0) - at(-h, 0)) / (2 * h);
  jacobian.col(1) = (at(0, h) - at(0, -h)) / (2 * h);
}

// The map BandedWarpMap(target, source, ...) gives, at any position of its frame and in double: the node
// grid's bicubic interpolation plus the exact corrections of the near centres (as rows() applies them), with
// the interpolation's Jacobian (the corrections' slope is left out: Newton then converges a little slower,
// to the same root). Outside the grid's rings, the spline itself (its Jacobian by differences).
class GridMap {
 public:
  GridMap(const NodeGrid& grid, cv::Size size, int step)
      : grid_(grid), step_(step), cells_x_((size.width + step - 1) / step), cells_y_((size.height + step - 1) / step),
        near_(near_centres(grid.target, size, step)), sum_index_(near_.cells(), -1) {
    // The near terms' sums at each corrected cell's 4 by 4 nodes, once.
    int corrected = 0;
    for (size_t cell = 0; cell < near_.cells(); ++cell)
      if (near_.size_of(cell) > 0) sum_index_[cell] = corrected++;
    node_sums_.resize(size_t(corrected));
    cv::parallel_for_(cv::Range(0, int(near_.cells())), [&](const cv::Range& range) {
      std::array<Eigen::Vector2d, 16> nodes;
      for (int cell = range.start; cell < range.end; ++cell) {
        if (sum_index_[size_t(cell)] < 0) continue;
        const int cx = cell % cells_x_, cy = cell / cells_x_;
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) nodes[size_t(4 * a + b)] = Eigen::Vector2d(double(cx + b - 1) * step_, double(cy + a - 1) * step_);
        grid_.spline->sum_terms(near_.of(size_t(cell)), near_.size_of(size_t(cell)), nodes.data(), 16,
                                node_sums_[size_t(sum_index_[size_t(cell)])].data());
      }
    });
  }

  void operator()(const Eigen::Vector2d& x, Eigen::Vector2d& value, Eigen::Matrix2d& jacobian) const {
    const double u = x.x() * inverse_step_ + kRing, v = x.y() * inverse_step_ + kRing;
    const double fu = std::floor(u), fv = std::floor(v);
    const cv::Mat& nodes = grid_.nodes;
    if (!(fu >= 1 && fu + 2 < nodes.cols && fv >= 1 && fv + 2 < nodes.rows)) {
      spline_with_jacobian(*grid_.spline, x, value, jacobian);
      return;
    }
    const int first_x = int(fu) - 1, first_y = int(fv) - 1;
    double wx[4], wy[4], sx[4], sy[4];
    keys_weights(u - fu, wx), keys_slopes(u - fu, sx);
    keys_weights(v - fv, wy), keys_slopes(v - fv, sy);
    value.setZero(), jacobian.setZero();
    for (int a = 0; a < 4; ++a) {
      const cv::Vec2d* row = nodes.ptr<cv::Vec2d>(first_y + a) + first_x;
      Eigen::Vector2d along = Eigen::Vector2d::Zero(), slope = Eigen::Vector2d::Zero();
      for (int b = 0; b < 4; ++b) {
        const Eigen::Vector2d node(row[b][0], row[b][1]);
        along += wx[b] * node, slope += sx[b] * node;
      }
      value += wy[a] * along;
      jacobian.col(0) += wy[a] * slope;
      jacobian.col(1) += sy[a] * along;
    }
    jacobian *= inverse_step_;
    const int cell_x = int(fu) - kRing, cell_y = int(fv) - kRing;
    if (cell_x < 0 || cell_y < 0 || cell_x >= cells_x_ || cell_y >= cells_y_) return;
    const size_t cell = size_t(cell_y) * size_t(cells_x_) + size_t(cell_x);
    if (sum_index_[cell] < 0) return;
    const std::array<Eigen::Vector2d, 16>& sums = node_sums_[size_t(sum_index_[cell])];
    Eigen::Vector2d exact = grid_.spline->sum_terms_at(near_.of(cell), near_.size_of(cell), x);
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) exact -= wy[a] * wx[b] * sums[size_t(4 * a + b)];
    value += exact;
  }

 private:
  const NodeGrid& grid_;
  int step_, cells_x_, cells_y_;
  double inverse_step_ = 1.0 / step_;
  CellLists near_;
  std::vector<int> sum_index_;                              // per cell: its entry in node_sums_, or -1
  std::vector<std::array<Eigen::Vector2d, 16>> node_sums_;
};

}  // namespace

BandedWarpMap::BandedWarpMap(const Points& target_points, const Points& source_points, cv::Size target_size,
                             const WarpOptions& options)
    : size_(target_size), step_(options.grid_step) {
  NodeGrid grid = fit_node_grid(target_points, source_points, target_size, options);
  spline_ = std::move(grid.spline);
  if (step_ == 1) return;
  along_x_ = rows_along_x(grid.nodes, target_size.width, step_);
  near_centres_ = near_centres(grid.target, target_size, step_);
  set_offset_weights();
}

BandedWarpMap BandedWarpMap::inverse(const Points& target_points, const Points& source_points, cv::Size size,
                                     const WarpOptions& options) {
  BandedWarpMap map;
  map.size_ = size, map.step_ = options.grid_step, map.inverse_ = true;
  NodeGrid grid = fit_node_grid(target_points, source_points, size, options);
  if (map.step_ > 1) {
    // The inverse's nodes y: Newton on the forward map as its grid interpolates it (GridMap), each row's
    // nodes from left to right; rows in parallel, each the same on any thread.
    const int step = map.step_, rows = node_count(size.height, step), columns = node_count(size.width, step);
    const GridMap forward(grid, size, step);
    map.inverse_nodes_.create(rows, columns, CV_64FC2);
    map.inverse_jacobians_.create(rows, columns, CV_64FC4);
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        Eigen::Matrix2d inverse_jacobian = Eigen::Matrix2d::Identity();
        Eigen::Vector2d previous[3];  // the row's last three solutions, newest first
        for (int j = 0; j < columns; ++j) {
          const Eigen::Vector2d y(double(j - kRing) * step, double(i - kRing) * step);
          // The first guess: quadratic extrapolation along the row once three solutions exist (within
          // 0.01 px away from the points, so one Newton step is final), the previous slope before that.
          const Eigen::Vector2d guess = j == 0   ? y
                                        : j < 3 ? Eigen::Vector2d(previous[0] + inverse_jacobian.col(0) * step)
                                                : Eigen::Vector2d(3 * (previous[0] - previous[1]) + previous[2]);
          const Eigen::Vector2d x = solve_newton(forward, y, guess, inverse_jacobian);
          map.inverse_nodes_.at<cv::Vec2d>(i, j) = cv::Vec2d(x.x(), x.y());
          map.inverse_jacobians_.at<cv::Vec4d>(i, j) =
              cv::Vec4d(inverse_jacobian(0, 0), inverse_jacobian(0, 1), inverse_jacobian(1, 0), inverse_jacobian(1, 1));
          previous[2] = previous[1], previous[1] = previous[0], previous[0] = x;
        }
      }
    });
    map.along_x_ = rows_along_x(map.inverse_nodes_, size.width, step);
    // Where the inverse bends: the centres' images (the source points, unless the fold guard regularised).
    map.near_centres_ = near_centres((*grid.spline)(grid.target), size, step);
    map.set_offset_weights();
  }
  map.spline_ = std::move(grid.spline);
  return map;
}

void BandedWarpMap::set_offset_weights() {
  // Within a cell the interpolation weights depend only on the offset from the cell's corner.
  offset_weights_.resize(static_cast<size_t>(step_));
  for (int o = 0; o < step_; ++o) {
    int first;
    cubic_taps(o, step_, first, offset_weights_[size_t(o)].data());
  }
}

BandedWarpMap::BandedWarpMap() = default;
BandedWarpMap::BandedWarpMap(BandedWarpMap&&) noexcept = default;
BandedWarpMap& BandedWarpMap::operator=(BandedWarpMap&&) noexcept = default;
BandedWarpMap::~BandedWarpMap() = default;

ThinPlateSpline warp_spline(const Points& target_points, const Points& source_points, cv::Size target_size,
                            const WarpOptions& options) {
  return std::move(*fit_node_grid(target_points, source_points, target_size, options).spline);
}

void BandedWarpMap::rows(int y0, int y1, cv::Mat& out) const {
  if (y0 < 0 || y1 > size_.height || y0 >= y1) throw InvalidArgument("warp: rows out of range");
  out.create(y1 - y0, size_.width, CV_32FC2);  // kept when already of this size and type
  if (step_ == 1) {
    const auto exact = [&](const Eigen::Vector2d& x, Eigen::Vector2d& value, Eigen::Matrix2d& jacobian) {
      spline_with_jacobian(*spline_, x, value, jacobian);
    };
    for (int y = y0; y < y1; ++y) {
      cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
      Eigen::Vector2d guess(0, y);
      Eigen::Matrix2d inverse_jacobian = Eigen::Matrix2d::Identity();
      for (int x = 0; x < size_.width; ++x) {
        const Eigen::Vector2d s = inverse_ ? solve_newton(exact, Eigen::Vector2d(x, y), guess, inverse_jacobian)
                                           : (*spline_)(Eigen::Vector2d(x, y));
        if (inverse_) guess = s + inverse_jacobian.col(0);
        row[x] = cv::Vec2f(float(s.x()), float(s.y()));
      }
    }
    return;
  }
  const int step = step_;
  static const BlendRows blend = blend_rows();
  for (int y = y0; y < y1; ++y) {
    int first;
    double w[4];
    cubic_taps(y, step, first, w);
    const float weights[4] = {float(w[0]), float(w[1]), float(w[2]), float(w[3])};
    const float* node_rows[4] = {along_x_.ptr<float>(first), along_x_.ptr<float>(first + 1),
                                 along_x_.ptr<float>(first + 2), along_x_.ptr<float>(first + 3)};
    blend(node_rows, weights, 2 * size_.width, out.ptr<float>(y - y0));
  }
  // The exact corrections of the cells these rows cross.
  const int cells_x = (size_.width + step - 1) / step;
  thread_local std::vector<Eigen::Vector2d> positions, exact;
  double fractions[64];  // offset / step within a cell (grid_step <= 64), for the inverse's bilinear slope
  for (int o = 0; o < step; ++o) fractions[o] = double(o) / step;
  for (int cell_y = y0 / step; cell_y <= (y1 - 1) / step; ++cell_y)
    for (int cell_x = 0; cell_x < cells_x; ++cell_x) {
      const size_t cell = size_t(cell_y) * size_t(cells_x) + size_t(cell_x);
      const int near_count = near_centres_.size_of(cell);
      if (near_count == 0) continue;
      const int x0 = cell_x * step, top = cell_y * step;
      const int x1 = std::min(x0 + step, size_.width);
      const int first_row = std::max(top, y0), end_row = std::min({top + step, size_.height, y1});
      // The near terms' sum at the 4 by 4 nodes every pixel of this cell interpolates from (interpolation is
      // linear: I[Σ_near] = Σ_near I[U_i]), then at the cell's pixels in these rows.
      int first_x, first_y;
      double weights_x[4], weights_y[4];
      cubic_taps(x0, step, first_x, weights_x);
      cubic_taps(top, step, first_y, weights_y);
      positions.clear();
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          if (!inverse_) {
            positions.emplace_back(double(first_x + b - kRing) * step, double(first_y + a - kRing) * step);
          } else {  // the terms at the forward map's positions of the nodes: the inverse's node values
            const cv::Vec2d node = inverse_nodes_.at<cv::Vec2d>(first_y + a, first_x + b);
            positions.emplace_back(node[0], node[1]);
          }
        }
      for (int y = first_row; y < end_row; ++y) {
        const cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
        for (int x = x0; x < x1; ++x)
          if (inverse_) positions.emplace_back(row[x][0], row[x][1]);
          else positions.emplace_back(x, y);
      }
      exact.resize(positions.size());
      spline_->sum_terms(near_centres_.of(cell), near_count, positions.data(), int(positions.size()), exact.data());
      const Eigen::Vector2d* nodes = exact.data();  // the 16 nodes first, then the pixels row by row
      // The correction at each pixel: exact - interpolated near terms. For an inverse, one Newton step from
      // x̃ = I[g](y) on f(x) = y, where f(x̃) - y ≈ S(x̃) - I[S∘g](y) (the rest of f, without the near terms
      // S, is smooth here, and interpolation is linear), with the slope of f as its grid interpolates it,
      // bilinear between the cell's corner nodes'.
      Eigen::Matrix2d m00 = Eigen::Matrix2d::Zero(), m01 = m00, m10 = m00, m11 = m00;
      if (inverse_) {
        const int i = cell_y + kRing, k = cell_x + kRing;
        m00 = inverse_jacobian(i, k), m01 = inverse_jacobian(i, k + 1), m10 = inverse_jacobian(i + 1, k);
        m11 = inverse_jacobian(i + 1, k + 1);
      }
      for (int y = first_row, j = 16; y < end_row; ++y) {
        const std::array<double, 4>& wy = offset_weights_[size_t(y - top)];
        Eigen::Vector2d along_y[4];
        for (int b = 0; b < 4; ++b)
          along_y[b] = wy[0] * nodes[b] + wy[1] * nodes[4 + b] + wy[2] * nodes[8 + b] + wy[3] * nodes[12 + b];
        const double fy = double(y - top) / step;
        const Eigen::Matrix2d left = (1 - fy) * m00 + fy * m10, right = (1 - fy) * m01 + fy * m11;
        cv::Vec2f* row = out.ptr<cv::Vec2f>(y - y0);
        for (int x = x0; x < x1; ++x, ++j) {
          const std::array<double, 4>& wx = offset_weights_[size_t(x - x0)];
          Eigen::Vector2d correction =
              exact[size_t(j)] - (wx[0] * along_y[0] + wx[1] * along_y[1] + wx[2] * along_y[2] + wx[3] * along_y[3]);
          if (inverse_) {
            const double fx = fractions[x - x0];
            correction = -((1 - fx) * left + fx * right) * correction;
          }
          row[x] = cv::Vec2f(float(row[x][0] + correction.x()), float(row[x][1] + correction.y()));
        }
      }
    }
}

Eigen::Matrix2d BandedWarpMap::inverse_jacobian(int i, int j) const {
  const cv::Vec4d m = inverse_jacobians_.at<cv::Vec4d>(i, j);
  return (Eigen::Matrix2d() << m[0], m[1], m[2], m[3]).finished();
}

void BandedWarpMap::all_rows(cv::Mat& map) const {
  map.create(size_, CV_32FC2);
  const int band = band_rows(), count = (size_.height + band - 1) / band;
  cv::parallel_for_(cv::Range(0, count), [&](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      const int y0 = b * band, y1 = std::min(y0 + band, size_.height);
      cv::Mat band_rows = map.rowRange(y0, y1);
      rows(y0, y1, band_rows);
    }
  });
}

void warp_map(const Points& target_points, const Points& source_points, cv::Size target_size,
              const WarpOptions& options, cv::Mat& map) {
  BandedWarpMap(target_points, source_points, target_size, options).all_rows(map);
}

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

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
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

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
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
  const float* bases[4];
  const float* wx[4];
  const float* wy[4];
  size_t steps[4];
  const float* origin[4];
  for (int c = 0; c < channels; ++c) origin[c] = planes[size_t(c)].ptr<float>();
  const LanczosWeights* table = lanczos_table().data();
  TapRun run;
  // Offsets fit an int for any plane under 2^31 floats (8 GB); a larger one takes the patch path throughout.
  const bool compact = size_t(height) * step < (size_t(1) << 31);
  const int stride = compact ? int(step) : 0;
  const auto inside = [&](int i) { return run.offset[i] >= 0; };
  // Lane `lane` (the first of pixel i's channels) reads pixel i's taps: in place, or mirrored into a patch.
  const auto point_lanes = [&](int i, int lane) {
    for (int l = lane; l < lane + (batched ? 1 : channels); ++l)
      wx[l] = table[run.phase_x[i]].data(), wy[l] = table[run.phase_y[i]].data();
    if (inside(i)) {
      for (int c = 0; c < channels; ++c) bases[lane + c] = origin[c] + run.offset[i], steps[lane + c] = step;
      return;
    }
    // Taps outside the source mirror it (BORDER_REFLECT_101).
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
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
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

RemapRow remap_row_kernel(int channels) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (detail::has_avx2_fma_f16c()) return channels == 1 ? remap_row_avx2<1> : channels == 3 ? remap_row_avx2<3> : remap_row_avx2<0>;
#endif
  return channels == 1 ? remap_row_portable<1> : channels == 3 ? remap_row_portable<3> : remap_row_portable<0>;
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

void remap_planes(const std::vector<cv::Mat>& planes, const cv::Mat& map, cv::Mat& target) {
  check_planes(planes, target);
  if (map.type() != CV_32FC2) throw InvalidArgument("remap: map must be CV_32FC2");
  const int channels = int(planes.size());
  target.create(map.size(), CV_32FC(channels));  // kept when already of this size and type
  const RowResampler row(planes);
  cv::parallel_for_(cv::Range(0, map.rows), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) row(map.ptr<cv::Vec2f>(y), map.cols, target.ptr<float>(y));
  });
}

void remap_planes(const std::vector<cv::Mat>& planes, const BandedWarpMap& map, cv::Mat& target) {
  std::vector<cv::Mat> no_half_targets;
  remap_planes(planes, {}, map, target, no_half_targets);
}

void remap_planes(const std::vector<cv::Mat>& planes, const std::vector<cv::Mat>& half_planes, const BandedWarpMap& map,
                  cv::Mat& target, std::vector<cv::Mat>& half_targets) {
  const FrameEdges half_edges = half_planes.empty() ? FrameEdges{} : frame_edges(half_planes);
  remap_planes(planes, half_planes, map, frame_edges(planes), half_edges, target, half_targets);
}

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
  cv::split(source, planes);
  remap_planes(planes, map, target);
}

void merge_close_points(const Points& target, const Points& source, double min_distance, double max_stretch,
                        Points& merged_target, Points& merged_source) {
  if (target.rows() != source.rows()) throw InvalidArgument("merge_close_points: point counts differ");
  const Eigen::Index n = target.rows();
  // Groups: "close on one side and stretched by more than max_stretch", transitively.
  const std::vector<Eigen::Index> root = transitive_groups(n, [&](Eigen::Index i, Eigen::Index j) {
    const double a = (target.row(i) - target.row(j)).norm(), b = (source.row(i) - source.row(j)).norm();
    const double shorter = std::min(a, b), longer = std::max(a, b);
    return shorter < min_distance && longer > max_stretch * shorter;
  });
  std::vector<Eigen::Index> group_of(static_cast<size_t>(n), -1), group_size;
  std::vector<Eigen::RowVector2d> target_sum, source_sum;
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Index& group = group_of[size_t(root[size_t(i)])];
    if (group < 0) {
      group = static_cast<Eigen::Index>(group_size.size());
      group_size.push_back(0);
      target_sum.emplace_back(0, 0);
      source_sum.emplace_back(0, 0);
    }
    ++group_size[size_t(group)];
    target_sum[size_t(group)] += target.row(i);
    source_sum[size_t(group)] += source.row(i);
  }
  const Eigen::Index m = static_cast<Eigen::Index>(group_size.size());
  merged_target.resize(m, 2);
  merged_source.resize(m, 2);
  for (Eigen::Index g = 0; g < m; ++g) {
    merged_target.row(g) = target_sum[size_t(g)] / double(group_size[size_t(g)]);
    merged_source.row(g) = source_sum[size_t(g)] / double(group_size[size_t(g)]);
  }
}

Points border_points(cv::Size size, int count_per_side) {
  if (count_per_side < 2) throw InvalidArgument("border points: count_per_side must be >= 2");
  const double w = size.width - 1, h = size.height - 1;
  const Eigen::Vector2d corners[5] = {{0, 0}, {w, 0}, {w, h}, {0, h}, {0, 0}};
  Points points(4 * count_per_side, 2);
  for (int side = 0; side < 4; ++side)
    for (int i = 0; i < count_per_side; ++i) {
      const double t = double(i) / count_per_side;
      points.row(side * count_per_side + i) = ((1 - t) * corners[side] + t * corners[side + 1]).transpose();
    }
  return points;
}

}  // namespace facesynth
