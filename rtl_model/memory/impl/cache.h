#pragma once
// A set-associative cache's tag array with LRU replacement. Each line also
// remembers the cycle its data arrives, so a line allocated by a miss that is
// still in flight serves later accesses at that cycle (an MSHR merge) without
// a separate miss table. Tags are kept apart from the rest (one set's tags
// are one or two host cache lines), an invalid line holding kInvalid.
#include <cstdint>
#include <vector>

namespace ts::rtl {

class Cache {
 public:
  static constexpr uint64_t kInvalid = ~0ull;
  static constexpr uint32_t kMiss = 0xffffffffu;

  struct Meta {
    uint64_t ready = 0;  ///< cycle the line's data is there
    uint64_t lru = 0;    ///< last use, larger is more recent
    bool dirty = false;
  };

  /// size_bytes 0: no cache (every access goes to memory).
  void init(uint64_t size_bytes, uint32_t ways, uint32_t line_bytes) {
    line_bytes_ = line_bytes;
    shift_ = 0;
    while ((1u << shift_) < line_bytes) ++shift_;
    ways_ = ways;
    sets_ = size_bytes ? size_bytes / (uint64_t(ways) * line_bytes) : 0;
    pow2_ = sets_ && !(sets_ & (sets_ - 1));
    tags_.assign(sets_ * ways_, kInvalid);
    meta_.assign(sets_ * ways_, Meta{});
  }
  bool enabled() const { return sets_ != 0; }
  uint32_t line_bytes() const { return line_bytes_; }
  uint64_t line_of(uint64_t addr) const { return addr >> shift_; }

  /// The slot holding `line`, or kMiss; does not touch LRU.
  uint32_t find(uint64_t line) const {
    // Every way is compared (a line is in at most one): no branch on where it is.
    const uint64_t base = set_base(line);
    const uint64_t* t = &tags_[base];
    uint32_t slot = kMiss;
    if (ways_ == 4) {
      // The default shape, unrolled, and selected with masks: the compiler
      // turned the conditional form into a branch per way, which the host
      // mispredicts on most lookups.
      for (uint32_t w = 0; w < 4; ++w) {
        const uint32_t m = 0u - static_cast<uint32_t>(t[w] == line);
        slot = (slot & ~m) | (static_cast<uint32_t>(base + w) & m);
      }
      return slot;
    }
    for (uint32_t w = 0; w < ways_; ++w) slot = t[w] == line ? static_cast<uint32_t>(base + w) : slot;
    return slot;
  }
  /// The slot of the line that all of [addr, addr + bytes) lies in, when that
  /// line is in the cache; kMiss when it is not, when the bytes span two
  /// lines, or without a cache. Does not touch LRU.
  uint32_t find_within_line(uint64_t addr, uint32_t bytes) const {
    const uint64_t line = addr >> shift_;
    if ((sets_ == 0) | (((addr + bytes - 1) >> shift_) != line)) return kMiss;
    return find(line);
  }
  /// The slot to replace in `line`'s set (an invalid one, else the least recently used).
  uint32_t victim(uint64_t line) const {
    const uint64_t base = set_base(line);
    uint64_t v = base;
    for (uint32_t w = 0; w < ways_; ++w) {
      if (tags_[base + w] == kInvalid) return static_cast<uint32_t>(base + w);
      if (meta_[base + w].lru < meta_[v].lru) v = base + w;
    }
    return static_cast<uint32_t>(v);
  }
  uint64_t tag(uint32_t slot) const { return tags_[slot]; }
  bool valid(uint32_t slot) const { return tags_[slot] != kInvalid; }
  /// Puts `line` into `slot` (clean; the caller sets ready).
  void install(uint32_t slot, uint64_t line) {
    tags_[slot] = line;
    meta_[slot].dirty = false;
  }
  Meta& meta(uint32_t slot) { return meta_[slot]; }
  void touch(uint32_t slot) { meta_[slot].lru = ++clock_; }

 private:
  uint64_t set_base(uint64_t line) const { return (pow2_ ? (line & (sets_ - 1)) : (line % sets_)) * ways_; }
  std::vector<uint64_t> tags_;
  std::vector<Meta> meta_;
  uint64_t sets_ = 0, clock_ = 0;
  uint32_t ways_ = 1, line_bytes_ = 64, shift_ = 6;
  bool pow2_ = true;
};

}  // namespace ts::rtl
