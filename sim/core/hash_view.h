#pragma once
// The perfect hash map from node key to node reference, as the traversal core
// and the unit model read it: two dependent reads, D then T (DESIGN.md block 2).
#include <cstdint>

#include "core/layout.h"
#include "core/platform.h"

namespace ts {

/// Which two-level scheme the tables were built for.
///  - Plain: slot = (k mod |T| + D[k mod |D|]) mod |T| (Tarjan and Yao 1979).
///  - Chd:   x = mix64(k ^ seed); b = x_hi |D| >> 32, f = x_lo |T| >> 32
///           (multiply-high range reduction, Lemire 2019);
///           g = 1 + (h |T|-1 >> 32) with h = (a k + c) mod 2^64 >> 32
///           (multiply-add-shift, Dietzfelbinger 1996; a odd, a and c from
///           the seed); D[b] = d0 << d1_bits | d1 with d0 < kChdD0Count and
///           d1 < |T|; slot = ((f + d0 g) mod |T| + d1) mod |T| (a CHD-style
///           per-bucket multiplier and displacement, Belazzougui et al. 2009).
///           Made for hardware (issue 18): no divider anywhere; the hashing
///           is two multiplies deep (mix64), then one multiply-high, and g's
///           multiply-add runs beside mix64; the four candidates
///           (f + d0 g) mod |T| are formed before the D read by additions
///           modulo |T| (an addition and a conditional subtraction each), so
///           after it only a 4:1 select, an addition and a conditional
///           subtraction remain (rtl_model/rtl/hash_pipe.sv).
enum class HashScheme : uint8_t { Plain = 0, Chd = 1 };

/// Chd: values d0 can take (0 .. kChdD0Count-1), two bits of a D entry: the
/// candidates the unit forms before the D read.
inline constexpr uint32_t kChdD0Count = 4;

/// Chd: the seed and the multiply-add-shift coefficients derived from it once
/// per table (the unit holds them in configuration registers).
struct HashCoeffs {
  uint64_t seed = 0;
  uint64_t a = 1;  ///< odd multiplier of g's hash
  uint64_t c = 0;  ///< addend of g's hash
};

struct HashView {
  const uint32_t* d = nullptr;  ///< displacement table, d_size entries
  const NodeRef* t = nullptr;   ///< node table, t_size entries (|T| = number of keys)
  uint32_t d_size = 0;
  uint32_t t_size = 0;
  uint64_t seed = 0;
  HashScheme scheme = HashScheme::Chd;
  uint8_t d1_bits = 0;  ///< Chd: low bits of a D entry holding d1
  HashCoeffs coeffs;    ///< Chd: hash_coeffs(seed)
};

TS_HD TS_INLINE uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

/// The coefficients of the Chd hashes for a seed (host side, once per table).
TS_HD TS_INLINE HashCoeffs hash_coeffs(uint64_t seed) {
  HashCoeffs k;
  k.seed = seed;
  k.a = mix64(seed + 1u) | 1u;
  k.c = mix64(seed + 2u);
  return k;
}

/// Multiply-shift range reduction of a 32-bit value to [0, n).
TS_HD TS_INLINE uint32_t fastrange32(uint32_t x, uint32_t n) {
  return static_cast<uint32_t>((static_cast<uint64_t>(x) * n) >> 32);
}

/// Multiply-add-shift: the high 32 bits of a k + c mod 2^64.
TS_HD TS_INLINE uint32_t mul_add_shift(uint64_t a, uint64_t c, uint64_t k) {
  return static_cast<uint32_t>((a * k + c) >> 32);
}

/// The per-key part of a lookup that needs no memory: bucket (index into D)
/// and the base values the displacement is applied to.
struct HashProbe {
  uint32_t bucket;
  uint32_t f;
  uint32_t g;
};

TS_HD TS_INLINE HashProbe hash_probe(HashScheme scheme, const HashCoeffs& c, uint32_t d_size, uint32_t t_size,
                                     uint64_t key) {
  HashProbe p;
  if (scheme == HashScheme::Plain) {
    p.bucket = static_cast<uint32_t>(key % d_size);
    p.f = static_cast<uint32_t>(key % t_size);
    p.g = 0;
  } else {
    const uint64_t x = mix64(key ^ c.seed);
    p.bucket = fastrange32(static_cast<uint32_t>(x >> 32), d_size);
    p.f = fastrange32(static_cast<uint32_t>(x), t_size);
    p.g = t_size > 1 ? 1 + fastrange32(mul_add_shift(c.a, c.c, key), t_size - 1) : 0;
  }
  return p;
}

/// Slot in T for a probe and its D entry. Chd: d0 < kChdD0Count and
/// d1 < |T| by construction (the builder's search); f, g < |T|.
TS_HD TS_INLINE uint32_t hash_slot(HashScheme scheme, uint8_t d1_bits, uint32_t t_size, const HashProbe& p,
                                   uint32_t d_entry) {
  if (scheme == HashScheme::Plain) {
    return static_cast<uint32_t>((static_cast<uint64_t>(p.f) + d_entry) % t_size);
  }
  const uint64_t d0 = d_entry >> d1_bits;
  const uint64_t d1 = d_entry & ((1ull << d1_bits) - 1);
  const uint64_t base = (p.f + d0 * p.g) % t_size;
  return static_cast<uint32_t>((base + d1) % t_size);
}

/// A whole lookup, with the two dependent reads. Reports the D and T indices
/// read, for the counting hooks and the trace.
TS_HD TS_INLINE NodeRef hash_lookup(const HashView& h, uint64_t key, uint32_t* d_index, uint32_t* t_index) {
  const HashProbe p = hash_probe(h.scheme, h.coeffs, h.d_size, h.t_size, key);
  const uint32_t de = h.d[p.bucket];  // read 1
  const uint32_t slot = hash_slot(h.scheme, h.d1_bits, h.t_size, p, de);
  *d_index = p.bucket;
  *t_index = slot;
  return h.t[slot];  // read 2
}

}  // namespace ts
