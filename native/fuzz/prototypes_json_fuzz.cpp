// libFuzzer target: the prototypes.json parser (68 points). Parses or throws FileError; indices in range.
#include <facesynth/errors.h>
#include <facesynth/prototype_set.h>

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto metadata = facesynth::parse_prototype_metadata(
        std::string(reinterpret_cast<const char*>(data), size), 68, "fuzz.json");
    for (const auto& [i, j] : metadata.symmetric_pairs)
      if (i < 0 || i >= 68 || j < 0 || j >= 68) __builtin_trap();
    for (const auto& line : metadata.feature_lines)
      for (int index : line)
        if (index < 0 || index >= 68) __builtin_trap();
  } catch (const facesynth::FileError&) {
  }
  return 0;
}
