#pragma once
// What every unit of the model shares: the configuration, the trace's shape,
// the address map, the slot table (each ray's registers and events), the
// memory system, and the progress counter the watchdog reads.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "rtl_model/config/config.h"
#include "rtl_model/memory/i_memory.h"
#include "rtl_model/unit/address_map.h"
#include "rtl_model/unit/slot.h"
#include "rtl_model/unit/trace_info.h"
#include "traces/event.h"

namespace ts::rtl {

class MemorySystem;

/// When a ray was loaded into its slot and when it retired (for sampling,
/// where throughput is read off dispatch times, and for heat maps).
struct RayTiming {
  uint64_t dispatch = 0;
  uint64_t retire = 0;
};

struct UnitContext {
  const Config* cfg = nullptr;
  const TraceInfo* trace = nullptr;
  const AddressMap* amap = nullptr;
  std::vector<Slot> slots;                 ///< the slot table, unit.ray_slots entries
  /// Per slot: the copy of its ray's events when the source copies them
  /// (Slot::events points there, or into the source's storage), and what
  /// keeps the source's storage alive.
  std::vector<std::vector<Event>> events;
  std::vector<std::shared_ptr<const void>> keep;
  IMemory* memory = nullptr;
  MemorySystem* mem = nullptr;  ///< the same memory system by its type (set by the Unit)
  /// When set, the dispatcher notes each ray's timing, indexed by its place
  /// in the source.
  std::vector<RayTiming>* timings = nullptr;
  /// Bumped by every unit that moves work; the watchdog fires when it stops.
  uint64_t progress = 0;

  /// "ray 12 (slot 3)", for stuck reports.
  std::string who(SlotId id) const { return fmt::format("ray {} (slot {})", slots[id].ray, id); }
  /// Moves slot `id` into unit `w` at cycle `now` (for stuck reports).
  void enter(SlotId id, Where w, uint64_t now) {
    slots[id].where = w;
    slots[id].since = now;
  }
};

/// A triangle to fetch and test: the slot and the triangle's index.
struct TriOp {
  SlotId slot = 0;
  uint32_t tri = 0;
};

}  // namespace ts::rtl
