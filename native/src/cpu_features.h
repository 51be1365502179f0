// Internal: which optional x86 instruction sets this CPU has, for the few loops built twice (portable, and
// AVX2 + FMA + F16C; the TPS kernel also for AVX-512). Every such pair performs the same IEEE operations in the same order per element (a
// fused multiply-add is std::fma in the portable build) and the core is compiled without floating-point
// contraction, so both builds give bit-identical results.
#pragma once

#include <cstdlib>
#if defined(__x86_64__)
#include <cpuid.h>
#endif

namespace facesynth::detail {

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
// CPUID leaf 1, ECX bit 29 (asked directly: clang 14's __builtin_cpu_supports does not know "f16c").
inline bool has_f16c() {
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  return __get_cpuid(1, &eax, &ebx, &ecx, &edx) && (ecx & bit_F16C) != 0;
}
#endif

// FACESYNTH_DISABLE_AVX2=1 forces the portable builds (tests compare the two to the bit).
inline bool has_avx2_fma_f16c() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool supported = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && has_f16c() &&
                                !(std::getenv("FACESYNTH_DISABLE_AVX2") && *std::getenv("FACESYNTH_DISABLE_AVX2") == '1');
  return supported;
#else
  return false;
#endif
}

// AVX-512 F/DQ/VL on top of AVX2 (the TPS kernel's third build); FACESYNTH_DISABLE_AVX512=1 leaves the AVX2 build,
// FACESYNTH_DISABLE_AVX2=1 the portable one.
inline bool has_avx512() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool supported = has_avx2_fma_f16c() && __builtin_cpu_supports("avx512f") &&
                                __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                                !(std::getenv("FACESYNTH_DISABLE_AVX512") && *std::getenv("FACESYNTH_DISABLE_AVX512") == '1');
  return supported;
#else
  return false;
#endif
}

}  // namespace facesynth::detail
