#include "rtl_model/memory/impl/memory_system.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/error.h"
#include "rtl_model/stats/stat_set.h"

namespace ts::rtl {

const char* table_name(Table t) {
  switch (t) {
    case Table::Nodes: return "nodes";
    case Table::Leaves: return "leaves";
    case Table::Parents: return "parents";
    case Table::Triangles: return "triangles";
    case Table::HashD: return "hash_d";
    case Table::HashT: return "hash_t";
    case Table::Stack: return "stack";
    case Table::kCount: break;
  }
  return "?";
}

const char* cache_name(CacheId c) {
  switch (c) {
    case CacheId::Nodes: return "nodes";
    case CacheId::Triangles: return "triangles";
    case CacheId::Hash: return "hash";
    case CacheId::Stack: return "stack";
    case CacheId::kCount: break;
  }
  return "?";
}

CacheId cache_of(Table t) {
  switch (t) {
    case Table::Nodes:
    case Table::Leaves:
    case Table::Parents: return CacheId::Nodes;
    case Table::Triangles: return CacheId::Triangles;
    case Table::HashD:
    case Table::HashT: return CacheId::Hash;
    case Table::Stack: return CacheId::Stack;
    case Table::kCount: break;
  }
  TS_PANIC("cache_of: no such table");
}

MemorySystem::MemorySystem(const Config& c)
    : latency_(c[P::memory_latency]), bpc_(c[P::memory_bytes_per_cycle]), max_outstanding_(c[P::memory_max_outstanding]) {
  struct Keys {
    P size, ways, line, hit, ports;
  };
  const Keys keys[kCacheCount] = {
      {P::cache_nodes_size_kib, P::cache_nodes_ways, P::cache_nodes_line_bytes, P::cache_nodes_hit_latency, P::cache_nodes_ports},
      {P::cache_triangles_size_kib, P::cache_triangles_ways, P::cache_triangles_line_bytes, P::cache_triangles_hit_latency,
       P::cache_triangles_ports},
      {P::cache_hash_size_kib, P::cache_hash_ways, P::cache_hash_line_bytes, P::cache_hash_hit_latency, P::cache_hash_ports},
      {P::cache_stack_size_kib, P::cache_stack_ways, P::cache_stack_line_bytes, P::cache_stack_hit_latency, P::cache_stack_ports},
  };
  for (int i = 0; i < kTableCount; ++i) cache_map_[i] = static_cast<uint8_t>(cache_of(static_cast<Table>(i)));
  auto shared = [&c](P share) { return c.choice(share) == "nodes"; };
  if (shared(P::cache_triangles_share)) cache_map_[static_cast<int>(Table::Triangles)] = uint8_t(CacheId::Nodes);
  if (shared(P::cache_hash_share)) {
    cache_map_[static_cast<int>(Table::HashD)] = uint8_t(CacheId::Nodes);
    cache_map_[static_cast<int>(Table::HashT)] = uint8_t(CacheId::Nodes);
  }
  if (shared(P::cache_stack_share)) cache_map_[static_cast<int>(Table::Stack)] = uint8_t(CacheId::Nodes);
  for (int i = 0; i < kCacheCount; ++i) {
    CacheState& s = caches_[i];
    s.cache.init(c[keys[i].size] * 1024, static_cast<uint32_t>(c[keys[i].ways]), static_cast<uint32_t>(c[keys[i].line]));
    s.hit_latency = static_cast<uint32_t>(c[keys[i].hit]);
    s.ports = static_cast<uint32_t>(c[keys[i].ports]);
  }
  inflight_.reserve(static_cast<uint32_t>(std::min<uint64_t>(max_outstanding_, 4096)));
}

uint64_t MemorySystem::transfer(uint64_t earliest, uint32_t bytes) {
  const uint64_t cycles = (bytes + bpc_ - 1) / bpc_;
  const uint64_t start = std::max(earliest, channel_free_);
  channel_free_ = start + cycles;
  channel_busy_cycles_ += cycles;
  return channel_free_;
}

void MemorySystem::cover(uint64_t from, uint64_t to) {
  if (to <= covered_until_) return;
  busy_cycles_ += to - std::max(from, covered_until_);
  covered_until_ = to;
}

void MemorySystem::add_reply(uint64_t ready, const InFlight& what) {
  TS_ASSERT(ready >= last_reply_, "memory replies must come back in channel order");
  last_reply_ = ready;
  inflight_.push(Reply{ready, what});
}


uint64_t MemorySystem::fill(Cache& c, uint32_t slot, uint64_t line, const MemRequest& r, uint64_t now,
                            uint64_t hit_ready, TableStats& ts) {
  ++ts.misses;
  if (c.valid(slot) && c.meta(slot).dirty) {
    transfer(now, c.line_bytes());
    writeback_bytes_ += c.line_bytes();
  }
  c.install(slot, line);
  if (r.write) {
    c.meta(slot).ready = hit_ready;  // allocated without a fetch: the entry is written whole
    return hit_ready;
  }
  const uint64_t line_ready = transfer(hit_ready + latency_, c.line_bytes());
  c.meta(slot).ready = line_ready;
  ts.memory_bytes += c.line_bytes();
  add_reply(line_ready, InFlight{line * c.line_bytes(), r.table, r.slot});
  cover(now, line_ready);
  return line_ready;
}

void MemorySystem::warm(Table table, uint64_t addr, uint32_t bytes, bool write) {
  Cache& c = caches_[cache_index(table)].cache;
  if (!c.enabled() || bytes == 0) return;
  for (uint64_t line = c.line_of(addr), last = c.line_of(addr + bytes - 1); line <= last; ++line) {
    uint32_t slot = c.find(line);
    if (slot == Cache::kMiss) {
      slot = c.victim(line);
      c.install(slot, line);
      c.meta(slot).ready = 0;
    }
    if (write) c.meta(slot).dirty = true;
    c.touch(slot);
  }
}

MemReply MemorySystem::access_rest(CacheState& cs, TableStats& ts, const MemRequest& r, uint64_t now) {
  Cache& c = cs.cache;
  MemReply rep;
  const uint64_t hit_ready = now + cs.hit_latency;
  if (!c.enabled()) {
    if (!r.write && inflight_.size() >= max_outstanding_) {
      ++ts.refused_full;
      rep.refused = MemRefusal::Full;
      return rep;
    }
    ++ts.misses;
    ts.memory_bytes += r.bytes;
    if (r.write) {
      transfer(now, r.bytes);
      rep.ready = now + 1;
    } else {
      rep.ready = transfer(now + latency_, r.bytes);
      add_reply(rep.ready, InFlight{r.addr, r.table, r.slot});
      cover(now, rep.ready);
    }
  } else {
    const uint64_t first = c.line_of(r.addr), last = c.line_of(r.addr + r.bytes - 1);
    uint64_t ready = hit_ready;
    if (first == last) {
      // One line (a node, a leaf record, most triangles): a miss or a write.
      uint32_t slot = c.find(first);
      if (slot == Cache::kMiss) {
        if (!r.write && inflight_.size() >= max_outstanding_) {
          ++ts.refused_full;
          rep.refused = MemRefusal::Full;
          return rep;
        }
        slot = c.victim(first);
        ready = fill(c, slot, first, r, now, hit_ready, ts);
      } else if (c.meta(slot).ready > hit_ready) {
        ++ts.pending_hits;
        ready = c.meta(slot).ready;
      } else {
        ++ts.hits;
      }
      if (r.write) c.meta(slot).dirty = true;
      c.touch(slot);
    } else {
      // Look every line up once (a request rarely touches more than two).
      constexpr uint64_t kMaxLines = 8;
      uint32_t found[kMaxLines];
      const bool cached = last - first + 1 <= kMaxLines;
      uint64_t need = 0;
      for (uint64_t l = first; l <= last; ++l) {
        const uint32_t f = c.find(l);
        if (cached) found[l - first] = f;
        need += f == Cache::kMiss ? 1 : 0;
      }
      if (!r.write && need && inflight_.size() + need > max_outstanding_) {
        ++ts.refused_full;
        rep.refused = MemRefusal::Full;
        return rep;
      }
      for (uint64_t l = first; l <= last; ++l) {
        uint32_t slot = cached ? found[l - first] : c.find(l);
        if (slot != Cache::kMiss && c.tag(slot) != l) slot = c.find(l);  // evicted by an earlier line of this request
        if (slot == Cache::kMiss) {
          slot = c.victim(l);
          ready = std::max(ready, fill(c, slot, l, r, now, hit_ready, ts));
        } else if (c.meta(slot).ready > hit_ready) {
          ++ts.pending_hits;
          ready = std::max(ready, c.meta(slot).ready);
        } else {
          ++ts.hits;
        }
        if (r.write) c.meta(slot).dirty = true;
        c.touch(slot);
      }
    }
    rep.ready = r.write ? hit_ready : ready;
  }
  take_port(cs, now);
  ++ts.requests;
  ts.bytes += r.bytes;
  if (inflight_.size() > max_inflight_) max_inflight_ = inflight_.size();
  return rep;
}

uint64_t MemorySystem::retry_cycle(MemRefusal why, uint64_t now) const {
  if (why == MemRefusal::Full) return std::max(now + 1, next_reply_cycle());
  return now + 1;
}

void MemorySystem::operate(uint64_t cycle) {
  now_ = cycle;
  retire(cycle);
}

uint64_t MemorySystem::next_event_cycle() const { return kNever; }

std::string MemorySystem::stuck_reason() const {
  if (inflight_.empty()) return {};
  const InFlight& f = inflight_.front().what;
  const uint64_t first_ready = inflight_.front().ready;
  return fmt::format("{} read(s) in flight to memory; the next to come back is {} at {:#x} for slot {}, at cycle {} "
                     "(memory.latency {})",
                     inflight_.size(), table_name(f.table), f.addr, f.slot, first_ready, latency_);
}

void MemorySystem::finish(uint64_t end) { end_ = end; }

void MemorySystem::report(StatSet& st) const {
  // Reads in flight past the end (none in a finished run) are not counted.
  const uint64_t busy = busy_cycles_ - (covered_until_ > end_ ? std::min(covered_until_ - end_, busy_cycles_) : 0);
  st.add("units.memory.busy_cycles", busy, "cycles", "cycles with at least one read in flight to memory");
  st.add("memory.channel.busy_cycles", channel_busy_cycles_, "cycles", "cycles the memory channel moved data");
  st.add("memory.channel.writeback_bytes", writeback_bytes_, "bytes", "dirty lines written back (stack spills)");
  st.add("memory.channel.max_reads_in_flight", max_inflight_, "reads", "most line reads in flight at once");
  uint64_t total_bytes = 0, total_mem = 0;
  for (int i = 0; i < kTableCount; ++i) {
    const TableStats& t = tables_[i];
    const std::string p = std::string("memory.") + table_name(static_cast<Table>(i)) + ".";
    const uint64_t lines = t.hits + t.pending_hits + t.misses;
    st.add(p + "requests", t.requests, "requests", "accesses the units made to this table");
    st.add(p + "bytes", t.bytes, "bytes", "bytes those accesses asked for");
    st.add(p + "memory_bytes", t.memory_bytes, "bytes", "bytes moved from memory for them (line fills)");
    st.add(p + "hits", t.hits, "lines", "cache lines found in the cache");
    st.add(p + "pending_hits", t.pending_hits, "lines", "cache lines found on their way in (merged into a miss)");
    st.add(p + "misses", t.misses, "lines", "cache lines read from memory");
    st.add_real(p + "hit_rate", ratio(double(t.hits), double(lines)), "1", "hits / lines touched");
    st.add(p + "refused", t.refused_port + t.refused_full, "accesses",
           "accesses refused and retried (cache port taken, or memory.max_outstanding reached)");
    total_bytes += t.bytes;
    total_mem += t.memory_bytes;
  }
  {
    // D and T together: the hash map as one table.
    const TableStats& d = tables_[static_cast<int>(Table::HashD)];
    const TableStats& t = tables_[static_cast<int>(Table::HashT)];
    const uint64_t hits = d.hits + t.hits, lines = hits + d.pending_hits + t.pending_hits + d.misses + t.misses;
    st.add("memory.hash.requests", d.requests + t.requests, "requests", "D and T reads through the memory system");
    st.add("memory.hash.bytes", d.bytes + t.bytes, "bytes", "bytes of D and T those reads asked for");
    st.add("memory.hash.memory_bytes", d.memory_bytes + t.memory_bytes, "bytes", "bytes moved from memory for D and T");
    st.add_real("memory.hash.hit_rate", ratio(double(hits), double(lines)), "1", "hash cache hits / lines touched");
  }
  st.add("memory.total.bytes", total_bytes, "bytes", "bytes all units asked for");
  st.add("memory.total.memory_bytes", total_mem + writeback_bytes_, "bytes", "bytes moved on the memory channel");
}

uint64_t MemorySystem::step(uint64_t cycle) {
  operate(cycle);
  return next_event_cycle();
}

}  // namespace ts::rtl
