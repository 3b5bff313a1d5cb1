#pragma once
// Builds the minimal perfect hash map of core/hash_view.h: |T| equals the
// number of keys, D is built greedily, biggest bucket first (Fox, Heath, Chen
// and Daoud 1992), and grown when a bucket cannot be placed.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/hash_view.h"

namespace ts {

struct Bvh;

struct HashOptions {
  HashScheme scheme = HashScheme::Chd;
  double d_ratio = 0.25;     ///< starting |D| / |T|
  double grow = 1.1;         ///< factor |D| grows by after a failed attempt
  uint64_t seed = 0x7a11517;  ///< Chd: hash seed (changed on a failed attempt)
  uint32_t max_attempts = 64;
};

HashScheme parse_hash_scheme(const std::string& s);
const char* hash_scheme_name(HashScheme s);

struct PerfectHash {
  HashScheme scheme = HashScheme::Chd;
  uint64_t seed = 0;
  uint8_t d1_bits = 0;
  std::vector<uint32_t> d;
  std::vector<NodeRef> t;
  uint32_t attempts = 0;       ///< build attempts, the successful one included
  uint32_t d_entry_bits = 0;   ///< bits a D entry needs (largest value stored)
  uint32_t t_entry_bits = 0;   ///< bits a T entry needs (a node address and a leaf flag)
  double build_seconds = 0;    ///< construction (all attempts), without the verification pass
  double verify_seconds = 0;   ///< the verification pass: every key looked up
  bool verified = false;
  std::vector<std::string> log;  ///< one line per failed attempt: why |D| grew

  HashView view() const {
    HashView v;
    v.d = d.data();
    v.t = t.data();
    v.d_size = static_cast<uint32_t>(d.size());
    v.t_size = static_cast<uint32_t>(t.size());
    v.seed = seed;
    v.scheme = scheme;
    v.d1_bits = d1_bits;
    v.coeffs = hash_coeffs(seed);
    return v;
  }
  std::size_t keys() const { return t.size(); }
  /// Bits of the function per key: |D| * D-entry bits / keys.
  double bits_per_key() const { return t.empty() ? 0.0 : double(d.size()) * d_entry_bits / double(t.size()); }
  double d_over_t() const { return t.empty() ? 0.0 : double(d.size()) / double(t.size()); }
};

/// Builds the map for keys[i] -> values[i]. Keys must be unique. Throws
/// UserError (with the attempts made) when no table is found within
/// options.max_attempts.
PerfectHash build_perfect_hash(std::span<const uint64_t> keys, std::span<const NodeRef> values,
                               const HashOptions& options);

/// The map of every inner node and leaf key of `bvh` to its reference.
PerfectHash build_bvh_hash(const Bvh& bvh, const HashOptions& options);

/// Checks that every key lands on its own value; returns the first failure in
/// words or an empty string.
std::string verify_perfect_hash(const PerfectHash& h, std::span<const uint64_t> keys,
                                std::span<const NodeRef> values);

}  // namespace ts
