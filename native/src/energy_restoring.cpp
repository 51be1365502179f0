#include "energy_restoring.h"

#include <algorithm>
#include <cmath>
#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

namespace facesynth::detail {
namespace {

// σ of the Gaussian, in cells, over which energy restoration (synthesis.h, step 4b) measures deviations.
constexpr double kEnvelopeCells = 1.0;

}  // namespace

// The layers are band-pass: their means are near zero, so these second moments are covariances, smoothed by a
// Gaussian of kEnvelopeCells.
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

}  // namespace facesynth::detail
