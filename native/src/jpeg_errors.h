// libjpeg's error hook for the decoder and the encoder (private to the core): libjpeg calls error_exit on a
// fatal error and it must not return, so it longjmps back to the setjmp beside the codec's call, carrying the
// formatted message. Only plain data may live in the frames it jumps over.
#pragma once

#include <csetjmp>
#include <cstdio>
#include <jpeglib.h>

namespace facesynth::detail {

struct JpegErrors {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] inline void jpeg_on_error(j_common_ptr info) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  (*info->err->format_message)(info, errors->message);
  std::longjmp(errors->jump, 1);
}

}  // namespace facesynth::detail
