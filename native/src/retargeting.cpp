#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/retargeting.h>
#include <facesynth/thin_plate_spline.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace facesynth {
namespace {

constexpr double kTransferRegularization = 1.0;  // λ in retargeting.h
constexpr double kJacobianStep = 0.5;            // px: central differences of the spline

// H in retargeting.h: points that follow the skull rather than the expression.
const std::vector<int>& head_points() {
  static const std::vector<int> indices = {27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 39, 42, 45};
  return indices;
}

Points rows_of(const Points& points, const std::vector<int>& indices) {
  Points picked(indices.size(), 2);
  for (std::size_t i = 0; i < indices.size(); ++i) picked.row(i) = points.row(indices[i]);
  return picked;
}

Similarity head_motion(const Points& neutral, const Points& frame) {
  return fit_similarity(rows_of(neutral, head_points()), rows_of(frame, head_points()));
}

// J_i for every point: the spline's Jacobian at each actor neutral point, by central differences.
std::vector<Eigen::Matrix2d> transfer_jacobians(const Points& actor_neutral, const Points& rig_neutral) {
  const ThinPlateSpline spline(actor_neutral, rig_neutral, kTransferRegularization);
  std::vector<Eigen::Matrix2d> jacobians(actor_neutral.rows());
  for (int i = 0; i < actor_neutral.rows(); ++i) {
    const Eigen::Vector2d at = actor_neutral.row(i).transpose();
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector2d step = Eigen::Vector2d::Unit(axis) * kJacobianStep;
      jacobians[i].col(axis) =
          (spline(Eigen::Vector2d(at + step)) - spline(Eigen::Vector2d(at - step))) / (2 * kJacobianStep);
    }
  }
  return jacobians;
}

}  // namespace

const OptionTable<RetargetOptions>& retarget_option_fields() {
  using O = RetargetOptions;
  static const OptionTable<RetargetOptions> table{"retargeting", {
      {"head_motion", "Head Motion", "Carry the actor's head motion over, scaled to the rig, or hold the rig's head still",
       OptionType::boolean, 0, 1,
       {{"keep", "Keep", "Scaled to the rig"}, {"remove", "Remove", "The rig's head stays"}}, "",
       [](const O& o) { return o.keep_head_motion ? 1.0 : 0.0; }, [](O& o, double v) { o.keep_head_motion = v != 0; }},
      {"strength", "Strength", "Expression strength: 0 holds the neutral, above 1 exaggerates", OptionType::real, 0,
       10, {}, "", [](const O& o) { return o.strength; }, [](O& o, double v) { o.strength = v; }},
  }};
  return table;
}

Points without_head_motion(const Points& points, const Points& reference) {
  return apply_similarity(head_motion(points, reference), points);
}

std::vector<double> distances_from_median_shape(const std::vector<Points>& faces) {
  std::vector<Points> normalised;
  for (const Points& face : faces) normalised.push_back(without_head_motion(face, faces.front()));
  Points median(kDlibPointCount, 2);
  std::vector<double> values(normalised.size());
  for (int i = 0; i < kDlibPointCount; ++i)
    for (int axis = 0; axis < 2; ++axis) {
      for (std::size_t f = 0; f < normalised.size(); ++f) values[f] = normalised[f](i, axis);
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      median(i, axis) = values[values.size() / 2];
    }
  std::vector<double> distances;
  for (const Points& face : normalised) distances.push_back((face - median).squaredNorm());
  return distances;
}

int median_shape_frame(const FaceTrack& track) {
  std::vector<const TrackedFrame*> tracked;
  std::vector<Points> faces;
  for (const TrackedFrame& frame : track.frames)
    if (frame.points) tracked.push_back(&frame), faces.push_back(*frame.points);
  if (tracked.empty()) throw InvalidArgument("the track has no tracked frame to take a neutral from");
  const std::vector<double> distances = distances_from_median_shape(faces);
  return tracked[std::min_element(distances.begin(), distances.end()) - distances.begin()]->frame;
}

const Points& actor_neutral_points(const FaceTrack& track, std::optional<int> frame) {
  const int neutral_frame = frame ? *frame : median_shape_frame(track);
  const auto neutral = std::find_if(track.frames.begin(), track.frames.end(),
                                    [&](const TrackedFrame& f) { return f.frame == neutral_frame; });
  if (neutral == track.frames.end())
    throw InvalidArgument("actor neutral frame " + std::to_string(neutral_frame) + " is not in the track (frames " +
                          std::to_string(track.frames.front().frame) + " to " +
                          std::to_string(track.frames.back().frame) + ")");
  if (!neutral->points)
    throw InvalidArgument("actor neutral frame " + std::to_string(neutral_frame) +
                          " was lost by the tracker (no points): choose a tracked frame");
  return *neutral->points;
}

FaceTrack retarget_track(const FaceTrack& track, const Points& rig_neutral, cv::Size rig_size,
                         const RetargetOptions& options) {
  check_options(retarget_option_fields(), options);
  check_face_group_gains(options.gains);
  check_dlib68_face(rig_neutral, "the rig's neutral points");
  if (rig_size.width <= 0 || rig_size.height <= 0) throw InvalidArgument("the rig's image size must be positive");
  const Points& actor_neutral =
      options.actor_neutral ? *options.actor_neutral : actor_neutral_points(track, options.actor_neutral_frame);
  check_dlib68_face(actor_neutral, "the actor's neutral points");

  const std::vector<Eigen::Matrix2d> jacobians = transfer_jacobians(actor_neutral, rig_neutral);
  const Eigen::RowVector2d actor_centre = rows_of(actor_neutral, head_points()).colwise().mean();
  const Eigen::RowVector2d rig_centre = rows_of(rig_neutral, head_points()).colwise().mean();
  const double head_scale = eye_distance(rig_neutral) / eye_distance(actor_neutral);

  FaceTrack result = track;
  result.width = rig_size.width;
  result.height = rig_size.height;
  for (TrackedFrame& frame : result.frames) {
    if (!frame.points) continue;
    check_dlib68_face(*frame.points, "frame " + std::to_string(frame.frame) + "'s points");
    const Similarity motion = head_motion(actor_neutral, *frame.points);
    const Points expression = apply_similarity(invert_similarity(motion), *frame.points) - actor_neutral;
    Points rig = rig_neutral;
    for (int i = 0; i < kDlibPointCount; ++i)
      rig.row(i) += options.strength * options.gains[dlib68_group(i)] *
                    (jacobians[i] * expression.row(i).transpose()).transpose();
    if (options.keep_head_motion) {
      const Eigen::Matrix2d turn = motion.leftCols<2>();  // σR
      const Eigen::RowVector2d moved = (turn * actor_centre.transpose() + motion.col(2)).transpose() - actor_centre;
      rig =
          ((turn * (rig.rowwise() - rig_centre).transpose()).transpose()).rowwise() + (rig_centre + head_scale * moved);
    }
    frame.points = std::move(rig);
  }
  return result;
}

}  // namespace facesynth
