// libFuzzer target: the model file loader. Any input is either a valid model or a FileError — never a
// crash, an out-of-bounds read or an unbounded allocation (libFuzzer's -rss_limit_mb catches the latter).
#include <facesynth/errors.h>
#include <facesynth/model_file.h>

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream stream(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const facesynth::Model model = facesynth::read_model(stream, size, "fuzz.fsm");
    // A loaded model is internally consistent.
    if (model.prototypes.size() < 2 || model.neutral_index >= int(model.prototypes.size())) __builtin_trap();
  } catch (const facesynth::FileError&) {
  }
  return 0;
}
