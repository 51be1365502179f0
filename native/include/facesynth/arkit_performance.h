// Performances and ARKit takes, both ways: a tracked video's frames as a take of ARKit weights (Live Link
// Face's CSV), and a take as a performance of a rig (the points `animate` and the add-on take; for a mesh rig
// whose expressions are ARKit shapes, its feature vertices' positions).
#pragma once

#include <facesynth/arkit_solver.h>
#include <facesynth/arkit_take.h>
#include <facesynth/face_track.h>
#include <facesynth/model.h>
#include <facesynth/progress.h>
#include <facesynth/retargeting.h>

#include <opencv2/core.hpp>

namespace facesynth {

// A row per track frame at its time: solve_arkit_track's weights and head angles (head_angles) relative to
// the actor's neutral frame's pose — a still head reads 0 whichever way it faces the camera — and eye rotations
// 0 (not estimated). A lost frame repeats the last tracked frame's values (before the first, the first's): every
// frame keeps its row, so importers that count rows stay in time, and a lost face holds still as a phone's does.
// Timecode rate round(track.fps), times from 00:00:00:00. Errors as solve_arkit_track's.
ArkitTake arkit_take_of_track(const FaceTrack& track, const ArkitSolveOptions& options = {},
                              const ProgressCallback& progress = {});

// The take as the basis's face seen by a virtual camera (40 px per cm, 800 by 800): row r's points
// Π R(head_r) X(w_r) (R = I when options.keep_head_motion is false), frame r at the row's time from the take's
// start; then retarget_track onto the rig with the neutral X(0) as the actor's (or row
// options.actor_neutral_frame's face, a take's own calibration), strength as given. `name`: the track's video
// name (the take's file name). InvalidArgument for an empty take, a neutral row out of range, or retarget_track's.
FaceTrack retarget_arkit_take(const ArkitTake& take, const Points& rig_neutral, cv::Size rig_size,
                              const RetargetOptions& options = {}, const std::string& name = "take.csv");

// A take as a performance of a UV model (a mesh rig, uv_analysis.h) whose prototypes are named after ARKit
// shapes (arkit_shape_index: jawOpen, JawOpen, jawOpen_L, ...): for each row r, the feature vertices at
//   P_r = P_neutral + Σ_k w_r,k (P_k - P_neutral)
// over the prototypes k named after a shape (P: their N by 3 positions in the mesh's frame, w_r,k the row's
// weight of that shape). Prototypes named otherwise take no part; head angles do not apply (a mesh rig is in
// its own frame). Returns one N by 3 matrix per row. InvalidArgument for a photo model, an empty take, or a
// model none of whose prototypes is an ARKit shape (the message lists its names).
std::vector<Eigen::MatrixXd> arkit_take_positions(const ArkitTake& take, const Model& model);

// Of a model's prototypes, those named after an ARKit shape: (prototype index, shape index) pairs.
std::vector<std::pair<int, int>> arkit_named_prototypes(const Model& model);

}  // namespace facesynth
