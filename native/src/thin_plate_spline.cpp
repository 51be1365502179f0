#include <facesynth/errors.h>
#include <facesynth/thin_plate_spline.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "cpu_features.h"

namespace facesynth {
namespace {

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

#if FACESYNTH_X86_SIMD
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
  return detail::fastest_build<TermsAt>(portable::terms_at, FACESYNTH_X86_BUILD(avx2::terms_at),
                                        FACESYNTH_X86_BUILD(avx512::terms_at));
}

using KernelSum = void (*)(const double*, const double*, const double*, const double*, int, double, double, double*);

KernelSum kernel_sum() {
  return detail::fastest_build<KernelSum>(portable::kernel_sum, FACESYNTH_X86_BUILD(avx2::kernel_sum),
                                          FACESYNTH_X86_BUILD(avx512::kernel_sum));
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

}  // namespace facesynth
