// TRACK.json's fields as Python dicts, shared by the performance functions and Model.animate.
#pragma once

#include <facesynth/face_layout.h>
#include <facesynth/face_track.h>
#include <facesynth/retargeting.h>

#include <optional>
#include <string>

#include "bindings.h"

namespace facesynth::python {

// {video, fps, width, height, layout, frames: [{frame, time, points: (68, 2) float64 or None, confidence}]}
py::dict track_to_dict(const FaceTrack& track);
FaceTrack track_from_dict(const py::dict& track);

// {"jaw": g, "brows": g, "eyes": g, "mouth": g} (any subset; None: all 1) as FaceGroupGains; ValueError naming an
// unknown group or a gain outside [0, 10].
FaceGroupGains gains_from(const py::object& gains);

// retarget()'s and retarget_take()'s keywords as RetargetOptions: the table's (retarget_option_fields) in
// `keywords`, and the two that are not options of a rig but of a clip.
RetargetOptions retarget_options(std::optional<int> actor_neutral_frame, const py::object& gains,
                                 const py::kwargs& keywords);
// `text` followed by the retargeting keywords, listed from the table.
std::string retarget_docstring(const std::string& text);

}  // namespace facesynth::python
