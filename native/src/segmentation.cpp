#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/segmentation.h>

#include <Eigen/Dense>
#include <Spectra/MatOp/DenseSymMatProd.h>
#include <Spectra/SymEigsSolver.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

namespace facesynth {
namespace {

// Range of pixels covered by cell `index` of `grid` cells along a side of `length` pixels.
std::pair<int, int> cell_span(int index, int grid, int length) {
  return {static_cast<int>(int64_t(index) * length / grid), static_cast<int>(int64_t(index + 1) * length / grid)};
}

// k-means on the rows of `data` (N by D) into k clusters: k-means++ seeding from `seed`, Lloyd iterations,
// best of `restarts` by inertia. Deterministic for a given input and seed.
std::vector<int> kmeans(const Eigen::MatrixXd& data, int k, unsigned seed, int restarts) {
  const Eigen::Index n = data.rows();
  std::mt19937 random(seed);
  std::vector<int> best;
  double best_inertia = std::numeric_limits<double>::infinity();
  for (int attempt = 0; attempt < restarts; ++attempt) {
    Eigen::MatrixXd centres(k, data.cols());
    std::vector<double> nearest(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    centres.row(0) = data.row(std::uniform_int_distribution<Eigen::Index>(0, n - 1)(random));
    for (int c = 1; c < k; ++c) {
      double total = 0;
      for (Eigen::Index i = 0; i < n; ++i) {
        nearest[size_t(i)] = std::min(nearest[size_t(i)], (data.row(i) - centres.row(c - 1)).squaredNorm());
        total += nearest[size_t(i)];
      }
      double pick = std::uniform_real_distribution<double>(0, total)(random);
      Eigen::Index chosen = n - 1;
      for (Eigen::Index i = 0; i < n; ++i) {
        pick -= nearest[size_t(i)];
        if (pick <= 0) {
          chosen = i;
          break;
        }
      }
      centres.row(c) = data.row(chosen);
    }
    std::vector<int> labels(static_cast<size_t>(n), 0);
    double inertia = 0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      bool changed = false;
      inertia = 0;
      for (Eigen::Index i = 0; i < n; ++i) {
        Eigen::Index label;
        inertia += (centres.rowwise() - data.row(i)).rowwise().squaredNorm().minCoeff(&label);
        if (labels[size_t(i)] != int(label)) labels[size_t(i)] = int(label), changed = true;
      }
      Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, data.cols());
      Eigen::VectorXd counts = Eigen::VectorXd::Zero(k);
      for (Eigen::Index i = 0; i < n; ++i) sums.row(labels[size_t(i)]) += data.row(i), counts(labels[size_t(i)]) += 1;
      for (int c = 0; c < k; ++c)
        if (counts(c) > 0) centres.row(c) = sums.row(c) / counts(c);
      if (!changed && iteration > 0) break;
    }
    if (inertia < best_inertia - 1e-12) best_inertia = inertia, best = labels;
  }
  return best;
}

// Mean over regions of the mean correlation between a region's cells (a lone cell counts as 1).
double mean_within_correlation(const Eigen::MatrixXd& correlation, const std::vector<int>& labels, int regions) {
  std::vector<double> sum(static_cast<size_t>(regions), 0.0), pairs(static_cast<size_t>(regions), 0.0);
  const Eigen::Index n = correlation.rows();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (labels[size_t(i)] == labels[size_t(j)]) sum[size_t(labels[size_t(i)])] += correlation(i, j), pairs[size_t(labels[size_t(i)])] += 1;
  double total = 0;
  int counted = 0;
  for (int r = 0; r < regions; ++r) {
    const bool present = std::count(labels.begin(), labels.end(), r) > 0;
    if (!present) continue;
    total += pairs[size_t(r)] > 0 ? sum[size_t(r)] / pairs[size_t(r)] : 1.0;
    ++counted;
  }
  return counted > 0 ? total / counted : 0.0;
}

// Merges 4-connected pieces smaller than `min_cells` into the region they border most; relabels regions
// 0..R-1 in raster order of first appearance. labels: G by G CV_32S, -1 outside.
int clean_up(cv::Mat& labels, int min_cells) {
  const int g = labels.rows;
  for (bool changed = true; changed;) {
    changed = false;
    cv::Mat piece(g, g, CV_32S, cv::Scalar(-1));
    int pieces = 0;
    for (int r = 0; r < g; ++r)
      for (int c = 0; c < g; ++c) {
        if (labels.at<int>(r, c) < 0 || piece.at<int>(r, c) >= 0) continue;
        // Flood fill one piece.
        std::vector<cv::Point> stack{{c, r}}, cells;
        const int label = labels.at<int>(r, c);
        piece.at<int>(r, c) = pieces;
        while (!stack.empty()) {
          const cv::Point p = stack.back();
          stack.pop_back();
          cells.push_back(p);
          for (const cv::Point d : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
            const cv::Point q = p + d;
            if (q.x < 0 || q.y < 0 || q.x >= g || q.y >= g) continue;
            if (labels.at<int>(q) != label || piece.at<int>(q) >= 0) continue;
            piece.at<int>(q) = pieces;
            stack.push_back(q);
          }
        }
        ++pieces;
        if (static_cast<int>(cells.size()) >= min_cells) continue;
        std::map<int, int> border;
        for (const cv::Point p : cells)
          for (const cv::Point d : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
            const cv::Point q = p + d;
            if (q.x < 0 || q.y < 0 || q.x >= g || q.y >= g) continue;
            const int other = labels.at<int>(q);
            if (other >= 0 && other != label) ++border[other];
          }
        if (border.empty()) continue;  // an island of the face: nothing to merge into
        const int target = std::max_element(border.begin(), border.end(), [](const auto& a, const auto& b) {
                             return a.second < b.second || (a.second == b.second && a.first > b.first);
                           })->first;
        for (const cv::Point p : cells) labels.at<int>(p) = target;
        changed = true;
      }
  }
  std::map<int, int> renumber;
  for (int r = 0; r < g; ++r)
    for (int c = 0; c < g; ++c) {
      int& label = labels.at<int>(r, c);
      if (label < 0) continue;
      const auto found = renumber.emplace(label, static_cast<int>(renumber.size())).first;
      label = found->second;
    }
  return static_cast<int>(renumber.size());
}

}  // namespace

cv::Mat cell_motion(const cv::Mat& motion, int grid, const cv::Mat& mask) {
  if (motion.depth() != CV_32F || motion.channels() > 3)
    throw InvalidArgument("cell_motion: motion must be CV_32F with 1 to 3 channels");
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != motion.size()))
    throw InvalidArgument("cell_motion: the mask must be CV_8U of the motion's size");
  if (grid < 2 || grid > std::min(motion.rows, motion.cols))
    throw InvalidArgument("cell_motion: grid must be in [2, min(H, W)] = [2, " +
                          std::to_string(std::min(motion.rows, motion.cols)) + "], got " + std::to_string(grid));
  cv::Mat cells(grid, grid, motion.type(), cv::Scalar::all(0));
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const auto [y0, y1] = cell_span(r, grid, motion.rows);
      const auto [x0, x1] = cell_span(c, grid, motion.cols);
      const cv::Range rows(y0, y1), columns(x0, x1);
      if (!mask.empty() && cv::countNonZero(mask(rows, columns)) == 0) continue;
      const cv::Scalar mean = mask.empty() ? cv::mean(motion(rows, columns)) : cv::mean(motion(rows, columns), mask(rows, columns));
      float* cell = cells.ptr<float>(r) + c * motion.channels();
      for (int k = 0; k < motion.channels(); ++k) cell[k] = float(mean[k]);
    }
  return cells;
}

cv::Mat face_cells(const cv::Mat& face_mask, int grid, double min_fraction) {
  if (face_mask.type() != CV_8UC1) throw InvalidArgument("face_cells: mask must be CV_8U");
  if (grid < 2 || grid > std::min(face_mask.rows, face_mask.cols))
    throw InvalidArgument("face_cells: grid must be in [2, min(H, W)], got " + std::to_string(grid));
  if (!(min_fraction >= 0 && min_fraction <= 1))
    throw InvalidArgument("face_cells: min_fraction must be in [0, 1], got " + std::to_string(min_fraction));
  cv::Mat cells(grid, grid, CV_8UC1);
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const auto [y0, y1] = cell_span(r, grid, face_mask.rows);
      const auto [x0, x1] = cell_span(c, grid, face_mask.cols);
      const cv::Mat block = face_mask(cv::Range(y0, y1), cv::Range(x0, x1));
      const int inside = cv::countNonZero(block);
      cells.at<unsigned char>(r, c) = inside > 0 && inside >= min_fraction * double(block.total()) ? 255 : 0;
    }
  return cells;
}

namespace {

void check_segmentation_inputs(const std::vector<cv::Mat>& cell_motions, const cv::Mat& cells,
                               const SegmentationOptions& options) {
  const int g = cells.rows;
  if (cells.type() != CV_8UC1 || cells.cols != g) throw InvalidArgument("segmentation: cells must be G by G CV_8U");
  if (cell_motions.size() < 2)
    throw InvalidArgument("segmentation: needs the motion of at least 2 prototypes, got " +
                          std::to_string(cell_motions.size()));
  const int D = cell_motions.front().channels();  // 2-D image motion or 3-D offsets
  for (const cv::Mat& m : cell_motions)
    if (m.depth() != CV_32F || m.channels() != D || D > 3 || m.rows != g || m.cols != g)
      throw InvalidArgument("segmentation: every cell motion must be G by G CV_32F, all with the same 1 to 3 "
                            "channels, with G = " + std::to_string(g));
  if (options.min_regions < 1 || options.max_regions < options.min_regions)
    throw InvalidArgument("segmentation: need 1 <= min_regions <= max_regions");
  if (options.regions && *options.regions < 1) throw InvalidArgument("segmentation: regions must be >= 1");
}

// Eq. (1): the correlation of every two face cells' motion over the prototypes, n by n.
Eigen::MatrixXd motion_correlation(const std::vector<cv::Mat>& cell_motions, const std::vector<cv::Point>& nodes) {
  // Centred motion samples, one row per cell: [x_1 .. x_T, y_1 .. y_T (, z_1 .. z_T)] minus the cell's mean
  // motion, so dot products of rows are Σ_t (m_a^t - m̄_a)·(m_b^t - m̄_b).
  const Eigen::Index n = static_cast<Eigen::Index>(nodes.size());
  const int T = static_cast<int>(cell_motions.size()), D = cell_motions.front().channels();
  Eigen::MatrixXd samples(n, D * T);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int t = 0; t < T; ++t) {
      const cv::Point at = nodes[size_t(i)];
      const float* m = cell_motions[size_t(t)].ptr<float>(at.y) + at.x * D;
      for (int k = 0; k < D; ++k) samples(i, k * T + t) = m[k];
    }
  for (Eigen::Index i = 0; i < n; ++i)
    for (int k = 0; k < D; ++k) samples.row(i).segment(k * T, T).array() -= samples.row(i).segment(k * T, T).mean();
  Eigen::VectorXd deviation = samples.rowwise().norm();
  const double largest = deviation.maxCoeff();
  if (!(largest > 1e-6))
    throw InvalidArgument("segmentation: no face cell moves across the prototypes (are they all identical?); "
                          "motion correlation is undefined");
  for (Eigen::Index i = 0; i < n; ++i) {
    // Cells that never move correlate 0 with everything (their row stays zero).
    if (deviation(i) > 1e-6 * largest) samples.row(i) /= deviation(i); else samples.row(i).setZero();
  }
  return samples * samples.transpose();  // the 1/(n-1) cancels
}

// Eqs. (3)-(4): the graph's affinity from the correlation and its `wanted` leading generalised eigenvectors,
// y = D^{-1/2} z of (D - W) y = λ D y, as columns in decreasing eigenvalue order (n by wanted).
Eigen::MatrixXd normalized_cut_embedding(const Eigen::MatrixXd& correlation, int wanted) {
  const Eigen::Index n = correlation.rows();
  Eigen::MatrixXd affinity = (-(1.0 - correlation.array()).abs()).exp().matrix();  // eq. (3)
  const Eigen::VectorXd degree = affinity.rowwise().sum();
  const Eigen::VectorXd inverse_root = degree.array().rsqrt();
  affinity = inverse_root.asDiagonal() * affinity * inverse_root.asDiagonal();
  Spectra::DenseSymMatProd<double> product(affinity);
  Spectra::SymEigsSolver<Spectra::DenseSymMatProd<double>> solver(
      product, wanted, static_cast<int>(std::min<Eigen::Index>(n, std::max(2 * wanted + 1, 20))));
  solver.init();
  solver.compute(Spectra::SortRule::LargestAlge, 2000, 1e-10);
  if (solver.info() != Spectra::CompInfo::Successful)
    throw std::runtime_error("segmentation: the normalized-cut eigenproblem did not converge");
  return inverse_root.asDiagonal() * solver.eigenvectors();
}

// Eq. (5): k-means of the embedding's rows for each region count tried, the labels of the best score; the
// scores tried go into `criterion`.
std::vector<int> best_clustering(const Eigen::MatrixXd& embedding, const Eigen::MatrixXd& correlation, int wanted,
                                 const SegmentationOptions& options, std::vector<std::pair<int, double>>& criterion) {
  std::vector<int> best_labels;
  double best_score = std::numeric_limits<double>::infinity();
  const int first = options.regions ? *options.regions : options.min_regions;
  const int last = options.regions ? *options.regions : wanted;
  for (int k = first; k <= last; ++k) {
    Eigen::MatrixXd rows = embedding.leftCols(std::min(k, wanted));
    for (Eigen::Index i = 0; i < rows.rows(); ++i) {
      const double norm = rows.row(i).norm();
      if (norm > 0) rows.row(i) /= norm;
    }
    const std::vector<int> labels = kmeans(rows, k, options.seed + unsigned(k), options.kmeans_restarts);
    const double cor = mean_within_correlation(correlation, labels, k);
    const double score = options.k1 * k + options.k2 * (1.0 - cor);
    criterion.emplace_back(k, score);
    if (score < best_score) best_score = score, best_labels = labels;
  }
  return best_labels;
}

// Each region's controlling points: within `point_tolerance` cells of its cells, else the nearest ones.
std::vector<std::vector<int>> controlling_points(const Points& points, const std::vector<cv::Point>& nodes,
                                                 const std::vector<int>& labels, int region_count, int g,
                                                 cv::Size image_size, const SegmentationOptions& options) {
  const double cell_w = double(image_size.width) / g, cell_h = double(image_size.height) / g;
  std::vector<std::vector<int>> region_points(static_cast<size_t>(region_count));
  std::vector<std::vector<std::pair<double, int>>> distances(static_cast<size_t>(region_count));
  for (Eigen::Index p = 0; p < points.rows(); ++p) {
    const double px = points(p, 0) / cell_w - 0.5, py = points(p, 1) / cell_h - 0.5;  // in cell units
    std::vector<double> nearest(static_cast<size_t>(region_count), std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < nodes.size(); ++i) {
      const double d = std::hypot(nodes[i].x - px, nodes[i].y - py);
      double& best = nearest[size_t(labels[i])];
      best = std::min(best, d);
    }
    for (int r = 0; r < region_count; ++r) {
      // A point inside a cell is within 0.71 cells of its centre: tolerance counts from the cell's edge.
      if (nearest[size_t(r)] <= options.point_tolerance + 0.71) region_points[size_t(r)].push_back(int(p));
      distances[size_t(r)].emplace_back(nearest[size_t(r)], int(p));
    }
  }
  for (int r = 0; r < region_count; ++r) {
    auto& chosen = region_points[size_t(r)];
    std::sort(distances[size_t(r)].begin(), distances[size_t(r)].end());
    for (const auto& [d, p] : distances[size_t(r)]) {
      if (static_cast<int>(chosen.size()) >= std::min<int>(options.min_region_points, int(points.rows()))) break;
      if (std::find(chosen.begin(), chosen.end(), p) == chosen.end()) chosen.push_back(p);
    }
    std::sort(chosen.begin(), chosen.end());
  }
  return region_points;
}

}  // namespace

Segmentation segment_face(const std::vector<cv::Mat>& cell_motions, const cv::Mat& cells, const Points& points,
                          cv::Size image_size, const SegmentationOptions& options) {
  check_segmentation_inputs(cell_motions, cells, options);
  const int g = cells.rows;
  std::vector<cv::Point> nodes;
  for (int r = 0; r < g; ++r)
    for (int c = 0; c < g; ++c)
      if (cells.at<unsigned char>(r, c)) nodes.emplace_back(c, r);
  const Eigen::Index n = static_cast<Eigen::Index>(nodes.size());
  const int most = options.regions ? *options.regions : options.max_regions;
  if (n < std::max(2, most))
    throw InvalidArgument("segmentation: only " + std::to_string(n) + " face cells for up to " +
                          std::to_string(most) + " regions (use a finer grid or fewer regions)");
  const Eigen::MatrixXd correlation = motion_correlation(cell_motions, nodes);
  const int wanted = static_cast<int>(std::min<Eigen::Index>(most, n - 1));
  const Eigen::MatrixXd embedding = normalized_cut_embedding(correlation, wanted);

  Segmentation result;
  result.grid = g;
  result.image_size = image_size;
  const std::vector<int> best_labels = best_clustering(embedding, correlation, wanted, options, result.criterion);
  result.cell_labels = cv::Mat(g, g, CV_32S, cv::Scalar(-1));
  for (Eigen::Index i = 0; i < n; ++i) result.cell_labels.at<int>(nodes[size_t(i)]) = best_labels[size_t(i)];
  const int min_piece = options.min_piece_cells > 0 ? options.min_piece_cells : std::max(4, int(n / 100));
  result.region_count = clean_up(result.cell_labels, min_piece);
  std::vector<int> final_labels(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) final_labels[size_t(i)] = result.cell_labels.at<int>(nodes[size_t(i)]);
  result.mean_within_correlation = mean_within_correlation(correlation, final_labels, result.region_count);
  result.region_points =
      controlling_points(points, nodes, final_labels, result.region_count, g, image_size, options);
  return result;
}

cv::Mat Segmentation::pixel_labels() const {
  cv::Mat labels(image_size, CV_32S);
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const auto [y0, y1] = cell_span(r, grid, image_size.height);
      const auto [x0, x1] = cell_span(c, grid, image_size.width);
      labels(cv::Range(y0, y1), cv::Range(x0, x1)).setTo(cell_labels.at<int>(r, c));
    }
  return labels;
}

cv::Mat region_map_image(const Segmentation& segmentation, const cv::Mat& image) {
  const cv::Mat labels = segmentation.pixel_labels();
  const cv::Mat base = as_rgb(image);
  if (base.size() != labels.size()) throw InvalidArgument("region_map_image: image must be the neutral's size");
  cv::Mat out = base.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const int label = labels.at<int>(y, x);
      if (label < 0) continue;
      // Hues spread by the golden angle, so neighbouring labels differ clearly.
      cv::Mat hsv(1, 1, CV_32FC3, cv::Scalar(std::fmod(label * 137.508, 360.0), 0.75, 1.0)), rgb;
      cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
      const cv::Vec3f colour = rgb.at<cv::Vec3f>(0, 0);
      const bool edge = (x + 1 < out.cols && labels.at<int>(y, x + 1) != label) ||
                        (y + 1 < out.rows && labels.at<int>(y + 1, x) != label);
      out.at<cv::Vec3f>(y, x) = edge ? cv::Vec3f(0.05f, 0.05f, 0.05f) : 0.45f * base.at<cv::Vec3f>(y, x) + 0.55f * colour;
    }
  return out;
}

}  // namespace facesynth
