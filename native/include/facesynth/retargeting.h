// Retargeting a tracked performance onto a rig's face: deformation transfer in 2-D.
//
// For each tracked frame t with points P_t (N_a: the actor's neutral shape, N_r: the rig's, both 68 by 2):
//   1. head motion: S_t = argmin_S Σ_{i in H} |S(N_a,i) - P_t,i|², a similarity over the points expression
//      barely moves (H: the nose bridge and nostrils 27-35, the eye corners 36, 39, 42, 45);
//   2. the expression in the actor's neutral frame: E_t = S_t⁻¹(P_t) - N_a;
//   3. carried onto the rig through the local linear map between the two neutral shapes: J_i, the Jacobian
//      at N_a,i of the thin-plate spline f with f(N_a) ≈ N_r (thin_plate_spline.h, λ = 1); X_t,i = N_r,i +
//      s g_i J_i E_t,i (s: strength; g_i: the gain of point i's face group, face_layout.h). Why λ = 1:
//      docs/design-notes.md, "Retargeting";
//   4. head motion re-applied at the rig's scale, or not: with c_a, c_r the centroids of H on N_a and N_r and
//      k = eye distance of N_r over that of N_a, writing S_t = [σR | T],
//        Q_t = c_r + σR (X_t - c_r) + k (S_t(c_a) - c_a)       (keep)
//        Q_t = X_t                                            (remove)
// When the rig's neutral is the actor's (N_r = N_a) f is the identity, J = I, k = 1, and keep with s = 1
// gives Q_t = S_t(S_t⁻¹(P_t)) = P_t: a performance retargets onto its own face unchanged.
#pragma once

#include <facesynth/face_layout.h>
#include <facesynth/face_track.h>
#include <facesynth/option_table.h>
#include <facesynth/points.h>

#include <opencv2/core.hpp>
#include <optional>

namespace facesynth {

struct RetargetOptions {
  std::optional<int> actor_neutral_frame;  // default: median_shape_frame(track)
  std::optional<Points> actor_neutral;     // the actor's neutral shape itself (68 by 2), instead of a frame's
  bool keep_head_motion = true;            // step 4's keep (true) or remove
  double strength = 1.0;  // s: scales the expression (not the head motion): 0 holds the neutral, > 1 exaggerates
  FaceGroupGains gains;   // g: and per part of the face: jaw, brows, eyes, mouth (each in [0, 10])
};

// The table of RetargetOptions (option_table.h): head_motion and strength, with their ranges and defaults. The
// CLI's retarget flags, retarget()'s and retarget_take()'s keywords, the stub and the add-on's are made from it.
const OptionTable<RetargetOptions>& retarget_option_fields();

// The tracked frame nearest the clip's median shape: every tracked frame's points taken onto the first
// tracked frame's by the head-motion similarity above, the coordinate-wise median of those, and the frame of
// least RMS distance to it. InvalidArgument when no frame is tracked.
int median_shape_frame(const FaceTrack& track);

// `points` (68 by 2) taken onto `reference`'s head pose by the head-motion similarity above (H's points), so
// two faces compare by expression alone.
Points without_head_motion(const Points& points, const Points& reference);

// How far each of `faces` (68 by 2 each, at least one) is from their coordinate-wise median shape, every face
// taken onto the first's head pose first (without_head_motion): the sum of squared point distances, one per face.
// median_shape_frame and choose_neutral (neutral_choice.h) pick the nearest.
std::vector<double> distances_from_median_shape(const std::vector<Points>& faces);

// The points of the actor's neutral frame: `frame`, or median_shape_frame(track) when none. InvalidArgument for
// a frame not in the track or lost (the message names the frame and the track's range).
const Points& actor_neutral_points(const FaceTrack& track, std::optional<int> frame);

// The performance on the rig: a track of the rig's image (rig_size; the video's name, fps, frame numbers,
// times and confidences kept; lost frames stay lost). rig_neutral: 68 by 2 in the rig's image.
// InvalidArgument for a strength or a gain outside [0, 10], an actor neutral frame out of range or lost (the message
// names the frame and the range), or a rig neutral that is not 68 finite points.
FaceTrack retarget_track(const FaceTrack& track, const Points& rig_neutral, cv::Size rig_size,
                         const RetargetOptions& options = {});

}  // namespace facesynth
