#pragma once
// The memory system: four caches (nodes, triangles, hash tables, stack
// spills) in front of one memory channel. Triangles, hash tables and stack
// spills may share the node cache instead (cache.*.share "nodes": a GPU's
// unified L1/texture cache); their own cache is then left unused.
//
// Timing. A hit is ready hit_latency cycles after it is taken. A miss is
// found after hit_latency, reaches memory after memory.latency more, and its
// line then crosses the channel, which moves memory.bytes_per_cycle bytes a
// cycle and one transfer at a time: ready = max(taken + hit + latency,
// channel free) + ceil(line / bytes per cycle). An access to a line whose
// miss is still in flight waits for that miss (counted as a pending hit).
// Writes (stack spills) are write-back, write-allocate without a fetch (a
// stack entry is only read after it was written); evicting a dirty line
// costs a channel transfer. Without a cache (size 0) every access is one
// transfer of its own bytes.
#include <array>
#include <cstdint>
#include <string>

#include "rtl_model/common/queue.h"
#include "rtl_model/config/config.h"
#include "rtl_model/memory/i_memory.h"
#include "rtl_model/memory/impl/cache.h"

namespace ts::rtl {

class MemorySystem final : public IMemory {
 public:
  explicit MemorySystem(const Config& c);

  const char* name() const override { return "memory"; }
  void operate(uint64_t cycle) override;
  uint64_t next_event_cycle() const override;
  /// operate(cycle), then next_event_cycle(): one direct call for the clock
  /// loop, with both inlined.
  uint64_t step(uint64_t cycle);
  std::string stuck_reason() const override;
  void finish(uint64_t end) override;
  void report(StatSet& stats) const override;

  /// The units call it through the concrete type (ctx.mem), so the common
  /// case below (a one-line read that hits) inlines into their steps.
  MemReply access(const MemRequest& r, uint64_t now) override {
    CacheState& cs = caches_[cache_index(r.table)];
    TableStats& ts = tables_[static_cast<int>(r.table)];
    if (ports_taken(cs, now)) {
      ++ts.refused_port;
      return MemReply{0, MemRefusal::Port};
    }
    retire(now);
    // The common case on its own: a read within one line that is in the cache
    // (or on its way in). Nothing goes to memory, so nothing else changes.
    Cache& c = cs.cache;
    const uint32_t slot = r.write ? Cache::kMiss : c.find_within_line(r.addr, r.bytes);
    if (slot == Cache::kMiss) return access_rest(cs, ts, r, now);
    const uint64_t hit_ready = now + cs.hit_latency;
    const uint64_t line_ready = c.meta(slot).ready;
    const bool pending = line_ready > hit_ready;
    ++(pending ? ts.pending_hits : ts.hits);
    c.touch(slot);
    take_port(cs, now);
    ++ts.requests;
    ts.bytes += r.bytes;
    return MemReply{pending ? line_ready : hit_ready, MemRefusal::None};
  }
  /// Functional warming (the sampled model): the access's lines are looked
  /// up and, on a miss, installed as if already there; LRU order and dirty
  /// bits change as access() would change them. No time passes, no bytes
  /// move and no statistic counts it.
  void warm(Table table, uint64_t addr, uint32_t bytes, bool write);
  /// The cycle the next read in flight comes back (kNever: none), for the
  /// watchdog: the units waiting on memory hold their own reply times, so
  /// the memory system itself never needs to operate.
  uint64_t next_reply_cycle() const { return inflight_.empty() ? kNever : inflight_.front().ready; }
  uint64_t retry_cycle(MemRefusal why, uint64_t now) const override;
  /// When an access to `table` offered in cycle `now` would be refused
  /// because the cache's ports are taken: counts the refusal as access()
  /// does and returns true; else changes nothing. Lets a unit that retries
  /// every cycle skip building its request while the port stays taken.
  bool refuse_if_port_taken(Table table, uint64_t now) {
    const CacheState& cs = caches_[cache_index(table)];
    if (!ports_taken(cs, now)) return false;
    ++tables_[static_cast<int>(table)].refused_port;
    return true;
  }

  /// Counters of one table.
  struct TableStats {
    uint64_t requests = 0, bytes = 0;          ///< accesses and the bytes they asked for
    uint64_t hits = 0, pending_hits = 0, misses = 0;  ///< per cache line touched
    uint64_t memory_bytes = 0;                 ///< bytes moved on the channel for it (fills, own transfers)
    uint64_t refused_port = 0, refused_full = 0;
  };
  const TableStats& table_stats(Table t) const { return tables_[static_cast<int>(t)]; }

 private:
  struct alignas(128) CacheState {  // a power-of-two size: indexed with a shift
    Cache cache;
    uint32_t hit_latency = 1, ports = 1;
    uint64_t port_cycle = ~0ull;
    uint32_t port_used = 0;
  };
  // The cache serving a table: cache_of, except that triangles, hash tables
  // and stack spills go through the node cache when cache.*.share says so.
  int cache_index(Table t) const { return cache_map_[static_cast<int>(t)]; }
  struct InFlight {
    uint64_t addr;
    Table table;
    uint16_t slot;
  };
  // access() past the port check and the common case (a one-line read hit):
  // misses, writes, requests across lines, no cache.
  MemReply access_rest(CacheState& cs, TableStats& ts, const MemRequest& r, uint64_t now);
  // Whether every port of the cache was taken in cycle `now` (access() and
  // refuse_if_port_taken() refuse then).
  static bool ports_taken(const CacheState& cs, uint64_t now) {
    return (cs.port_cycle == now) & (cs.port_used >= cs.ports);
  }
  // Counts a taken access on the cache's ports for cycle `now`.
  static void take_port(CacheState& cs, uint64_t now) {
    cs.port_used = (cs.port_cycle == now ? cs.port_used : 0u) + 1u;
    cs.port_cycle = now;
  }
  uint64_t transfer(uint64_t earliest, uint32_t bytes);  // channel: returns the cycle the transfer ends
  // A miss of `line` into `slot` (write: allocated without a fetch): the cycle its data is there.
  uint64_t fill(Cache& c, uint32_t slot, uint64_t line, const MemRequest& r, uint64_t now, uint64_t hit_ready,
                TableStats& ts);
  void retire(uint64_t now) {
    while (!inflight_.empty() && inflight_.front().ready <= now) inflight_.pop();
  }
  void cover(uint64_t from, uint64_t to);

  std::array<CacheState, kCacheCount> caches_;
  std::array<uint8_t, kTableCount> cache_map_{};
  std::array<TableStats, kTableCount> tables_{};
  uint64_t latency_, bpc_, max_outstanding_;
  uint64_t channel_free_ = 0, channel_busy_cycles_ = 0, writeback_bytes_ = 0;
  /// Reads on their way back from memory, in the order they come back: the
  /// channel serves one transfer at a time, so their ready cycles only grow.
  struct Reply {
    uint64_t ready;
    InFlight what;
  };
  Fifo<Reply> inflight_;
  uint64_t last_reply_ = 0;
  void add_reply(uint64_t ready, const InFlight& what);
  uint64_t now_ = 0;
  uint64_t max_inflight_ = 0;
  // Busy cycles: the union of the [taken, ready) spans of the reads in
  // flight, kept as it grows (accesses come in cycle order).
  uint64_t busy_cycles_ = 0, covered_until_ = 0, end_ = 0;
};

}  // namespace ts::rtl
