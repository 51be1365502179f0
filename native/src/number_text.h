// Doubles to and from text whatever the process's locale (Blender may run under any LC_NUMERIC): std::from_chars
// and std::to_chars where the standard library has them for floating point (libstdc++ 11+), else the C
// library's strtod and snprintf under a "C" locale for this thread alone (gcc 10's, which builds the add-on's
// zip on Debian 11), giving the same text: the shortest that reads back to the same double, in the shorter of
// fixed and scientific notation. Internal to the core.
#pragma once

#include <string>

namespace facesynth::detail {

// Reads a double from [begin, end) as std::from_chars does (no leading space or '+', no hex); returns where
// the number ends, or nullptr when there is none or it is out of range.
const char* parse_double(const char* begin, const char* end, double& value);
// The shortest text that reads back to `value`, as std::to_chars(first, last, value) writes it.
std::string shortest_text(double value);

// The C library's versions, used where std's are missing; always built, so tests compare them with std's.
const char* parse_double_with_c_library(const char* begin, const char* end, double& value);
std::string shortest_text_with_c_library(double value);

}  // namespace facesynth::detail
