// libFuzzer target: the Live Link Face CSV parser. Any input either parses or throws FileError; nothing else.
#include <facesynth/arkit_take.h>
#include <facesynth/errors.h>

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const facesynth::ArkitTake take =
        facesynth::parse_arkit_take(std::string(reinterpret_cast<const char*>(data), size), "fuzz.csv");
    // What parses and can be written (times of day under 24 h) must read back the same.
    std::string text;
    try {
      text = facesynth::format_arkit_take(take);
    } catch (const facesynth::InvalidArgument&) {
      return 0;
    }
    const facesynth::ArkitTake again = facesynth::parse_arkit_take(text, "again.csv", take.timecode_rate);
    if (again.rows.size() != take.rows.size()) __builtin_trap();
    for (std::size_t r = 0; r < take.rows.size(); ++r)
      if (again.rows[r].weights != take.rows[r].weights || again.rows[r].head != take.rows[r].head ||
          again.rows[r].eyes != take.rows[r].eyes || again.rows[r].time != take.rows[r].time)
        __builtin_trap();
  } catch (const facesynth::FileError&) {
  }
  return 0;
}
