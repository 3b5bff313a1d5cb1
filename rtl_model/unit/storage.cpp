#include "rtl_model/unit/storage.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>

#include "core/error.h"
#include "golden/stats.h"

namespace ts::rtl {

namespace {

uint64_t ceil_log2(uint64_t x) { return x <= 1 ? 0 : static_cast<uint64_t>(std::bit_width(x - 1)); }
uint64_t round_up(uint64_t x, uint64_t to) { return (x + to - 1) / to * to; }

P registers_key(Method m) {
  switch (m) {
    case Method::Stack: return P::unit_registers_stack;
    case Method::Restart: return P::unit_registers_restart;
    case Method::Parent: return P::unit_registers_parent;
    case Method::Hash: return P::unit_registers_hash;
  }
  TS_PANIC("registers_key: no such method");
}

bool registers_mode(const Config& c) { return c.choice(P::unit_state_bits_from) == "registers"; }

// Registers one group of unit.slot_group slots takes, as a GPU allocates
// them: registers per thread x group, rounded up to the allocation granule.
uint64_t group_registers(const TraceInfo& t, const Config& c) {
  const uint64_t regs = c[registers_key(t.method)];
  if (regs == 0)
    throw UserError(fmt::format("unit.state_bits_from \"registers\" needs the {} kernel's registers per thread: set "
                                "unit.registers.{} (trailsim regs prints them)",
                                method_name(t.method), method_name(t.method)));
  return round_up(regs * c[P::unit_slot_group], c[P::unit_register_granule]);
}

uint64_t stack_onchip_bits(const TraceInfo& t, const RegisterWidths& w, const Config& c) {
  return t.method == Method::Stack && !registers_mode(c) ? c[P::stack_onchip_entries] * w.address : 0;
}

// The stack-spill cache's bits (data and tags) when the stack method has one of its own.
uint64_t stack_cache_bits(const TraceInfo& t, const Config& c, uint32_t address_bits) {
  const CacheShape s = cache_shape(t, c, "stack", address_bits);
  return s.lines * (s.line_bytes * 8 + s.tag_bits_per_line);
}

uint32_t address_bits_of(const TraceInfo& t, const Config& c) {
  const AddressMap m = AddressMap::make(t, c);
  return static_cast<uint32_t>(std::max<uint64_t>(1, std::bit_width(m.end - 1)));
}

}  // namespace

uint64_t Storage::total_bits() const {
  uint64_t s = 0;
  for (const StorageItem& i : items) s += i.bits();
  return s;
}

const StorageItem* Storage::find(const std::string& name) const {
  for (const StorageItem& i : items)
    if (i.name == name) return &i;
  return nullptr;
}

nlohmann::json Storage::to_json() const {
  nlohmann::json s = nlohmann::json::object();
  for (const StorageItem& i : items)
    s[i.name] = {{"bits", i.bits()}, {"entries", i.entries}, {"bits_per_entry", i.bits_per_entry}, {"what", i.what}};
  return {{"total_bits", total_bits()}, {"total_kib", double(total_bits()) / 8192.0}, {"structures", s}};
}

std::vector<std::pair<std::string, uint64_t>> slot_entry_bits(const TraceInfo& t, const RegisterWidths& w,
                                                              const Config& c) {
  std::vector<std::pair<std::string, uint64_t>> parts;
  if (registers_mode(c)) {
    // Per slot: the group's allocation shared out (exact when the granule
    // divides it, as 256 registers over a 32-thread warp do).
    const uint64_t group = c[P::unit_slot_group];
    parts.push_back({"registers", group_registers(t, c) * c[P::unit_register_bits] / group});
    return parts;
  }
  if (c[P::unit_ray_data_bits]) parts.push_back({"ray_data", c[P::unit_ray_data_bits]});
  // The golden model's accounting with the unit's widths (the trail width
  // stands for the depth, as in the models' state_bits_per_ray); the stack's
  // entries are a structure of their own.
  StateBits sb = state_bits(t.method, t.blocks, w.trail, w.address, 0);
  for (auto& [name, bits] : sb.regs) {
    if (name == "stack") continue;
    parts.push_back({name, name == "key" ? w.key : bits});
  }
  return parts;
}

nlohmann::json SlotChoice::to_json() const {
  nlohmann::json j = {{"count", count}, {"bits_per_ray", bits_per_ray}, {"why", why}};
  if (budget_bits) {
    j["budget_bits"] = budget_bits;
    j["outside_bits"] = outside_bits;
  }
  return j;
}

SlotChoice choose_slots(const TraceInfo& t, const RegisterWidths& w, const Config& c) {
  SlotChoice s;
  uint64_t entry = 0;
  std::string parts;
  for (const auto& [name, bits] : slot_entry_bits(t, w, c)) {
    entry += bits;
    parts += fmt::format("{}{} {}", parts.empty() ? "" : " + ", name, bits);
  }
  const uint64_t onchip = stack_onchip_bits(t, w, c);
  if (onchip) parts += fmt::format(" + on-chip stack {} x {}", c[P::stack_onchip_entries], w.address);
  s.bits_per_ray = entry + onchip;
  s.budget_bits = c[P::unit_state_budget_bits];
  if (s.budget_bits == 0) {
    s.count = static_cast<uint32_t>(c[P::unit_ray_slots]);
    s.why = fmt::format("unit.ray_slots (no unit.state_budget_bits); {} bits per ray = {}", s.bits_per_ray, parts);
    return s;
  }
  std::string outside;
  if (t.method == Method::Stack && c[P::unit_budget_counts_stack_cache]) {
    // The cache's tags depend on the address map, which depends on the
    // slots; sized with the most slots the unit may have, so the budget
    // never holds less than the cache really takes.
    Config most = c;
    most.set(P::unit_ray_slots, static_cast<int64_t>(std::min<uint64_t>(c[P::unit_max_ray_slots], 4096)));
    s.outside_bits = stack_cache_bits(t, c, address_bits_of(t, most));
    if (s.outside_bits)
      outside = fmt::format(" after the stack-spill cache's {} bits (unit.budget_counts_stack_cache)", s.outside_bits);
    if (s.outside_bits >= s.budget_bits)
      throw UserError(fmt::format(
          "unit.state_budget_bits = {} is too small for one ray: the stack-spill cache alone takes {} bits "
          "(cache.stack.size_kib {} KiB, data and tags; unit.budget_counts_stack_cache = 1), and a ray needs {} bits "
          "more ({})",
          s.budget_bits, s.outside_bits, c[P::cache_stack_size_kib], s.bits_per_ray, parts));
  }
  const uint64_t budget = s.budget_bits - s.outside_bits;
  const uint64_t group = c[P::unit_slot_group], parts_n = c[P::unit_budget_partitions];
  const uint64_t group_bits =
      registers_mode(c) ? group_registers(t, c) * c[P::unit_register_bits] : group * s.bits_per_ray;
  const uint64_t per_part = budget / parts_n;
  uint64_t count = parts_n * (per_part / group_bits) * group;
  std::string how = group == 1 && parts_n == 1
                        ? fmt::format("floor({} / {} bits per ray)", budget, s.bits_per_ray)
                        : fmt::format("{} partitions x floor({} / {} bits per group of {}) x {}", parts_n, per_part,
                                      group_bits, group, group);
  const uint64_t block = c[P::unit_block_slots];
  if (block) {
    count = count / block * block;
    how += fmt::format(", whole blocks of {}", block);
  }
  const uint64_t cap = std::min<uint64_t>(c[P::unit_max_ray_slots], 4096);
  if (count > cap) {
    how += fmt::format(" = {}, capped at unit.max_ray_slots {}", count, cap);
    count = cap;
  }
  if (count == 0)
    throw UserError(fmt::format("unit.state_budget_bits = {} is too small for one ray: {} needs {} bits per ray ({}){}{}",
                                s.budget_bits, method_name(t.method), s.bits_per_ray, parts,
                                group > 1 ? fmt::format(", {} bits per group of {} slots", group_bits, group) : "",
                                outside.empty() ? "" : fmt::format(", and the stack-spill cache takes {} bits first",
                                                                   s.outside_bits)));
  s.count = static_cast<uint32_t>(count);
  s.why = fmt::format("unit.state_budget_bits {}{}: {} = {} slots; {} bits per ray = {}", s.budget_bits, outside, how,
                      count, s.bits_per_ray, parts);
  return s;
}

Config with_slots(const Config& c, const SlotChoice& s) {
  Config out = c;
  out.set(P::unit_ray_slots, s.count);
  return out;
}

CacheShape cache_shape(const TraceInfo& t, const Config& c, const std::string& cache, uint32_t address_bits) {
  struct Keys {
    const char* name;
    P size, ways, line;
  };
  const Keys keys[] = {{"nodes", P::cache_nodes_size_kib, P::cache_nodes_ways, P::cache_nodes_line_bytes},
                       {"triangles", P::cache_triangles_size_kib, P::cache_triangles_ways, P::cache_triangles_line_bytes},
                       {"hash", P::cache_hash_size_kib, P::cache_hash_ways, P::cache_hash_line_bytes},
                       {"stack", P::cache_stack_size_kib, P::cache_stack_ways, P::cache_stack_line_bytes}};
  const Keys* k = nullptr;
  for (const Keys& x : keys)
    if (cache == x.name) k = &x;
  TS_ASSERT(k, "cache_shape: no cache named " + cache);
  CacheShape s;
  // A cache the method never reads, or whose tables go through the node cache, is not built.
  bool used = true;
  if (cache == "triangles") used = c.choice(P::cache_triangles_share) == "own";
  if (cache == "hash")
    used = t.method == Method::Hash && c.choice(P::hash_placement) == "memory" && c.choice(P::cache_hash_share) == "own";
  if (cache == "stack") used = t.method == Method::Stack && c.choice(P::cache_stack_share) == "own";
  const uint64_t bytes = c[k->size] * 1024;
  if (!used || bytes == 0) return s;
  s.line_bytes = c[k->line];
  s.ways = c[k->ways];
  s.lines = bytes / s.line_bytes;
  const uint64_t sets = s.lines / s.ways;
  const uint64_t index = ceil_log2(sets), offset = ceil_log2(s.line_bytes);
  const uint64_t tag = address_bits > index + offset ? address_bits - index - offset : 0;
  const uint64_t lru = ceil_log2(s.ways);
  const bool dirty = cache == "stack";  // the only cache the unit writes (write-back spills)
  s.tag_bits_per_line = tag + 1 + (dirty ? 1 : 0) + lru;
  s.tag_what = fmt::format("tag {} (address {} - index {} - offset {}) + valid 1{} + LRU rank {}", tag, address_bits,
                           index, offset, dirty ? " + dirty 1" : "", lru);
  return s;
}

Storage unit_storage(const TraceInfo& t, const RegisterWidths& w, const Config& c) {
  Storage st;
  const uint64_t slots = c[P::unit_ray_slots];
  uint64_t entry = 0;
  std::string parts;
  for (const auto& [name, bits] : slot_entry_bits(t, w, c)) {
    entry += bits;
    parts += fmt::format("{}{} {}", parts.empty() ? "" : " + ", name, bits);
  }
  st.items.push_back({"slot_table", "one ray's registers: " + parts, slots, entry});
  if (const uint64_t onchip = stack_onchip_bits(t, w, c))
    st.items.push_back({"stack_onchip", fmt::format("one stack entry (a node reference); {} per slot",
                                                    c[P::stack_onchip_entries]),
                        slots * c[P::stack_onchip_entries], w.address});

  const uint32_t abits = address_bits_of(t, c);
  for (const char* name : {"nodes", "triangles", "hash", "stack"}) {
    const CacheShape s = cache_shape(t, c, name, abits);
    if (!s.lines) continue;
    const std::string shares = std::string(name) == "nodes" ? [&c] {
      std::string o;
      if (c.choice(P::cache_triangles_share) == "nodes") o += ", triangles";
      if (c.choice(P::cache_hash_share) == "nodes") o += ", hash tables";
      if (c.choice(P::cache_stack_share) == "nodes") o += ", stack spills";
      return o.empty() ? std::string() : " (also" + o + ")";
    }() : std::string();
    st.items.push_back({fmt::format("cache.{}.data", name),
                        fmt::format("one {}-byte line, {} ways{}", s.line_bytes, s.ways, shares), s.lines,
                        s.line_bytes * 8});
    st.items.push_back({fmt::format("cache.{}.tags", name), s.tag_what, s.lines, s.tag_bits_per_line});
  }
  if (t.method == Method::Hash && c.choice(P::hash_placement) == "sram") {
    const uint64_t db = t.d_entry_bits ? t.d_entry_bits : 32, tb = t.t_entry_bits ? t.t_entry_bits : 32;
    st.items.push_back({"hash_sram.d", "one D entry (displacement), hash.placement sram", t.d_size, db});
    st.items.push_back({"hash_sram.t", "one T entry (node reference), hash.placement sram", t.t_size, tb});
  }
  // Queues: each entry names a slot (the ray's state stays in the slot table).
  const uint64_t slot_bits = std::max<uint64_t>(1, ceil_log2(slots));
  const uint64_t tri_bits = std::max<uint64_t>(1, ceil_log2(std::max<uint32_t>(t.triangles, 2)));
  struct Q {
    const char* name;
    P entries;
    uint64_t bits;
    const char* what;
    bool used;
  };
  const Q queues[] = {
      {"queue.dispatcher_return", P::dispatcher_return_entries, slot_bits, "a slot number", true},
      {"queue.fetch", P::fetch_queue_entries, slot_bits, "a slot number", true},
      {"queue.box", P::box_queue_entries, slot_bits, "a slot number", true},
      {"queue.leaf", P::leaf_queue_entries, slot_bits, "a slot number", true},
      {"queue.tri_fetch", P::tri_fetch_queue_entries, slot_bits + tri_bits, "a slot number and a triangle index", true},
      {"queue.tri", P::tri_queue_entries, slot_bits, "a slot number", true},
      {"queue.backtrack", P::backtrack_queue_entries, slot_bits, "a slot number", true},
      {"queue.hash", P::hash_queue_entries, slot_bits, "a slot number", t.method == Method::Hash},
  };
  for (const Q& q : queues)
    if (q.used) st.items.push_back({q.name, q.what, c[q.entries], q.bits});
  return st;
}

}  // namespace ts::rtl
