#pragma once
// Where the unit's tables lie in memory. The trace gives indices; the model
// turns them into byte addresses with the array sizes of the trace header, so
// caches see the same line sharing a GPU would: nodes, leaf records,
// triangles, parent links, D, T and the stack spill area, each region
// starting on a 4 KiB page after the one before.
#include <cstdint>

#include <nlohmann/json.hpp>

#include "core/layout.h"
#include "rtl_model/config/config.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

struct AddressMap {
  uint64_t node_base = 0, leaf_base = 0, tri_base = 0, parent_base = 0;
  uint64_t hash_d_base = 0, hash_t_base = 0, stack_base = 0, end = 0;
  uint32_t inner_nodes = 0;
  uint32_t d_entry_bytes = 4, stack_entry_bytes = 4;

  static AddressMap make(const TraceInfo& t, const Config& c);

  uint64_t node(NodeRef r) const { return node_base + uint64_t(static_cast<uint32_t>(r)) * kNodeBytes; }
  uint64_t leaf(NodeRef r) const { return leaf_base + uint64_t(leaf_index(r)) * kLeafBytes; }
  uint64_t tri(uint32_t i) const { return tri_base + uint64_t(i) * kTriBytes; }
  /// The parent link of an inner node or a leaf (node_parent, then leaf_parent).
  uint64_t parent_link(NodeRef from) const {
    const uint64_t i = is_leaf(from) ? uint64_t(inner_nodes) + leaf_index(from) : uint64_t(static_cast<uint32_t>(from));
    return parent_base + i * 4;
  }
  uint64_t hash_d(uint32_t i) const { return hash_d_base + uint64_t(i) * d_entry_bytes; }
  uint64_t hash_t(uint32_t i) const { return hash_t_base + uint64_t(i) * 4; }
  /// Entry `index` of slot `slot`'s stack (each slot owns kStackEntries entries).
  uint64_t stack_entry(uint32_t slot, uint32_t index) const {
    return stack_base + (uint64_t(slot) * kStackEntries + index) * stack_entry_bytes;
  }
  nlohmann::json to_json() const;
};

}  // namespace ts::rtl
