#pragma once
// The perfect hash map from node key to node reference, as the traversal core
// and the unit model read it: two dependent reads, D then T (DESIGN.md block 2).
#include <cstdint>

#include "core/layout.h"
#include "core/platform.h"

namespace ts {

/// Which two-level scheme the tables were built for.
///  - Plain: slot = (k mod |T| + D[k mod |D|]) mod |T| (Tarjan and Yao 1979).
///  - Chd:   x = mix(k ^ seed); b = x_hi mod |D|; f = x_lo mod |T|;
///           g = 1 + mix(x) mod (|T|-1); D[b] = (d0, d1) packed as
///           d0 << d1_bits | d1; slot = (f + d0*g + d1) mod |T|
///           (a CHD-style per-bucket multiplier, Belazzougui et al. 2009).
enum class HashScheme : uint8_t { Plain = 0, Chd = 1 };

struct HashView {
  const uint32_t* d = nullptr;  ///< displacement table, d_size entries
  const NodeRef* t = nullptr;   ///< node table, t_size entries (|T| = number of keys)
  uint32_t d_size = 0;
  uint32_t t_size = 0;
  uint64_t seed = 0;
  HashScheme scheme = HashScheme::Chd;
  uint8_t d1_bits = 0;  ///< Chd: low bits of a D entry holding d1
};

TS_HD TS_INLINE uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

/// Multiply-shift range reduction of a 32-bit value to [0, n).
TS_HD TS_INLINE uint32_t fastrange32(uint32_t x, uint32_t n) {
  return static_cast<uint32_t>((static_cast<uint64_t>(x) * n) >> 32);
}

/// The per-key part of a lookup that needs no memory: bucket (index into D)
/// and the base values the displacement is applied to.
struct HashProbe {
  uint32_t bucket;
  uint32_t f;
  uint32_t g;
};

TS_HD TS_INLINE HashProbe hash_probe(HashScheme scheme, uint64_t seed, uint32_t d_size, uint32_t t_size,
                                     uint64_t key) {
  HashProbe p;
  if (scheme == HashScheme::Plain) {
    p.bucket = static_cast<uint32_t>(key % d_size);
    p.f = static_cast<uint32_t>(key % t_size);
    p.g = 0;
  } else {
    const uint64_t x = mix64(key ^ seed);
    p.bucket = fastrange32(static_cast<uint32_t>(x >> 32), d_size);
    p.f = fastrange32(static_cast<uint32_t>(x), t_size);
    const uint64_t y = mix64(x);
    p.g = t_size > 1 ? 1 + fastrange32(static_cast<uint32_t>(y), t_size - 1) : 0;
  }
  return p;
}

/// Slot in T for a probe and its D entry.
TS_HD TS_INLINE uint32_t hash_slot(HashScheme scheme, uint8_t d1_bits, uint32_t t_size, const HashProbe& p,
                                   uint32_t d_entry) {
  if (scheme == HashScheme::Plain) {
    return static_cast<uint32_t>((static_cast<uint64_t>(p.f) + d_entry) % t_size);
  }
  const uint64_t d0 = d_entry >> d1_bits;
  const uint64_t d1 = d_entry & ((1ull << d1_bits) - 1);
  return static_cast<uint32_t>((p.f + d0 * p.g + d1) % t_size);
}

/// A whole lookup, with the two dependent reads. Reports the D and T indices
/// read, for the counting hooks and the trace.
TS_HD TS_INLINE NodeRef hash_lookup(const HashView& h, uint64_t key, uint32_t* d_index, uint32_t* t_index) {
  const HashProbe p = hash_probe(h.scheme, h.seed, h.d_size, h.t_size, key);
  const uint32_t de = h.d[p.bucket];  // read 1
  const uint32_t slot = hash_slot(h.scheme, h.d1_bits, h.t_size, p, de);
  *d_index = p.bucket;
  *t_index = slot;
  return h.t[slot];  // read 2
}

}  // namespace ts
