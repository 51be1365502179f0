// Progress reporting for long calls (analysis, evaluation): the CLI draws a bar, Blender its progress cursor.
#pragma once

#include <functional>
#include <string>

namespace facesynth {

// Called with the fraction done in [0, 1] and the name of the current stage. May be empty. Exceptions thrown
// by the callback abort the call (how a caller cancels).
using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

}  // namespace facesynth
