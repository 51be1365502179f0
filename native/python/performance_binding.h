// TRACK.json's fields as Python dicts, shared by the performance functions and Model.animate.
#pragma once

#include <facesynth/face_layout.h>
#include <facesynth/face_track.h>
#include <facesynth/retargeting.h>

#include <optional>

#include "bindings.h"

namespace facesynth::python {

// {video, fps, width, height, layout, frames: [{frame, time, points: (68, 2) float64 or None, confidence}]}
py::dict track_to_dict(const FaceTrack& track);
FaceTrack track_from_dict(const py::dict& track);

// {"jaw": g, "brows": g, "eyes": g, "mouth": g} (any subset; None: all 1) as FaceGroupGains; ValueError naming an
// unknown group or a gain outside [0, 10].
FaceGroupGains gains_from(const py::object& gains);

// retarget()'s and retarget_take()'s keywords as RetargetOptions.
RetargetOptions retarget_options(std::optional<int> actor_neutral_frame, bool head_motion, double strength,
                                 const py::object& gains);

}  // namespace facesynth::python
