// libFuzzer target: the strict PNG and JPEG decoders and the EXR header check behind read_image (they drive
// libpng/libjpeg with longjmp error handling and parse EXR offsets themselves). Any input either decodes or
// throws FileError; nothing else. A 4 M-pixel limit keeps a header's declared size from exhausting memory.
#include <facesynth/errors.h>

#include <cstdint>
#include <string_view>

#include "image_decoders.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facesynth::detail;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  constexpr long long kFuzzMaxPixels = 1LL << 22;
  try {
    switch (sniff_image_format(bytes)) {
      case ImageFormat::kPng: decode_png(bytes, "fuzz.png", kFuzzMaxPixels); break;
      case ImageFormat::kJpeg: decode_jpeg(bytes, "fuzz.jpg", kFuzzMaxPixels); break;
      case ImageFormat::kExr: check_exr_header(bytes, "fuzz.exr", kFuzzMaxPixels); break;
      default: break;
    }
  } catch (const facesynth::FileError&) {
  }
  return 0;
}
