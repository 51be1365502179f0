// An ARKit take (arkit_take.h) as a Python dict, both ways: {timecode_rate, has_head, shapes, time (N,),
// weights (N, 52), head (N, 3), eyes (N, 6)}, shared by the ARKit functions and Model.take_positions.
#pragma once

#include <facesynth/arkit_take.h>

#include "bindings.h"

namespace facesynth::python {

py::dict take_to_dict(const ArkitTake& take);
// ValueError naming the key that is missing or of the wrong shape.
ArkitTake take_from_dict(const py::dict& take);

}  // namespace facesynth::python
