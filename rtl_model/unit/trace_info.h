#pragma once
// What the unit model takes from a trace header: the method and building
// blocks traced, the array sizes (for addresses and range checks), and the
// register widths the unit needs, sized from the tree or taken from the
// configuration and refused when too narrow.
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "rtl_model/config/config.h"
#include "core/methods.h"
#include "traces/trace.h"

namespace ts::rtl {

struct TraceInfo {
  Method method = Method::Hash;
  uint32_t blocks = 0;   ///< Block bits (hash method only; 0 otherwise)
  bool any_hit = false;  ///< shadow rays: the first hit ends the ray
  bool resume = false;   ///< secondary rays start in the primary hit's leaf
  uint32_t depth = 0;
  uint32_t inner_nodes = 0, leaves = 0, triangles = 0;
  uint32_t d_size = 0, t_size = 0;             ///< hash tables, entries
  uint32_t d_entry_bits = 0, t_entry_bits = 0;  ///< hash tables, bits per entry (0: unknown)
};

/// Reads the header's method, blocks and ray type. UserError for a method or
/// ray type this model does not know.
TraceInfo trace_info(const TraceHeader& h);

/// The widths of the ray registers the unit is built with, and why.
struct RegisterWidths {
  uint32_t trail = 0, key = 0, address = 0;
  std::string trail_why, key_why, address_why;
  nlohmann::json to_json() const;
};

/// Sizes each width that the configuration leaves at 0 from the trace, and
/// checks the others: a width narrower than the tree needs is refused
/// ("tree depth 70 needs a 70-bit trail; the configured unit has 64").
RegisterWidths size_registers(const TraceInfo& t, const Config& c);

/// Refuses hash.placement "sram" when D and T do not fit in hash.sram_kib,
/// with both sizes in the message. Returns the on-chip bytes the tables need.
uint64_t check_hash_sram(const TraceInfo& t, const Config& c);

}  // namespace ts::rtl
