#include <facesynth/errors.h>
#include <facesynth/uv_maps.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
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

namespace facesynth {

Eigen::MatrixXd uv_seams(const Eigen::MatrixX2d& corner_uvs, const Eigen::VectorXi& corner_vertices) {
  if (corner_uvs.rows() % 3 != 0 || corner_vertices.size() != corner_uvs.rows())
    throw InvalidArgument("uv_seams: corner_uvs (" + std::to_string(corner_uvs.rows()) + " rows) and corner_vertices (" +
                          std::to_string(corner_vertices.size()) + ") need one row per corner, 3 per triangle");
  if (!corner_uvs.allFinite()) throw InvalidArgument("uv_seams: non-finite UVs");
  // Each edge (lower vertex, higher vertex) -> the first triangle's corners at its two ends.
  std::map<std::pair<int, int>, std::pair<Eigen::Index, Eigen::Index>> first_side;
  std::set<std::pair<int, int>> paired;
  std::vector<Eigen::Matrix<double, 1, 8>> rows;
  const auto apart = [&](Eigen::Index a, Eigen::Index b) { return (corner_uvs.row(a) - corner_uvs.row(b)).norm() > 1e-6; };
  for (Eigen::Index t = 0; t < corner_uvs.rows() / 3; ++t)
    for (int k = 0; k < 3; ++k) {
      Eigen::Index c0 = 3 * t + k, c1 = 3 * t + (k + 1) % 3;
      if (corner_vertices[c0] > corner_vertices[c1]) std::swap(c0, c1);
      const std::pair<int, int> key(corner_vertices[c0], corner_vertices[c1]);
      if (key.first == key.second) continue;  // a degenerate triangle's edge
      const auto [found, inserted] = first_side.emplace(key, std::make_pair(c0, c1));
      if (inserted || !paired.insert(key).second) continue;
      const auto [a0, a1] = found->second;
      if (!apart(a0, c0) && !apart(a1, c1)) continue;  // one UV layout across the edge: no seam
      Eigen::Matrix<double, 1, 8> row;
      row << corner_uvs.row(a0), corner_uvs.row(a1), corner_uvs.row(c0), corner_uvs.row(c1);
      rows.push_back(row);
    }
  Eigen::MatrixXd seams(Eigen::Index(rows.size()), 8);
  for (size_t i = 0; i < rows.size(); ++i) seams.row(Eigen::Index(i)) = rows[i];
  return seams;
}

namespace {

// The component of the covered texel nearest to `p` within a texel (0: none).
int island_at(const cv::Mat& islands, cv::Point2f p) {
  int best = 0;
  double nearest = 2.0;
  for (int y = int(std::floor(p.y)) - 1; y <= int(std::ceil(p.y)) + 1; ++y)
    for (int x = int(std::floor(p.x)) - 1; x <= int(std::ceil(p.x)) + 1; ++x) {
      if (x < 0 || y < 0 || x >= islands.cols || y >= islands.rows || islands.at<int>(y, x) == 0) continue;
      const double d = std::hypot(x - p.x, y - p.y);
      if (d < nearest) nearest = d, best = islands.at<int>(y, x);
    }
  return best;
}

// Visits the texels within `radius` of `p` that lie on `island` or uncovered, with the kernel's weight.
template <typename Visit>
void for_each_in_reach(const cv::Mat& islands, cv::Point2f p, int island, double radius, Visit&& visit) {
  const int x0 = std::max(0, int(std::floor(p.x - radius))), x1 = std::min(islands.cols - 1, int(std::ceil(p.x + radius)));
  const int y0 = std::max(0, int(std::floor(p.y - radius))), y1 = std::min(islands.rows - 1, int(std::ceil(p.y + radius)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const int here = islands.at<int>(y, x);
      if (here != 0 && here != island) continue;
      const double d = std::hypot(x - p.x, y - p.y);
      if (d >= radius) continue;
      const double k = (1 - d / radius) * (1 - d / radius);
      visit(y, x, float(k));
    }
}

}  // namespace

SeamStitcher::SeamStitcher(const Eigen::MatrixXd& seams, const cv::Mat& coverage, double radius) : radius_(radius) {
  if (seams.size() > 0 && seams.cols() != 8) throw InvalidArgument("SeamStitcher: seams must be S by 8");
  if (coverage.empty() || coverage.type() != CV_8UC1) throw InvalidArgument("SeamStitcher: coverage must be H by W CV_8U");
  if (!(radius >= 1)) throw InvalidArgument("SeamStitcher: radius must be >= 1 texel");
  cv::connectedComponents(coverage, islands_, 4, CV_32S);
  const double W = coverage.cols, H = coverage.rows;
  const auto texel = [&](double u, double v) { return cv::Point2f(float(u * W - 0.5), float((1 - v) * H - 0.5)); };
  for (Eigen::Index i = 0; i < seams.rows(); ++i) {
    const cv::Point2f a0 = texel(seams(i, 0), seams(i, 1)), a1 = texel(seams(i, 2), seams(i, 3));
    const cv::Point2f b0 = texel(seams(i, 4), seams(i, 5)), b1 = texel(seams(i, 6), seams(i, 7));
    const int steps = std::max(1, int(std::ceil(std::max(cv::norm(a1 - a0), cv::norm(b1 - b0)))));
    // Ends are shared with the neighbouring seam edges: each edge takes its start, the last also its end.
    for (int k = 0; k <= steps; ++k) {
      const float t = float(k) / float(steps);
      Sample sample{a0 + t * (a1 - a0), b0 + t * (b1 - b0), 0, 0};
      sample.island_a = island_at(islands_, sample.a), sample.island_b = island_at(islands_, sample.b);
      if (sample.island_a != 0 && sample.island_b != 0) samples_.push_back(sample);
    }
  }
  cv::Mat total = cv::Mat::zeros(coverage.size(), CV_32F);
  for (const Sample& sample : samples_)
    for (const auto& [p, island] : {std::pair(sample.a, sample.island_a), std::pair(sample.b, sample.island_b)})
      for_each_in_reach(islands_, p, island, radius_, [&](int y, int x, float k) { total.at<float>(y, x) += k; });
  // The kernel's sum on a seam (the median at the samples' texels): below it the correction fades out.
  std::vector<float> on_seam;
  for (const Sample& sample : samples_)
    for (const cv::Point2f p : {sample.a, sample.b}) {
      const int x = std::clamp(int(std::lround(p.x)), 0, coverage.cols - 1), y = std::clamp(int(std::lround(p.y)), 0, coverage.rows - 1);
      on_seam.push_back(total.at<float>(y, x));
    }
  float line = 1;
  if (!on_seam.empty()) {
    std::nth_element(on_seam.begin(), on_seam.begin() + long(on_seam.size() / 2), on_seam.end());
    line = std::max(1e-6f, on_seam[on_seam.size() / 2]);
  }
  scale_ = 1.0 / cv::max(total, line);
}

void SeamStitcher::stitch(cv::Mat& map) const {
  if (samples_.empty()) return;
  if (map.size() != islands_.size() || map.depth() != CV_32F || map.channels() > 4)
    throw InvalidArgument("SeamStitcher: the map must be the coverage's size, CV_32F, 1 to 4 channels");
  const int C = map.channels();
  const auto read = [&](cv::Point2f p, float* out) {  // bilinear, edge texels extended
    const float x = std::clamp(p.x, 0.f, float(map.cols - 1)), y = std::clamp(p.y, 0.f, float(map.rows - 1));
    const int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, map.cols - 1), y1 = std::min(y0 + 1, map.rows - 1);
    const float fx = x - float(x0), fy = y - float(y0);
    const float* r0 = map.ptr<float>(y0);
    const float* r1 = map.ptr<float>(y1);
    for (int c = 0; c < C; ++c)
      out[c] = (1 - fy) * ((1 - fx) * r0[x0 * C + c] + fx * r0[x1 * C + c]) + fy * ((1 - fx) * r1[x0 * C + c] + fx * r1[x1 * C + c]);
  };
  // Every sample's move first (from the map as synthesized), then the corrections added in place: no
  // map-sized buffer per call (a live rig stitches every frame).
  std::vector<float> moves(samples_.size() * size_t(C));
  float a[4], b[4];
  for (size_t k = 0; k < samples_.size(); ++k) {
    read(samples_[k].a, a), read(samples_[k].b, b);
    for (int c = 0; c < C; ++c) moves[k * size_t(C) + size_t(c)] = 0.5f * (b[c] - a[c]);
  }
  for (size_t k = 0; k < samples_.size(); ++k) {
    const float* move = &moves[k * size_t(C)];
    for (int side = 0; side < 2; ++side) {
      const Sample& sample = samples_[k];
      const float sign = side == 0 ? 1.f : -1.f;
      for_each_in_reach(islands_, side == 0 ? sample.a : sample.b, side == 0 ? sample.island_a : sample.island_b,
                        radius_, [&](int y, int x, float weight) {
                          float* to = map.ptr<float>(y) + x * C;
                          const float w = sign * weight * scale_.at<float>(y, x);
                          for (int c = 0; c < C; ++c) to[c] += w * move[c];
                        });
    }
  }
}

GutterPadding::GutterPadding(const cv::Mat& coverage, int margin) : size_(coverage.size()) {
  if (coverage.empty() || coverage.type() != CV_8UC1) throw InvalidArgument("GutterPadding: coverage must be H by W CV_8U");
  if (margin < 1) throw InvalidArgument("GutterPadding: margin must be >= 1 texel");
  // distanceTransform measures the distance to the nearest zero pixel: zero where covered.
  cv::Mat uncovered, distance, labels;
  cv::compare(coverage, 0, uncovered, cv::CMP_EQ);
  if (cv::countNonZero(uncovered) == int(uncovered.total()) || cv::countNonZero(uncovered) == 0) return;
  cv::distanceTransform(uncovered, distance, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  std::vector<int> covered_at(size_t(cv::countNonZero(coverage)) + 1, -1);  // label -> covered texel
  for (int k = 0; k < int(coverage.total()); ++k)
    if (coverage.data[k]) {
      const int label = labels.at<int>(k);
      if (label >= 0 && size_t(label) < covered_at.size()) covered_at[size_t(label)] = k;
    }
  for (int k = 0; k < int(coverage.total()); ++k) {
    if (coverage.data[k] || distance.at<float>(k) > float(margin)) continue;
    const int label = labels.at<int>(k);
    if (label >= 0 && size_t(label) < covered_at.size() && covered_at[size_t(label)] >= 0)
      copies_.emplace_back(k, covered_at[size_t(label)]);
  }
}

void GutterPadding::pad(cv::Mat& map) const {
  if (map.size() != size_ || map.depth() != CV_32F || !map.isContinuous())
    throw InvalidArgument("GutterPadding: the map must be the coverage's size, continuous CV_32F");
  const int C = map.channels();
  float* data = map.ptr<float>();
  for (const auto& [to, from] : copies_)
    for (int c = 0; c < C; ++c) data[size_t(to) * size_t(C) + size_t(c)] = data[size_t(from) * size_t(C) + size_t(c)];
}

}  // namespace facesynth
