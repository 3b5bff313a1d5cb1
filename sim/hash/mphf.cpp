#include "hash/mphf.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <numeric>

#include "bvh/bvh.h"
#include "core/error.h"

namespace ts {

HashScheme parse_hash_scheme(const std::string& s) {
  if (s == "plain") return HashScheme::Plain;
  if (s == "chd") return HashScheme::Chd;
  throw UserError(fmt::format("unknown hash scheme '{}': use plain or chd", s));
}

const char* hash_scheme_name(HashScheme s) { return s == HashScheme::Plain ? "plain" : "chd"; }

namespace {

struct Attempt {
  bool ok = false;
  std::string why;
};

// A key as placement reads it: its probe, its value, and (once placed) its slot.
struct KeyRec {
  uint32_t f;
  uint32_t g;
  NodeRef value;
  uint32_t bucket;  // then the slot, once placed
};

// One attempt at |D| = d_size. On success fills h.d and h.t.
//
// Cost per key is memory traffic, so every pass but the last walks memory in
// order: keys are grouped by bucket in two stable counting-sort passes (first
// into 256 partitions whose write fronts stay in cache, then by bucket inside
// each partition), placement reads buckets of one size in index order, and T
// is written once at the end.
Attempt try_build(PerfectHash& h, std::span<const uint64_t> keys, std::span<const NodeRef> values, uint32_t d_size) {
  const uint32_t t_size = static_cast<uint32_t>(keys.size());
  const std::size_t n = keys.size();
  const HashCoeffs co = hash_coeffs(h.seed);
  // Count keys per bucket; the probes are recomputed below rather than
  // stored, which costs less than writing and reading them back.
  std::vector<uint32_t> start(d_size + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[hash_probe(h.scheme, co, d_size, t_size, keys[i]).bucket + 1];
  uint32_t max_size = 0;
  for (uint32_t b = 0; b < d_size; ++b) max_size = std::max(max_size, start[b + 1]);
  std::inclusive_scan(start.begin(), start.end(), start.begin());

  // Pass 1: stable partition by bucket range. Partition q holds buckets
  // [q * per, (q + 1) * per), so its keys end up contiguous at start[q * per];
  // 256 write fronts stay in L1.
  const uint32_t per = std::max<uint32_t>(1, (d_size + 255) / 256);
  const uint32_t parts = (d_size + per - 1) / per;
  std::vector<KeyRec> sorted(n);
  {
    std::vector<KeyRec> part(n);
    std::vector<uint32_t> front(parts);
    for (uint32_t q = 0; q < parts; ++q) front[q] = start[q * per];
    for (std::size_t i = 0; i < n; ++i) {
      const HashProbe p = hash_probe(h.scheme, co, d_size, t_size, keys[i]);
      part[front[p.bucket / per]++] = {p.f, p.g, values[i], p.bucket};
    }
    // Pass 2: stable by bucket inside each partition (a cache-sized range).
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (uint32_t q = 0; q < parts; ++q) {
      const uint32_t lo = start[q * per], hi = start[std::min(d_size, (q + 1) * per)];
      for (uint32_t i = lo; i < hi; ++i) sorted[fill[part[i].bucket]++] = part[i];
    }
  }
  // Buckets by decreasing size, ties by index (counting sort on size).
  std::vector<uint32_t> by_size_start(max_size + 2, 0);
  for (uint32_t b = 0; b < d_size; ++b) ++by_size_start[max_size - (start[b + 1] - start[b]) + 1];
  std::inclusive_scan(by_size_start.begin(), by_size_start.end(), by_size_start.begin());
  std::vector<uint32_t> order(d_size);
  for (uint32_t b = 0; b < d_size; ++b) order[by_size_start[max_size - (start[b + 1] - start[b])]++] = b;

  // Used slots, with bits [|T|, |T| + 128) mirroring slot (q mod |T|), so that
  // 64 slots from any start below |T| read as one word with the wrap-around.
  std::vector<uint64_t> used((t_size + 128 + 63) / 64 + 1, 0);
  auto is_used = [&](uint32_t s) { return (used[s >> 6] >> (s & 63)) & 1; };
  auto mark = [&](uint32_t s) {
    used[s >> 6] |= 1ull << (s & 63);
    for (uint64_t q = uint64_t(s) + t_size; q < uint64_t(t_size) + 128; q += t_size) used[q >> 6] |= 1ull << (q & 63);
  };
  // Free flags of slots p .. p+63 (mod |T|), p < |T|: bit j is slot p + j.
  auto free64 = [&](uint32_t p) -> uint64_t {
    const uint32_t w = p >> 6, o = p & 63;
    const uint64_t x = o ? (used[w] >> o) | (used[w + 1] << (64 - o)) : used[w];
    return ~x;
  };
  h.d.assign(d_size, 0);
  h.t.assign(t_size, kNoRef);
  // Chd: d0 takes two bits (core/hash_view.h: the unit forms its candidates
  // before the D read), and the entry has to fit 32 bits.
  const uint32_t d0_limit = h.scheme == HashScheme::Plain
                                ? 0
                                : std::min<uint32_t>(kChdD0Count - 1, h.d1_bits >= 32 ? 0 : (1u << (32 - h.d1_bits)) - 1);
  uint32_t free_cursor = 0;
  // Slots are noted in the key records and T is filled in one pass at the
  // end: writing T (random) inside the search stalled it on a miss per key.
  std::vector<uint32_t> base(max_size);
  uint32_t max_d0 = 0;
  uint64_t max_entry = 0;

  for (uint32_t oi = 0; oi < d_size; ++oi) {
    const uint32_t b = order[oi];
    const uint32_t s = start[b + 1] - start[b];
    if (s == 0) break;
    // Buckets of one size are read in index order, a stride the hardware
    // prefetcher misses: fetch the records a few buckets ahead.
    if (oi + 8 < d_size) {
      const KeyRec* ahead = sorted.data() + start[order[oi + 8]];
      __builtin_prefetch(ahead);
      __builtin_prefetch(ahead + 4);
    }
    KeyRec* bp = &sorted[start[b]];
    if (s == 1) {
      // A single key goes to the next free slot: no search needed.
      while (is_used(free_cursor)) ++free_cursor;
      const uint32_t f = bp[0].f;
      const uint32_t d1 = free_cursor >= f ? free_cursor - f : free_cursor + t_size - f;
      h.d[b] = d1;  // d0 = 0 in both schemes
      max_entry = std::max<uint64_t>(max_entry, d1);
      mark(free_cursor);
      bp[0].bucket = free_cursor;
      continue;
    }
    bool placed = false;
    // base[i] = (f + d0 * g) mod |T|, stepped by g (< |T|) without a division.
    for (uint32_t i = 0; i < s; ++i) base[i] = bp[i].f;
    for (uint32_t d0 = 0; d0 <= d0_limit && !placed; ++d0) {
      if (d0 > 0)
        for (uint32_t i = 0; i < s; ++i) {
          const uint32_t x = base[i] + bp[i].g;  // both < |T| < 2^31: no overflow
          base[i] = x >= t_size ? x - t_size : x;
        }
      bool distinct = true;
      for (uint32_t i = 0; i < s && distinct; ++i)
        for (uint32_t j = i + 1; j < s; ++j)
          if (base[i] == base[j]) {
            distinct = false;
            break;
          }
      if (!distinct) {
        if (h.scheme == HashScheme::Plain)
          return {false, fmt::format("|D|={}: bucket {} holds two keys with equal k mod |T|; it can never be placed",
                                     d_size, b)};
        continue;
      }
      // The smallest d1 with every key's slot free, 64 candidates at a time:
      // bit j of the AND of the keys' free words says d1 = w + j fits.
      for (uint32_t w = 0; w < t_size && !placed; w += 64) {
        uint64_t fit = w + 64 <= t_size ? ~0ull : (1ull << (t_size - w)) - 1;
        for (uint32_t i = 0; i < s && fit; ++i) {
          uint32_t p = base[i] + w;
          if (p >= t_size) p -= t_size;
          fit &= free64(p);
        }
        if (!fit) continue;
        const uint32_t d1 = w + static_cast<uint32_t>(std::countr_zero(fit));
        for (uint32_t i = 0; i < s; ++i) {
          uint32_t slot = base[i] + d1;
          if (slot >= t_size) slot -= t_size;
          mark(slot);
          bp[i].bucket = slot;
        }
        const uint32_t entry = h.scheme == HashScheme::Plain ? d1 : ((d0 << h.d1_bits) | d1);
        h.d[b] = entry;
        max_d0 = std::max(max_d0, d0);
        max_entry = std::max<uint64_t>(max_entry, entry);
        placed = true;
      }
    }
    if (!placed)
      return {false, fmt::format("|D|={}: bucket {} of {} keys found no free slots (placed {} of {} buckets)", d_size, b,
                                 s, oi, d_size)};
  }
  for (const KeyRec& r : sorted) h.t[r.bucket] = r.value;
  if (h.scheme == HashScheme::Plain) {
    h.d_entry_bits = std::max<uint32_t>(1, std::bit_width(max_entry));
  } else {
    h.d_entry_bits = h.d1_bits + static_cast<uint32_t>(std::bit_width(max_d0));
  }
  return {true, {}};
}

uint32_t next_coprime(uint32_t d, uint32_t t) {
  while (std::gcd(d, t) != 1) ++d;
  return d;
}

}  // namespace

PerfectHash build_perfect_hash(std::span<const uint64_t> keys, std::span<const NodeRef> values,
                               const HashOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (keys.size() != values.size()) TS_PANIC("hash keys and values differ in count");
  if (keys.empty()) throw UserError("cannot build a hash map of no keys");
  if (keys.size() >= (1ull << 31)) throw UserError(fmt::format("{} keys is more than the hash map's 2^31", keys.size()));
  if (!(opt.d_ratio > 0 && opt.d_ratio <= 4)) throw UserError(fmt::format("hash |D|/|T| {} out of range (0, 4]", opt.d_ratio));
  if (!(opt.grow > 1 && opt.grow <= 4)) throw UserError(fmt::format("hash growth factor {} out of range (1, 4]", opt.grow));
  PerfectHash h;
  h.scheme = opt.scheme;
  const uint32_t t_size = static_cast<uint32_t>(keys.size());
  h.d1_bits = static_cast<uint8_t>(std::max<int>(1, std::bit_width(t_size - 1)));
  uint32_t d_size = std::max<uint32_t>(1, static_cast<uint32_t>(opt.d_ratio * t_size));
  if (opt.scheme == HashScheme::Plain) d_size = next_coprime(d_size, t_size);
  uint64_t seed = opt.seed;
  // Chd: a failed attempt first tries new seeds at the same |D| (a seed gives
  // every bucket new candidate slots), and |D| grows when kSeedsPerSize of
  // them failed. With two bits of d0 a table of tens of keys needs that to
  // stay near |D| = |T| / 4 (31 keys: 0.32 growing at once, 0.26 so); large
  // tables place at the first attempt either way. The plain scheme has no
  // seed: |D| grows at once.
  constexpr uint32_t kSeedsPerSize = 4;
  uint32_t failed_at_size = 0;
  for (uint32_t attempt = 1; attempt <= opt.max_attempts; ++attempt) {
    h.seed = opt.scheme == HashScheme::Chd ? seed : 0;
    h.attempts = attempt;
    const Attempt a = try_build(h, keys, values, d_size);
    if (a.ok) {
      const auto t1 = std::chrono::steady_clock::now();
      h.build_seconds = std::chrono::duration<double>(t1 - t0).count();
      h.t_entry_bits = 0;
      for (NodeRef r : h.t) {
        const uint32_t addr = is_leaf(r) ? leaf_index(r) : static_cast<uint32_t>(r);
        h.t_entry_bits = std::max<uint32_t>(h.t_entry_bits, std::bit_width(addr));
      }
      h.t_entry_bits += 1;  // leaf flag
      const std::string bad = verify_perfect_hash(h, keys, values);
      if (!bad.empty()) TS_PANIC("perfect hash verification failed: " + bad);
      h.verified = true;
      h.verify_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      return h;
    }
    h.log.push_back(a.why);
    seed = mix64(seed + attempt);
    if (opt.scheme == HashScheme::Chd && ++failed_at_size < kSeedsPerSize) continue;
    failed_at_size = 0;
    const uint32_t grown = std::max<uint32_t>(d_size + 1, static_cast<uint32_t>(d_size * opt.grow));
    d_size = opt.scheme == HashScheme::Plain ? next_coprime(grown, t_size) : grown;
  }
  throw UserError(fmt::format("no perfect hash map for {} keys within {} attempts (last: {})", keys.size(),
                              opt.max_attempts, h.log.empty() ? "" : h.log.back()));
}

PerfectHash build_bvh_hash(const Bvh& bvh, const HashOptions& opt) {
  if (!bvh.keys_valid)
    throw UserError(fmt::format("tree depth {} needs {}-bit keys; the hash map holds 64-bit keys", bvh.depth,
                                bvh.depth + 1));
  std::vector<uint64_t> keys;
  std::vector<NodeRef> values;
  keys.reserve(bvh.node_count());
  values.reserve(bvh.node_count());
  for (std::size_t i = 0; i < bvh.nodes.size(); ++i) {
    keys.push_back(bvh.node_keys[i]);
    values.push_back(static_cast<NodeRef>(i));
  }
  for (std::size_t i = 0; i < bvh.leaves.size(); ++i) {
    keys.push_back(bvh.leaf_keys[i]);
    values.push_back(leaf_ref(static_cast<uint32_t>(i)));
  }
  return build_perfect_hash(keys, values, opt);
}

std::string verify_perfect_hash(const PerfectHash& h, std::span<const uint64_t> keys, std::span<const NodeRef> values) {
  if (h.t.size() != keys.size()) return fmt::format("|T| = {} but there are {} keys", h.t.size(), keys.size());
  const HashView v = h.view();
  for (std::size_t i = 0; i < keys.size(); ++i) {
    uint32_t di, ti;
    const NodeRef r = hash_lookup(v, keys[i], &di, &ti);
    if (r != values[i]) return fmt::format("key {} maps to slot {} holding {}, expected {}", keys[i], ti, r, values[i]);
  }
  return {};
}

}  // namespace ts
