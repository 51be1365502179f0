// ASCII lower case, whatever the process's locale: file extensions and column names compare without case.
// Internal to the core.
#pragma once

#include <cctype>
#include <string>

namespace facesynth::detail {

inline std::string lower_case(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

}  // namespace facesynth::detail
