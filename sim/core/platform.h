#pragma once
// One traversal source, compiled for the host and with nvcc (STYLE.md item 1).
// TS_HD marks functions that run on both; it is empty in host builds.
// TS_NOINLINE keeps a rarely taken slow path out of the caller's body.
#if defined(__CUDACC__)
#define TS_HD __host__ __device__
#define TS_INLINE __forceinline__
#define TS_NOINLINE __noinline__
#else
#define TS_HD
#define TS_INLINE inline __attribute__((always_inline))
#define TS_NOINLINE __attribute__((noinline))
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
