// Internal: which optional x86 instruction sets this CPU has, for the few loops built twice (portable, and
// AVX2 + F16C). Every such pair performs the same IEEE operations in the same order per element and the
// core is compiled without floating-point contraction, so both builds give bit-identical results.
#pragma once

#include <cstdlib>

namespace facesynth::detail {

// FACESYNTH_DISABLE_AVX2=1 forces the portable builds (tests compare the two to the bit).
inline bool has_avx2_f16c() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool supported = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("f16c") &&
                                !(std::getenv("FACESYNTH_DISABLE_AVX2") && *std::getenv("FACESYNTH_DISABLE_AVX2") == '1');
  return supported;
#else
  return false;
#endif
}

}  // namespace facesynth::detail
