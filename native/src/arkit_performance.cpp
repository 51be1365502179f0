#include <facesynth/arkit_performance.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>

#include <algorithm>
#include <cmath>

namespace facesynth {
namespace {

constexpr double kVirtualPixelsPerCm = 40.0;
constexpr int kVirtualFrameSize = 800;

Points virtual_view(const FacePoints3d& face, const Eigen::Matrix3d& rotation) {
  Points points(kDlibPointCount, 2);
  const double centre = kVirtualFrameSize / 2.0;
  for (int i = 0; i < kDlibPointCount; ++i) {
    const Eigen::Vector3d q = rotation * face.row(i).transpose();
    points(i, 0) = centre + kVirtualPixelsPerCm * q.x();
    points(i, 1) = centre - kVirtualPixelsPerCm * q.y();
  }
  return points;
}

}  // namespace

ArkitTake arkit_take_of_track(const FaceTrack& track, const ArkitSolveOptions& options,
                              const ProgressCallback& progress) {
  const ArkitTrackFit solved = solve_arkit_track(track, options, progress);
  const std::vector<std::optional<ArkitFit>>& fits = solved.frames;
  ArkitTake take;
  take.timecode_rate = std::clamp(static_cast<int>(std::lround(track.fps)), 1, 240);
  const auto first = std::find_if(fits.begin(), fits.end(), [](const auto& fit) { return fit.has_value(); });
  const ArkitFit* held = &**first;
  const double start = track.frames.front().time;
  for (std::size_t f = 0; f < fits.size(); ++f) {
    if (fits[f]) held = &*fits[f];
    ArkitTakeRow row;
    row.time = track.frames[f].time - start;
    row.weights = held->weights;
    row.head = head_angles(held->pose.rotation * solved.neutral_pose.rotation.transpose());  // turned since, in the camera's axes
    take.rows.push_back(row);
  }
  return take;
}

FaceTrack retarget_arkit_take(const ArkitTake& take, const Points& rig_neutral, cv::Size rig_size,
                              const RetargetOptions& options, const std::string& name) {
  if (take.rows.empty()) throw InvalidArgument("the take has no rows");
  const ArkitBasis& basis = arkit_basis();
  const auto view = [&](const ArkitTakeRow& row) {
    return virtual_view(basis.shape(row.weights.cwiseMax(0.0).cwiseMin(1.0)),
                        options.keep_head_motion ? head_rotation(row.head) : Eigen::Matrix3d::Identity());
  };
  FaceTrack actor;
  actor.video = name;
  actor.width = actor.height = kVirtualFrameSize;
  std::vector<double> steps;
  for (std::size_t r = 0; r < take.rows.size(); ++r) {
    TrackedFrame frame;
    frame.frame = static_cast<int>(r);
    frame.time = take.rows[r].time - take.rows.front().time;
    frame.points = view(take.rows[r]);
    frame.confidence = 1.0;
    actor.frames.push_back(std::move(frame));
    if (r > 0) steps.push_back(take.rows[r].time - take.rows[r - 1].time);
  }
  if (steps.empty()) {
    actor.fps = take.timecode_rate;
  } else {
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    actor.fps = 1.0 / steps[steps.size() / 2];
  }
  RetargetOptions retarget = options;
  if (options.actor_neutral_frame) {
    const int row = *options.actor_neutral_frame;
    if (row < 0 || row >= static_cast<int>(take.rows.size()))
      throw InvalidArgument("the take's neutral row " + std::to_string(row) + " is not in the take (rows 0 to " +
                            std::to_string(take.rows.size() - 1) + ")");
    retarget.actor_neutral = *actor.frames[row].points;
  } else {
    retarget.actor_neutral = virtual_view(basis.neutral, Eigen::Matrix3d::Identity());
  }
  return retarget_track(actor, rig_neutral, rig_size, retarget);
}

std::vector<std::pair<int, int>> arkit_named_prototypes(const Model& model) {
  std::vector<std::pair<int, int>> named;
  for (int i = 0; i < int(model.prototypes.size()); ++i) {
    if (i == model.neutral_index) continue;
    const int shape = arkit_shape_index(model.prototypes[size_t(i)].name);
    if (shape >= 0) named.emplace_back(i, shape);
  }
  return named;
}

std::vector<Eigen::MatrixXd> arkit_take_positions(const ArkitTake& take, const Model& model) {
  if (model.kind != ModelKind::uv_map)
    throw InvalidArgument("a take drives a mesh rig's feature vertices through a UV model, not a " +
                          model.description());
  if (take.rows.empty()) throw InvalidArgument("the take has no rows");
  const std::vector<std::pair<int, int>> named = arkit_named_prototypes(model);
  if (named.empty()) {
    std::string names;
    for (const ModelPrototype& p : model.prototypes) names += (names.empty() ? "" : ", ") + p.name;
    throw InvalidArgument("none of the model's expressions is named after an ARKit shape (" + names +
                          "): name them jawOpen, eyeBlinkLeft, ... (or JawOpen, eyeBlink_L)");
  }
  const Eigen::MatrixXd& neutral = model.prototypes[size_t(model.neutral_index)].positions;
  std::vector<Eigen::MatrixXd> offsets;
  for (const auto& [prototype, shape] : named) offsets.push_back(model.prototypes[size_t(prototype)].positions - neutral);
  std::vector<Eigen::MatrixXd> positions;
  positions.reserve(take.rows.size());
  for (const ArkitTakeRow& row : take.rows) {
    Eigen::MatrixXd p = neutral;
    for (size_t k = 0; k < named.size(); ++k) p += row.weights(named[k].second) * offsets[k];
    positions.push_back(std::move(p));
  }
  return positions;
}

}  // namespace facesynth
