#include <facesynth/errors.h>
#include <facesynth/uv_maps.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

namespace facesynth {

namespace {

constexpr int kMaxMapSide = 16384;
constexpr size_t kMaxOverlapsListed = 1000;

// Twice the signed area of (a, b, p): > 0 when p lies to the left of a -> b.
inline double edge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
}

// The top-left rule in texel space (x right, y down): an edge of a triangle wound so its area is positive
// owns the texel centres on it when it is a top edge (horizontal, the triangle below it) or a left edge.
inline bool owns_edge(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  return (dy == 0 && dx < 0) || dy > 0;
}

}  // namespace

void rasterize_uv(const Eigen::MatrixX2d& corner_uvs, const Eigen::MatrixXd& corner_values, cv::Size size, cv::Mat& map,
                  cv::Mat& coverage, std::vector<std::pair<int, int>>& overlaps) {
  if (size.width < 1 || size.height < 1 || size.width > kMaxMapSide || size.height > kMaxMapSide)
    throw InvalidArgument("rasterize_uv: map size must be 1 .. " + std::to_string(kMaxMapSide) + " per side, got " +
                          std::to_string(size.width) + " by " + std::to_string(size.height));
  if (corner_uvs.rows() % 3 != 0 || corner_values.rows() != corner_uvs.rows())
    throw InvalidArgument("rasterize_uv: corner_uvs and corner_values need 3 rows per triangle, got " +
                          std::to_string(corner_uvs.rows()) + " and " + std::to_string(corner_values.rows()));
  const int channels = static_cast<int>(corner_values.cols());
  if (channels < 1 || channels > 4)
    throw InvalidArgument("rasterize_uv: 1 to 4 values per corner, got " + std::to_string(channels));
  if (!corner_uvs.allFinite() || !corner_values.allFinite())
    throw InvalidArgument("rasterize_uv: non-finite UVs or values");
  map = cv::Mat::zeros(size, CV_32FC(channels));
  coverage = cv::Mat::zeros(size, CV_8U);
  overlaps.clear();
  cv::Mat owner(size, CV_32S, cv::Scalar(-1));
  std::set<std::pair<int, int>> seen;
  const int triangles = static_cast<int>(corner_uvs.rows() / 3);
  for (int t = 0; t < triangles; ++t) {
    // Corners in texel coordinates (x = u W - 0.5, y = (1 - v) H - 0.5: texel centres at integers).
    Eigen::Vector2d p[3];
    int order[3] = {0, 1, 2};
    for (int k = 0; k < 3; ++k)
      p[k] = {corner_uvs(3 * t + k, 0) * size.width - 0.5, (1.0 - corner_uvs(3 * t + k, 1)) * size.height - 0.5};
    double area = edge(p[0], p[1], p[2]);
    if (area == 0) continue;
    if (area < 0) {  // wind every triangle one way, so one top-left rule serves all
      std::swap(p[1], p[2]);
      std::swap(order[1], order[2]);
      area = -area;
    }
    const int x0 = std::max(0, int(std::ceil(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 = std::min(size.width - 1, int(std::floor(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 = std::max(0, int(std::ceil(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 = std::min(size.height - 1, int(std::floor(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    const bool owns[3] = {owns_edge(p[1], p[2]), owns_edge(p[2], p[0]), owns_edge(p[0], p[1])};
    for (int y = y0; y <= y1; ++y) {
      float* row = map.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d c(x, y);
        const double w[3] = {edge(p[1], p[2], c), edge(p[2], p[0], c), edge(p[0], p[1], c)};
        bool inside = true;
        for (int k = 0; k < 3 && inside; ++k) inside = w[k] > 0 || (w[k] == 0 && owns[k]);
        if (!inside) continue;
        int& first = owner.at<int>(y, x);
        if (first >= 0) {
          const auto pair = std::minmax(first, t);
          if (seen.size() < kMaxOverlapsListed && seen.insert(pair).second) overlaps.push_back(pair);
          continue;
        }
        first = t;
        coverage.at<uchar>(y, x) = 255;
        for (int ch = 0; ch < channels; ++ch) {
          double value = 0;
          for (int k = 0; k < 3; ++k) value += w[k] / area * corner_values(3 * t + order[k], ch);
          row[x * channels + ch] = static_cast<float>(value);
        }
      }
    }
  }
}

void push_pull_fill(cv::Mat& map, const cv::Mat& coverage) {
  if (map.empty() || map.depth() != CV_32F || coverage.type() != CV_8U || coverage.size() != map.size())
    throw InvalidArgument("push_pull_fill: map must be float and coverage an 8-bit mask of its size");
  if (cv::countNonZero(coverage) == 0 || cv::countNonZero(coverage) == int(coverage.total())) return;
  const int channels = map.channels();
  // Level 0: the map premultiplied by its weight (1 covered, 0 not); each coarser level sums 2 by 2 blocks
  // of weighted values and weights, the weight capped at 1 (a fully covered coarse texel counts as one).
  std::vector<cv::Mat> values{cv::Mat()}, weights{cv::Mat()};
  coverage.convertTo(weights[0], CV_32F, 1.0 / 255);
  std::vector<cv::Mat> planes;
  cv::split(map, planes);
  for (cv::Mat& plane : planes) plane = plane.mul(weights[0]);
  cv::merge(planes, values[0]);
  while (values.back().rows > 1 || values.back().cols > 1) {
    const cv::Mat& v = values.back();
    const cv::Mat& w = weights.back();
    const cv::Size half((v.cols + 1) / 2, (v.rows + 1) / 2);
    cv::Mat sum_v = cv::Mat::zeros(half, v.type()), sum_w = cv::Mat::zeros(half, CV_32F);
    for (int y = 0; y < v.rows; ++y)
      for (int x = 0; x < v.cols; ++x) {
        const float* in = v.ptr<float>(y) + x * channels;
        float* out = sum_v.ptr<float>(y / 2) + (x / 2) * channels;
        for (int c = 0; c < channels; ++c) out[c] += in[c];
        sum_w.at<float>(y / 2, x / 2) += w.at<float>(y, x);
      }
    // Normalise to means where the weight exceeds 1, keeping the premultiplied form.
    for (int y = 0; y < half.height; ++y)
      for (int x = 0; x < half.width; ++x) {
        float& weight = sum_w.at<float>(y, x);
        if (weight > 1) {
          float* out = sum_v.ptr<float>(y) + x * channels;
          for (int c = 0; c < channels; ++c) out[c] /= weight;
          weight = 1;
        }
      }
    values.push_back(sum_v);
    weights.push_back(sum_w);
  }
  // Pull: from the coarsest level up, each level's texels are completed by the upsampled level above,
  // premultiplied: v' = v + (1 - w) up(v'), w' = 1. The top level's weight is > 0 (something is covered).
  cv::Mat above;
  {
    const float w = weights.back().at<float>(0, 0);
    values.back().convertTo(above, CV_32F, 1.0 / w);
  }
  for (int level = int(values.size()) - 2; level >= 0; --level) {
    const cv::Mat& v = values[size_t(level)];
    const cv::Mat& w = weights[size_t(level)];
    // Bilinear upsampling between texel centres: texel (y, x) of this level sits at ((y + 0.5) / 2 - 0.5)
    // of the level above.
    cv::Mat up;
    cv::resize(above, up, v.size(), 0, 0, cv::INTER_LINEAR);
    cv::Mat completed(v.size(), v.type());
    for (int y = 0; y < v.rows; ++y)
      for (int x = 0; x < v.cols; ++x) {
        const float weight = w.at<float>(y, x);
        const float* own = v.ptr<float>(y) + x * channels;
        const float* from = up.ptr<float>(y) + x * channels;
        float* out = completed.ptr<float>(y) + x * channels;
        for (int c = 0; c < channels; ++c) out[c] = own[c] + (1 - weight) * from[c];
      }
    above = completed;
  }
  // Covered texels keep their exact values (weight 1 gave v' = v there already, up to rounding).
  above.copyTo(map, coverage == 0);
}

}  // namespace facesynth
