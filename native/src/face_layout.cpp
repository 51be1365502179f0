#include <facesynth/errors.h>
#include <facesynth/face_layout.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "number_text.h"

namespace facesynth {
namespace {

std::vector<int> range(int first, int last) {
  std::vector<int> indices(static_cast<size_t>(last - first + 1));
  std::iota(indices.begin(), indices.end(), first);
  return indices;
}

Eigen::Vector2d mean_of(const Points& points, int first, int last) {
  return points.middleRows(first, last - first + 1).colwise().mean().transpose();
}

std::vector<cv::Point> polygon(const Points& points, const std::vector<int>& indices) {
  std::vector<cv::Point> vertices;
  for (int i : indices) vertices.emplace_back(cvRound(points(i, 0)), cvRound(points(i, 1)));
  return vertices;
}

void fill_hull(const Points& points, cv::Mat& mask) {
  if (points.rows() < 3) return;
  std::vector<cv::Point2f> vertices;
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    vertices.emplace_back(static_cast<float>(points(i, 0)), static_cast<float>(points(i, 1)));
  std::vector<cv::Point2f> hull;
  cv::convexHull(vertices, hull);
  std::vector<cv::Point> rounded;
  for (const auto& p : hull) rounded.emplace_back(cvRound(p.x), cvRound(p.y));
  cv::fillConvexPoly(mask, rounded, cv::Scalar(255), cv::LINE_8);
}

}  // namespace

std::vector<std::pair<int, int>> dlib68_symmetric_pairs() {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < 8; ++i) pairs.emplace_back(i, 16 - i);        // jaw
  for (int i = 0; i < 5; ++i) pairs.emplace_back(17 + i, 26 - i);   // brows
  pairs.insert(pairs.end(), {{31, 35}, {32, 34}});                  // nostrils
  pairs.insert(pairs.end(), {{36, 45}, {37, 44}, {38, 43}, {39, 42}, {40, 47}, {41, 46}});  // eyes
  pairs.insert(pairs.end(), {{48, 54}, {49, 53}, {50, 52}, {55, 59}, {56, 58}});            // outer lips
  pairs.insert(pairs.end(), {{60, 64}, {61, 63}, {65, 67}});                                // inner lips
  return pairs;
}

std::vector<std::string> dlib68_point_names() {
  std::vector<std::string> names;
  for (int i = 0; i <= 16; ++i) names.push_back(i == 8 ? "chin" : "jaw_" + std::string(i < 10 ? "0" : "") + std::to_string(i));
  names.insert(names.end(), {"brow_l_outer", "brow_l_outer_mid", "brow_l_mid", "brow_l_inner_mid", "brow_l_inner",
                             "brow_r_inner", "brow_r_inner_mid", "brow_r_mid", "brow_r_outer_mid", "brow_r_outer"});
  names.insert(names.end(), {"nose_bridge_top", "nose_bridge_upper", "nose_bridge_lower", "nose_tip"});
  names.insert(names.end(), {"nostril_l", "nose_base_l", "nose_base", "nose_base_r", "nostril_r"});
  names.insert(names.end(), {"eye_l_outer", "eye_l_upper_outer", "eye_l_upper_inner", "eye_l_inner",
                             "eye_l_lower_inner", "eye_l_lower_outer", "eye_r_inner", "eye_r_upper_inner",
                             "eye_r_upper_outer", "eye_r_outer", "eye_r_lower_outer", "eye_r_lower_inner"});
  names.insert(names.end(), {"mouth_corner_l", "lip_upper_l_outer", "lip_upper_l", "lip_upper_mid", "lip_upper_r",
                             "lip_upper_r_outer", "mouth_corner_r", "lip_lower_r_outer", "lip_lower_r",
                             "lip_lower_mid", "lip_lower_l", "lip_lower_l_outer"});
  names.insert(names.end(), {"inner_lip_corner_l", "inner_lip_upper_l", "inner_lip_upper_mid", "inner_lip_upper_r",
                             "inner_lip_corner_r", "inner_lip_lower_r", "inner_lip_lower_mid", "inner_lip_lower_l"});
  return names;
}

std::vector<std::vector<int>> dlib68_feature_lines() {
  return {range(0, 16), range(17, 21), range(22, 26), range(27, 30), range(31, 35),
          range(36, 41), range(42, 47), range(48, 59), range(60, 67)};
}

Points forehead_points(const Points& face) {
  const Eigen::Vector2d right_eye = mean_of(face, 36, 41), left_eye = mean_of(face, 42, 47);
  const Eigen::Vector2d middle = 0.5 * (right_eye + left_eye), axis = left_eye - right_eye;
  const double d = axis.norm();
  const Eigen::Vector2d across = axis / d;
  Eigen::Vector2d up(across.y(), -across.x());
  if (up.dot(middle - mean_of(face, 48, 67)) < 0) up = -up;  // away from the mouth
  Points points(7, 2);
  for (int i = 0; i < 7; ++i) points.row(i) = (middle + (i - 3) * 0.4 * d * across + 1.1 * d * up).transpose();
  return points;
}

Points with_forehead_points(const Points& points) {
  if (points.rows() != kDlibPointCount) return points;
  const Points forehead = forehead_points(points);
  Points all(points.rows() + forehead.rows(), 2);
  all << points, forehead;
  return all;
}

cv::Mat face_mask(const Points& points, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  if (points.rows() == kDlibPointCount) {
    fill_hull(with_forehead_points(points), mask);
  } else if (points.rows() >= 3) {
    // Unknown layout: extend the hull upward (image -y) by 40% of its height for the forehead.
    const double height = points.col(1).maxCoeff() - points.col(1).minCoeff();
    Points raised = points;
    raised.col(1).array() -= 0.4 * height;
    Points both(points.rows() * 2, 2);
    both << points, raised;
    fill_hull(both, mask);
  }
  return mask;
}

cv::Mat skin_mask(const Points& points, cv::Size size) {
  cv::Mat mask = face_mask(points, size);
  if (points.rows() == kDlibPointCount) {
    for (const auto& region : {range(36, 41), range(42, 47), range(60, 67)})
      cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{polygon(points, region)}, cv::Scalar(0));
  }
  return mask;
}

cv::Mat finest_band_mask(const Points& points, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  if (points.rows() < 3) return mask;
  std::vector<cv::Point> all, hull;
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    all.emplace_back(int(std::lround(points(i, 0))), int(std::lround(points(i, 1))));
  cv::convexHull(all, hull);
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  if (points.rows() == kDlibPointCount)
    for (const auto& region : {range(36, 41), range(42, 47), range(60, 67)})
      cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{polygon(points, region)}, cv::Scalar(0));
  cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  return mask;
}

double eye_distance(const Points& face68) {
  return (face68.middleRows(42, 6).colwise().mean() - face68.middleRows(36, 6).colwise().mean()).norm();
}

double head_turn_degrees(const Points& points) {
  if (points.rows() != kDlibPointCount) return std::numeric_limits<double>::quiet_NaN();
  // Along the jaw's ends' axis, so a tilted head (roll) reads the same.
  const Eigen::RowVector2d right = points.row(0), axis = points.row(16) - right;
  const double span = axis.squaredNorm();
  if (!(span > 0)) return std::numeric_limits<double>::quiet_NaN();
  constexpr double kNoseDepthToHalfWidth = 0.8;
  const double r = (points.row(30) - right).dot(axis) / span;
  return std::atan((r - 0.5) * 2 / kNoseDepthToHalfWidth) * 180 / CV_PI;
}

void check_dlib68_face(const Points& points, const std::string& what) {
  if (points.rows() != kDlibPointCount)
    throw InvalidArgument(what + " must have 68 points (the ibug68 layout), got " + std::to_string(points.rows()));
  check_finite(points, what);
}

double eye_opening(const Points& p) {
  const auto gap = [&](int a, int b) { return (p.row(a) - p.row(b)).norm(); };
  const auto ratio = [&](int first) {
    return (gap(first + 1, first + 5) + gap(first + 2, first + 4)) / (2 * gap(first, first + 3));
  };
  return std::min(ratio(36), ratio(42));
}

double inner_lip_gap(const Points& p) {
  const auto gap = [&](int a, int b) { return (p.row(a) - p.row(b)).norm(); };
  return (gap(61, 67) + gap(62, 66) + gap(63, 65)) / (3 * eye_distance(p));
}

double FaceGroupGains::operator[](FaceGroup group) const {
  switch (group) {
    case FaceGroup::jaw: return jaw;
    case FaceGroup::brows: return brows;
    case FaceGroup::eyes: return eyes;
    case FaceGroup::mouth: return mouth;
    default: return 1.0;
  }
}

bool FaceGroupGains::all_one() const { return jaw == 1.0 && brows == 1.0 && eyes == 1.0 && mouth == 1.0; }

FaceGroup dlib68_group(int point) {
  if (point <= 16) return FaceGroup::jaw;
  if (point <= 26) return FaceGroup::brows;
  if (point <= 35) return FaceGroup::none;
  if (point <= 47) return FaceGroup::eyes;
  return FaceGroup::mouth;
}

const char* face_group_name(FaceGroup group) {
  switch (group) {
    case FaceGroup::jaw: return "jaw";
    case FaceGroup::brows: return "brows";
    case FaceGroup::eyes: return "eyes";
    case FaceGroup::mouth: return "mouth";
    default: return "none";
  }
}

double& face_group_gain(FaceGroupGains& gains, const std::string& name) {
  if (name == "jaw") return gains.jaw;
  if (name == "brows") return gains.brows;
  if (name == "eyes") return gains.eyes;
  if (name == "mouth") return gains.mouth;
  throw InvalidArgument("gains: no face group '" + name + "' (jaw, brows, eyes, mouth)");
}

void check_face_group_gains(const FaceGroupGains& gains) {
  for (FaceGroup group : {FaceGroup::jaw, FaceGroup::brows, FaceGroup::eyes, FaceGroup::mouth})
    if (!(gains[group] >= 0.0 && gains[group] <= kMaxFaceGroupGain))
      throw InvalidArgument(std::string("the ") + face_group_name(group) + " gain must be in [0, 10], got " +
                            std::to_string(gains[group]));
}

FaceGroupGains parse_face_group_gains(const std::string& text) {
  FaceGroupGains gains;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string pair = text.substr(start, comma - start);
    const std::size_t equals = pair.find('=');
    double value = 0.0;
    const char* end = equals == std::string::npos ? nullptr
                                                   : detail::parse_double(pair.data() + equals + 1,
                                                                          pair.data() + pair.size(), value);
    if (!end || end != pair.data() + pair.size())
      throw InvalidArgument("gains: expected GROUP=GAIN pairs such as brows=1.5,mouth=0.8, got '" + pair + "'");
    face_group_gain(gains, pair.substr(0, equals)) = value;
    start = comma + 1;
  }
  check_face_group_gains(gains);
  return gains;
}

}  // namespace facesynth
