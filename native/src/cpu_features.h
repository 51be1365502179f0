// Internal: the few loops built more than once (portable, AVX2 + FMA + F16C, and for the TPS kernel AVX-512)
// and the one rule that picks a build for this CPU. Every build of a loop performs the same IEEE operations
// in the same order per element (a fused multiply-add is std::fma in the portable build) and the core is
// compiled without floating-point contraction, so all builds give bit-identical results.
#pragma once

#include <cstdlib>
#if defined(__x86_64__)
#include <cpuid.h>
#include <immintrin.h>
#endif

// FACESYNTH_X86_SIMD: whether this compiler builds the x86 variants at all (GCC or clang on x86-64).
// FACESYNTH_X86_BUILD(f): f where they are built, nullptr elsewhere (f is then never compiled).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FACESYNTH_X86_SIMD 1
#define FACESYNTH_X86_BUILD(function) (function)
#else
#define FACESYNTH_X86_SIMD 0
#define FACESYNTH_X86_BUILD(function) nullptr
#endif

namespace facesynth::detail {

#if FACESYNTH_X86_SIMD
// CPUID leaf 1, ECX bit 29 (asked directly: clang 14's __builtin_cpu_supports does not know "f16c"). The asm
// is volatile, unlike gcc 10's <cpuid.h>: gcc 10 took that one for a pure computation and hoisted it out of
// the once-only static initialisation below into the synthesis's row loop, and a virtual machine traps every
// CPUID (the zip's module, built with gcc 10, ran a frame 1.5x slower).
inline bool has_f16c() {
  unsigned eax = 1, ebx = 0, ecx = 0, edx = 0;
  __asm__ __volatile__("cpuid" : "+a"(eax), "=b"(ebx), "+c"(ecx), "=d"(edx));
  return (ecx & bit_F16C) != 0;
}
#endif

inline bool disabled_by(const char* variable) { return std::getenv(variable) && *std::getenv(variable) == '1'; }

// FACESYNTH_DISABLE_AVX2=1 forces the portable builds (tests compare the builds to the bit).
inline bool has_avx2_fma_f16c() {
#if FACESYNTH_X86_SIMD
  static const bool supported = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && has_f16c() &&
                                !disabled_by("FACESYNTH_DISABLE_AVX2");
  return supported;
#else
  return false;
#endif
}

// AVX-512 F/DQ/VL on top of AVX2; FACESYNTH_DISABLE_AVX512=1 leaves the AVX2 build, FACESYNTH_DISABLE_AVX2=1
// the portable one.
inline bool has_avx512() {
#if FACESYNTH_X86_SIMD
  static const bool supported = has_avx2_fma_f16c() && __builtin_cpu_supports("avx512f") &&
                                __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                                !disabled_by("FACESYNTH_DISABLE_AVX512");
  return supported;
#else
  return false;
#endif
}

// The build of one loop to run on this CPU: the widest one given (nullptr: not built) that the CPU has.
// Callers keep the answer in a function-local static, so the question is asked once.
template <typename Function>
Function fastest_build(Function portable, Function avx2 = nullptr, Function avx512 = nullptr) {
  if (avx512 && has_avx512()) return avx512;
  if (avx2 && has_avx2_fma_f16c()) return avx2;
  return portable;
}

}  // namespace facesynth::detail
