#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>

#include <opencv2/imgproc.hpp>

#include "transitive_groups.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace facesynth {

Similarity fit_similarity(const Points& from, const Points& to) {
  if (from.rows() < 2 || from.rows() != to.rows())
    throw InvalidArgument("similarity fit: needs N >= 2 point pairs with equal counts, got " +
                          std::to_string(from.rows()) + " and " + std::to_string(to.rows()));
  check_finite(from, "similarity fit source points");
  check_finite(to, "similarity fit target points");
  const Eigen::Matrix2Xd source = from.transpose(), target = to.transpose();
  if ((source.colwise() - source.rowwise().mean()).norm() < 1e-12)
    throw InvalidArgument("similarity fit: all source points coincide");
  const Eigen::Matrix3d transform = Eigen::umeyama(source, target, true);
  return transform.topRows(2);
}

Points apply_similarity(const Similarity& transform, const Points& points) {
  return (points * transform.leftCols(2).transpose()).rowwise() + transform.col(2).transpose();
}

Similarity invert_similarity(const Similarity& transform) {
  Similarity inverse;
  const Eigen::Matrix2d linear = transform.leftCols(2).inverse();
  inverse << linear, -linear * transform.col(2);
  return inverse;
}

AlignmentWarp alignment_warp(const Points& points, const Points& neutral_points, cv::Size size,
                             const AlignmentOptions& options) {
  AlignmentWarp warp;
  alignment_warp(points, neutral_points, size, options, warp);
  return warp;
}

namespace {

// The warp's point pairs: the neutral's points (with the virtual forehead) onto the prototype's, and the
// frame's border onto itself moved by the head pose; with the warp options they need.
struct WarpPairs {
  Similarity head_pose;
  Points target, source;
  WarpOptions options;
};

WarpPairs warp_pairs(const Points& points, const Points& neutral_points, cv::Size size, const AlignmentOptions& options) {
  if (points.rows() != neutral_points.rows())
    throw InvalidArgument("alignment: prototype has " + std::to_string(points.rows()) + " points, the neutral " +
                          std::to_string(neutral_points.rows()));
  WarpPairs pairs;
  pairs.head_pose = fit_similarity(points, neutral_points);
  const Points frame = border_points(size, options.border_anchors_per_side);
  const Points neutral_all = with_forehead_points(neutral_points);
  const Points prototype_all = with_forehead_points(points);
  Points target(neutral_all.rows() + frame.rows(), 2), source(neutral_all.rows() + frame.rows(), 2);
  target << neutral_all, frame;
  source << prototype_all, apply_similarity(invert_similarity(pairs.head_pose), frame);
  const double merge_distance =
      options.merge_fraction * (neutral_points.colwise().maxCoeff() - neutral_points.colwise().minCoeff()).norm();
  if (merge_distance > 0) {
    merge_close_points(target, source, merge_distance, options.merge_stretch, pairs.target, pairs.source);
  } else {
    pairs.target = std::move(target), pairs.source = std::move(source);
  }
  pairs.options = options.warp;
  return pairs;
}

}  // namespace

void alignment_warp(const Points& points, const Points& neutral_points, cv::Size size, const AlignmentOptions& options,
                    AlignmentWarp& warp) {
  const WarpPairs pairs = warp_pairs(points, neutral_points, size, options);
  warp.head_pose = pairs.head_pose;
  warp.points = apply_similarity(warp.head_pose, points);
  warp_map(pairs.target, pairs.source, size, pairs.options, warp.map);
}

BandedWarpMap post_warp_bands(const Points& points, const Points& neutral_points, cv::Size size,
                              const AlignmentOptions& options) {
  const WarpPairs pairs = warp_pairs(points, neutral_points, size, options);
  return BandedWarpMap::inverse(pairs.target, pairs.source, size, pairs.options);
}

Points alignment_warp_positions(const Points& points, const Points& neutral_points, cv::Size size,
                                const AlignmentOptions& options, const Points& positions) {
  const WarpPairs pairs = warp_pairs(points, neutral_points, size, options);
  return warp_spline(pairs.target, pairs.source, size, pairs.options)(positions);
}

cv::Mat motion_field(const AlignmentWarp& warp) {
  cv::Mat motion(warp.map.size(), CV_32FC2);
  const Similarity& pose = warp.head_pose;
  for (int y = 0; y < motion.rows; ++y) {
    const cv::Vec2f* from = warp.map.ptr<cv::Vec2f>(y);
    cv::Vec2f* out = motion.ptr<cv::Vec2f>(y);
    for (int x = 0; x < motion.cols; ++x) {
      const double sx = from[x][0], sy = from[x][1];
      out[x] = cv::Vec2f(float(pose(0, 0) * sx + pose(0, 1) * sy + pose(0, 2) - x),
                         float(pose(1, 0) * sx + pose(1, 1) * sy + pose(1, 2) - y));
    }
  }
  return motion;
}

void merge_close_points(const Points& target, const Points& source, double min_distance, double max_stretch,
                        Points& merged_target, Points& merged_source) {
  if (target.rows() != source.rows()) throw InvalidArgument("merge_close_points: point counts differ");
  const Eigen::Index n = target.rows();
  // Groups: "close on one side and stretched by more than max_stretch", transitively.
  const std::vector<Eigen::Index> root = detail::transitive_groups(n, [&](Eigen::Index i, Eigen::Index j) {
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

AlignedPrototype align_to_neutral(const cv::Mat& image, const Points& points, const cv::Mat& neutral_image,
                                  const Points& neutral_points, const AlignmentOptions& options) {
  if (image.channels() != neutral_image.channels())
    throw InvalidArgument("alignment: prototype has " + std::to_string(image.channels()) +
                          " channels, the neutral " + std::to_string(neutral_image.channels()));
  const AlignmentWarp warp = alignment_warp(points, neutral_points, neutral_image.size(), options);
  AlignedPrototype aligned;
  aligned.head_pose = warp.head_pose;
  aligned.points = warp.points;
  // From the image upsampled 2x band-limited: Lanczos-4 on the image itself kept 0.89-0.96 of its finest band
  // (issue 28), and synthesis resamples it once more on the way out.
  remap_image_band_limited(image, warp.map, aligned.image);
  aligned.motion = motion_field(warp);
  aligned.tone_curves.resize(size_t(image.channels()));
  if (options.equalize_colours) {
    const cv::Mat skin = skin_mask(neutral_points, neutral_image.size());
    aligned.tone_curves = fit_tone_curves(neutral_image, skin, aligned.image, skin);
    apply_tone_curves_on_face(aligned.tone_curves, neutral_points, aligned.image);
  }
  return aligned;
}

namespace {

constexpr int kQuantiles = 1024;

std::vector<float> masked_quantiles(const cv::Mat& channel, const cv::Mat& mask) {
  std::vector<float> values;
  values.reserve(static_cast<size_t>(cv::countNonZero(mask)));
  for (int y = 0; y < channel.rows; ++y) {
    const float* row = channel.ptr<float>(y);
    const unsigned char* inside = mask.ptr<unsigned char>(y);
    for (int x = 0; x < channel.cols; ++x)
      if (inside[x]) values.push_back(row[x]);
  }
  std::sort(values.begin(), values.end());
  std::vector<float> quantiles(kQuantiles);
  for (int k = 0; k < kQuantiles; ++k)
    quantiles[k] = values[static_cast<size_t>(double(k) / (kQuantiles - 1) * (values.size() - 1) + 0.5)];
  return quantiles;
}

}  // namespace

std::vector<ToneCurve> fit_tone_curves(const cv::Mat& reference, const cv::Mat& reference_mask, const cv::Mat& image,
                                       const cv::Mat& mask) {
  if (reference.channels() != image.channels() || reference.depth() != CV_32F || image.depth() != CV_32F)
    throw InvalidArgument("histogram matching: images must be float32 with the same channel count");
  if (reference_mask.size() != reference.size() || mask.size() != image.size() ||
      reference_mask.type() != CV_8UC1 || mask.type() != CV_8UC1)
    throw InvalidArgument("histogram matching: masks must be CV_8U and the size of their images");
  std::vector<ToneCurve> curves(size_t(image.channels()));
  if (cv::countNonZero(reference_mask) < 16 || cv::countNonZero(mask) < 16) return curves;
  std::vector<cv::Mat> channels, reference_channels;
  cv::split(image, channels);
  cv::split(reference, reference_channels);
  for (size_t c = 0; c < channels.size(); ++c) {
    const std::vector<float> from = masked_quantiles(channels[c], mask);
    const std::vector<float> to = masked_quantiles(reference_channels[c], reference_mask);
    // Knots of the tone curve: runs of equal source quantiles (ties, e.g. from 8-bit data) map to the mean
    // of their reference quantiles, so the curve is a function and stays monotone.
    ToneCurve& curve = curves[c];
    for (int k = 0; k < kQuantiles;) {
      int end = k;
      double sum = 0;
      while (end < kQuantiles && from[end] == from[k]) sum += to[end++];
      curve.x.push_back(from[k]);
      curve.y.push_back(float(sum / (end - k)));
      k = end;
    }
  }
  return curves;
}

void apply_tone_curves(const std::vector<ToneCurve>& curves, cv::Mat& image) {
  if (image.depth() != CV_32F || size_t(image.channels()) != curves.size())
    throw InvalidArgument("tone curves: a float32 image with one curve per channel expected");
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  for (size_t c = 0; c < channels.size(); ++c) {
    const std::vector<float>&knot_x = curves[c].x, &knot_y = curves[c].y;
    if (knot_x.empty()) continue;
    cv::Mat& channel = channels[c];
    for (int y = 0; y < channel.rows; ++y) {
      float* row = channel.ptr<float>(y);
      for (int x = 0; x < channel.cols; ++x) {
        const float v = row[x];
        if (knot_x.size() == 1 || v <= knot_x.front()) { row[x] = v - knot_x.front() + knot_y.front(); continue; }
        if (v >= knot_x.back()) { row[x] = v - knot_x.back() + knot_y.back(); continue; }
        const size_t i = static_cast<size_t>(std::upper_bound(knot_x.begin(), knot_x.end(), v) - knot_x.begin());
        const float t = (v - knot_x[i - 1]) / (knot_x[i] - knot_x[i - 1]);
        row[x] = knot_y[i - 1] + t * (knot_y[i] - knot_y[i - 1]);
      }
    }
  }
  cv::merge(channels, image);
}

void match_histograms(const cv::Mat& reference, const cv::Mat& reference_mask, const cv::Mat& mask, cv::Mat& image) {
  apply_tone_curves(fit_tone_curves(reference, reference_mask, image, mask), image);
}

void apply_tone_curves_on_face(const std::vector<ToneCurve>& curves, const Points& points, cv::Mat& image) {
  cv::Mat equalised = image.clone();
  apply_tone_curves(curves, equalised);
  const cv::Mat mask = face_mask(points, image.size());
  cv::Mat depth;  // how far inside the face mask (0 outside)
  cv::distanceTransform(mask, depth, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const double ramp = std::max(1.0, kEqualisedFaceRamp * std::sqrt(double(cv::countNonZero(mask))));
  const int channels = image.channels();
  cv::parallel_for_(cv::Range(0, image.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* inside = depth.ptr<float>(y);
      const float* curved = equalised.ptr<float>(y);
      float* out = image.ptr<float>(y);
      for (int x = 0; x < image.cols; ++x) {
        const double t = std::min(1.0, inside[x] / ramp);
        const float w = float(t * t * (3 - 2 * t));  // smoothstep
        for (int c = 0; c < channels; ++c)  // the curve's value exactly at w = 1
          out[x * channels + c] = w * curved[x * channels + c] + (1 - w) * out[x * channels + c];
      }
    }
  });
}

}  // namespace facesynth
