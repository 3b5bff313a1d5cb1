#pragma once
// Functional warming of the unit's caches (the sampled model, after SMARTS):
// the rays before a sample unit are walked event by event and every cache
// line the cycle model's units would read for them is touched in the memory
// system's caches, in ray order, without timing. The unit then starts with
// caches as a long run would have left them, so its detailed warm-up only
// needs to fill the slot table and the queues.
#include <span>

#include "rtl_model/config/config.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "traces/event.h"
#include "rtl_model/unit/address_map.h"

namespace ts::rtl {

/// Touches the lines one ray's events read: nodes, leaf records,
/// triangles, parent links (parent method), D and T (unless the hash tables
/// are on chip: `sram`), as node fetch, tri fetch, backtrack and hash units
/// request them. Stack spills are left out: their addresses belong to the
/// slot a ray runs in, which only the detailed run knows.
void warm_ray(MemorySystem& memory, const AddressMap& am, bool sram, std::span<const Event> events);

}  // namespace ts::rtl
