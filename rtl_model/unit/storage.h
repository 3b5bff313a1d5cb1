#pragma once
// What the configured unit holds on chip, structure by structure, in bits,
// and how many ray slots it gets: unit.ray_slots, or what fits in
// unit.state_budget_bits given this method's bits per ray on this scene.
//
// Counted: the slot table (slots x (unit.ray_data_bits + the method's
// registers sized from the trace)), the stack's on-chip entries, every cache
// the method uses (data and tags apart; tags are address bits above index
// and offset, a valid bit, a dirty bit for the write-back stack cache, and
// log2(ways) bits of LRU rank), the hash tables when placed on chip, and the
// queues between the units (each entry a slot number, the triangle queue's
// also a triangle index; the ray's state stays in the slot table). Not
// counted: pipeline registers inside the units, miss-status entries of the
// fetch stages and the memory system, and arithmetic.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtl_model/config/config.h"
#include "rtl_model/unit/address_map.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

struct StorageItem {
  std::string name;  ///< "slot_table", "cache.nodes.data", ...
  std::string what;  ///< what one entry holds
  uint64_t entries = 0, bits_per_entry = 0;
  uint64_t bits() const { return entries * bits_per_entry; }
};

struct Storage {
  std::vector<StorageItem> items;
  uint64_t total_bits() const;
  /// The item of that name, or null.
  const StorageItem* find(const std::string& name) const;
  /// {"total_bits", "total_kib", "structures": {name: {bits, entries, bits_per_entry, what}}}
  nlohmann::json to_json() const;
};

/// The bits one slot holds for a ray of this method, by part
/// ({"ray_data", 390}, {"trail", 18}, ...), as the slot table is built.
/// With unit.state_bits_from "registers": the kernel's registers as a GPU
/// allocates them. Throws UserError when that method's register count is 0.
std::vector<std::pair<std::string, uint64_t>> slot_entry_bits(const TraceInfo& t, const RegisterWidths& w,
                                                              const Config& c);

/// How many slots the unit has, and why.
struct SlotChoice {
  uint32_t count = 0;
  uint64_t bits_per_ray = 0;   ///< slot entry + the stack's on-chip entries (per ray)
  uint64_t budget_bits = 0;    ///< unit.state_budget_bits (0: none)
  uint64_t outside_bits = 0;   ///< taken from the budget before slots are counted (the stack cache)
  std::string why;
  nlohmann::json to_json() const;
};

/// unit.ray_slots when unit.state_budget_bits is 0; else what fits (see
/// params.def). Throws UserError naming the bits one ray (or one group)
/// needs when the budget holds none.
SlotChoice choose_slots(const TraceInfo& t, const RegisterWidths& w, const Config& c);

/// The configuration with unit.ray_slots set to the chosen count: what the
/// models run with (choose_slots on it gives the same count again).
Config with_slots(const Config& c, const SlotChoice& s);

/// The storage of the unit `c` describes (unit.ray_slots already chosen).
Storage unit_storage(const TraceInfo& t, const RegisterWidths& w, const Config& c);

/// Bits of a cache's tag array per line, and whether the method uses it, for
/// `cache` one of nodes, triangles, hash, stack (0 lines when unused).
struct CacheShape {
  uint64_t lines = 0, line_bytes = 0, ways = 0, tag_bits_per_line = 0;
  std::string tag_what;
};
CacheShape cache_shape(const TraceInfo& t, const Config& c, const std::string& cache, uint32_t address_bits);

}  // namespace ts::rtl
