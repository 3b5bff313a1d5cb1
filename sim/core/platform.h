#pragma once
// One traversal source, compiled for the host and with nvcc (STYLE.md item 1).
// TS_HD marks functions that run on both; it is empty in host builds.
// TS_COLD marks a rarely taken slow path: on the host it stays out of the
// caller's body (noinline); on the device it is inlined, because there a call
// costs registers for every thread: ptxas adds the callee's registers to the
// caller's live ones. Measured on the timing kernels (nvcc 13.0.88 ptxas -v,
// sm_75; hash, parent, restart, stack) with the exact edge sign of
// core/exact.h: 126, 114, 114, 112 registers as a call, 99, 90, 90, 88
// inlined (80, 71, 71, 64 without the exact path at all).
#if defined(__CUDACC__)
#define TS_HD __host__ __device__
#define TS_INLINE __forceinline__
#define TS_COLD __forceinline__
#else
#define TS_HD
#define TS_INLINE inline __attribute__((always_inline))
#define TS_COLD inline __attribute__((noinline))
#endif

#include <cstdint>

namespace ts {

/// Count of trailing zero bits of a non-zero 64-bit word.
TS_HD TS_INLINE uint32_t ctz64(uint64_t x) {
#if defined(__CUDA_ARCH__)
  return static_cast<uint32_t>(__ffsll(static_cast<long long>(x)) - 1);
#else
  return static_cast<uint32_t>(__builtin_ctzll(x));
#endif
}

/// floor(log2(x)) for x > 0: the level of heap key x.
TS_HD TS_INLINE uint32_t log2_floor64(uint64_t x) {
#if defined(__CUDA_ARCH__)
  return 63u - static_cast<uint32_t>(__clzll(static_cast<long long>(x)));
#else
  return 63u - static_cast<uint32_t>(__builtin_clzll(x));
#endif
}

}  // namespace ts
