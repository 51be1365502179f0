// libFuzzer target: the iBUG .pts parser. Any input either parses or throws FileError; nothing else.
#include <facesynth/errors.h>
#include <facesynth/points.h>

#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const facesynth::Points points = facesynth::parse_pts(
        std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.pts");
    // What parses must round-trip.
    if (facesynth::parse_pts(facesynth::format_pts(points), "again.pts") != points) __builtin_trap();
  } catch (const facesynth::FileError&) {
  }
  return 0;
}
