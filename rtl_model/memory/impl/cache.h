#pragma once
// A set-associative cache's tag array with LRU replacement. Each line also
// remembers the cycle its data arrives, so a line allocated by a miss that is
// still in flight serves later accesses at that cycle (an MSHR merge) without
// a separate miss table.
#include <cstdint>
#include <vector>

namespace ts::rtl {

class Cache {
 public:
  struct Line {
    uint64_t tag = 0;    ///< line address (byte address / line bytes)
    uint64_t ready = 0;  ///< cycle the line's data is there
    uint64_t lru = 0;    ///< last use, larger is more recent
    bool valid = false;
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
    lines_.assign(sets_ * ways_, Line{});
  }
  bool enabled() const { return sets_ != 0; }
  uint32_t line_bytes() const { return line_bytes_; }
  uint64_t line_of(uint64_t addr) const { return addr >> shift_; }

  /// The line holding `line`, or null; does not touch LRU.
  Line* find(uint64_t line) {
    Line* set = set_of(line);
    for (uint32_t w = 0; w < ways_; ++w)
      if (set[w].valid && set[w].tag == line) return &set[w];
    return nullptr;
  }
  void touch(Line* l) { l->lru = ++clock_; }
  /// The line to replace in `line`'s set (an invalid one, else the least recently used).
  Line* victim(uint64_t line) {
    Line* set = set_of(line);
    Line* v = &set[0];
    for (uint32_t w = 0; w < ways_; ++w) {
      if (!set[w].valid) return &set[w];
      if (set[w].lru < v->lru) v = &set[w];
    }
    return v;
  }

 private:
  Line* set_of(uint64_t line) { return &lines_[(pow2_ ? (line & (sets_ - 1)) : (line % sets_)) * ways_]; }
  std::vector<Line> lines_;
  uint64_t sets_ = 0, clock_ = 0;
  uint32_t ways_ = 1, line_bytes_ = 64, shift_ = 6;
  bool pow2_ = true;
};

}  // namespace ts::rtl
