#include <facesynth/errors.h>
#include <facesynth/lanczos_remap.h>
#include <facesynth/post_warp_gain.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace facesynth {
namespace {

// Signed frequency (cycles per pixel) of DFT bin i of n.
double bin_frequency(int i, int n) { return double(2 * i < n ? i : i - n) / n; }

// A Hann window over a h by w patch, so its spectrum does not leak the patch's borders into the finest band.
cv::Mat windowed(const cv::Mat& patch) {
  cv::Mat window, out;
  cv::createHanningWindow(window, patch.size(), CV_32F);
  cv::multiply(patch, window, out);
  return out;
}

}  // namespace

PostWarpGain::PostWarpGain(const cv::Mat& full, const cv::Mat& finest) {
  if (full.type() != CV_32FC1 || finest.type() != CV_32FC1 || full.size() != finest.size() || full.rows < 8 ||
      full.cols < 8)
    throw InvalidArgument("post-warp gain: two float32 patches of one size, at least 8 by 8, are needed");
  cv::Mat c_hat, b_hat;
  cv::dft(windowed(full), c_hat, cv::DFT_COMPLEX_OUTPUT);
  cv::dft(windowed(finest), b_hat, cv::DFT_COMPLEX_OUTPUT);
  const int h = full.rows, w = full.cols;
  // Each axis's energy response per tabulated phase and bin.
  const auto responses = [](int n) {
    std::vector<std::vector<double>> r(kSteps + 1, std::vector<double>(size_t(n)));
    for (int s = 0; s <= kSteps; ++s)
      for (int i = 0; i < n; ++i)
        r[size_t(s)][size_t(i)] = lanczos_energy_response(s / (2.0 * kSteps), bin_frequency(i, n));
    return r;
  };
  const auto rx = responses(w), ry = responses(h);
  double e = 0;
  std::array<Terms, (kSteps + 1) * (kSteps + 1)> sums{};
  for (Terms& t : sums) t = {0, 0, 0};
  const size_t columns = static_cast<size_t>(w);
  std::vector<double> pc(columns), pb(columns), pcb(columns);
  for (int y = 0; y < h; ++y) {
    const cv::Vec2f* c = c_hat.ptr<cv::Vec2f>(y);
    const cv::Vec2f* b = b_hat.ptr<cv::Vec2f>(y);
    const double fy = bin_frequency(y, h);
    for (int x = 0; x < w; ++x) {
      const double fx = bin_frequency(x, w);
      const double band = std::pow(1 - std::exp(-2 * M_PI * M_PI * (fx * fx + fy * fy)), 2);
      pc[size_t(x)] = band * (double(c[x][0]) * c[x][0] + double(c[x][1]) * c[x][1]);
      pb[size_t(x)] = band * (double(b[x][0]) * b[x][0] + double(b[x][1]) * b[x][1]);
      pcb[size_t(x)] = band * (double(c[x][0]) * b[x][0] + double(c[x][1]) * b[x][1]);
      e += pc[size_t(x)];
    }
    for (int sy = 0; sy <= kSteps; ++sy)
      for (int sx = 0; sx <= kSteps; ++sx) {
        Terms& t = sums[size_t(sy * (kSteps + 1) + sx)];
        const double r_y = ry[size_t(sy)][size_t(y)];
        const std::vector<double>& r_x = rx[size_t(sx)];
        double a = 0, bb = 0, cc = 0;
        for (int x = 0; x < w; ++x) {
          const double r = r_x[size_t(x)];
          a += r * pc[size_t(x)], bb += r * pcb[size_t(x)], cc += r * pb[size_t(x)];
        }
        t.a += r_y * a, t.b += r_y * bb, t.c += r_y * cc;
      }
  }
  if (!(e > 0)) return;  // a flat patch: nothing to give back, gain 1
  for (size_t i = 0; i < sums.size(); ++i) table_[i] = {sums[i].a / e, sums[i].b / e, sums[i].c / e};
}

const PostWarpGain::Terms& PostWarpGain::terms(double tx, double ty) const {
  const auto step = [](double t) {
    t -= std::floor(t);
    const int s = int(std::lround(t * 2 * kSteps));  // 0 .. 2 kSteps
    return s > kSteps ? 2 * kSteps - s : s;
  };
  return table_[size_t(step(ty) * (kSteps + 1) + step(tx))];
}

double PostWarpGain::gain(const Terms& mean, double limit) {
  const double missing = 1 - mean.a;
  if (!(missing > 0) || !(mean.c > 1e-12)) return 1.0;
  const double u = (-mean.b + std::sqrt(mean.b * mean.b + mean.c * missing)) / mean.c;
  return std::clamp(1 + u, 1.0, limit);
}

}  // namespace facesynth
