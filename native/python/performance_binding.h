// TRACK.json's fields as Python dicts, shared by the performance functions and Model.animate.
#pragma once

#include <facesynth/face_track.h>

#include "bindings.h"

namespace facesynth::python {

// {video, fps, width, height, layout, frames: [{frame, time, points: (68, 2) float64 or None, confidence}]}
py::dict track_to_dict(const FaceTrack& track);
FaceTrack track_from_dict(const py::dict& track);

}  // namespace facesynth::python
