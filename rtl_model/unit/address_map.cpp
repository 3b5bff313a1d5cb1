#include "rtl_model/unit/address_map.h"

#include <fmt/format.h>

namespace ts::rtl {

namespace {
uint64_t page_up(uint64_t x) { return (x + 4095) & ~uint64_t(4095); }
}  // namespace

AddressMap AddressMap::make(const TraceInfo& t, const Config& c) {
  AddressMap m;
  m.inner_nodes = t.inner_nodes;
  m.d_entry_bytes = static_cast<uint32_t>(c[P::hash_d_entry_bytes]);
  m.stack_entry_bytes = static_cast<uint32_t>(c[P::stack_entry_bytes]);
  const uint64_t slots = c[P::unit_ray_slots];
  m.node_base = 0;
  m.leaf_base = page_up(m.node_base + uint64_t(t.inner_nodes) * kNodeBytes);
  m.tri_base = page_up(m.leaf_base + uint64_t(t.leaves) * kLeafBytes);
  m.parent_base = page_up(m.tri_base + uint64_t(t.triangles) * kTriBytes);
  m.hash_d_base = page_up(m.parent_base + (uint64_t(t.inner_nodes) + t.leaves) * 4);
  m.hash_t_base = page_up(m.hash_d_base + uint64_t(t.d_size) * m.d_entry_bytes);
  m.stack_base = page_up(m.hash_t_base + uint64_t(t.t_size) * 4);
  m.end = page_up(m.stack_base + slots * kStackEntries * m.stack_entry_bytes);
  return m;
}

nlohmann::json AddressMap::to_json() const {
  auto hex = [](uint64_t a) { return fmt::format("{:#x}", a); };
  return {{"nodes", hex(node_base)},   {"leaves", hex(leaf_base)},   {"triangles", hex(tri_base)},
          {"parents", hex(parent_base)}, {"hash_d", hex(hash_d_base)}, {"hash_t", hex(hash_t_base)},
          {"stack", hex(stack_base)},  {"end", hex(end)}};
}

}  // namespace ts::rtl
