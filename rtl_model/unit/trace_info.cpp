#include "rtl_model/unit/trace_info.h"

#include <fmt/format.h>

#include "core/error.h"
#include "golden/stats.h"

namespace ts::rtl {

TraceInfo trace_info(const TraceHeader& h) {
  TraceInfo t;
  t.method = parse_method(h.method);
  t.blocks = t.method == Method::Hash ? h.blocks : 0u;
  if (h.ray_type == "shadow")
    t.any_hit = true;
  else if (h.ray_type != "primary" && h.ray_type != "diffuse")
    throw UserError(fmt::format("trace ray type '{}' is not one of primary, shadow, diffuse", h.ray_type));
  // Block resume only moves secondary rays (the capture gives primary rays no resume point).
  t.resume = (t.blocks & kBlockResume) != 0 && h.ray_type != "primary";
  t.depth = h.depth;
  t.inner_nodes = h.inner_nodes;
  t.leaves = h.leaves;
  t.triangles = h.triangles;
  t.d_size = h.hash_d_size;
  t.t_size = h.hash_t_size;
  t.d_entry_bits = h.hash_d_entry_bits;
  t.t_entry_bits = h.hash_t_entry_bits;
  if (t.method == Method::Hash && (t.d_size == 0 || t.t_size == 0))
    throw UserError("the trace uses the hash method but its header gives no hash table sizes");
  return t;
}

nlohmann::json RegisterWidths::to_json() const {
  return {{"trail", {{"bits", trail}, {"why", trail_why}}},
          {"key", {{"bits", key}, {"why", key_why}}},
          {"address", {{"bits", address}, {"why", address_why}}}};
}

RegisterWidths size_registers(const TraceInfo& t, const Config& c) {
  RegisterWidths w;
  const bool has_trail = t.method != Method::Stack;
  // The stack method tracks keys only for the trace; the unit holds none.
  const bool has_key = t.method == Method::Hash || t.method == Method::Restart;
  const uint32_t need_trail = t.depth, need_key = t.depth + 1;
  const uint32_t need_addr = address_bits(t.inner_nodes, t.leaves);

  const uint32_t cfg_trail = static_cast<uint32_t>(c[P::registers_trail_bits]);
  const uint32_t cfg_key = static_cast<uint32_t>(c[P::registers_key_bits]);
  const uint32_t cfg_addr = static_cast<uint32_t>(c[P::registers_address_bits]);

  if (has_trail) {
    if (cfg_trail == 0) {
      if (need_trail > kTrailBits)
        throw UserError(fmt::format("tree depth {} needs a {}-bit trail; the model's registers hold at most {}",
                                    t.depth, need_trail, kTrailBits));
      w.trail = need_trail;
      w.trail_why = fmt::format("sized from the trace: one bit per level below the root, tree depth {}", t.depth);
    } else {
      if (cfg_trail < need_trail)
        throw UserError(fmt::format("tree depth {} needs a {}-bit trail; the configured unit has {} "
                                    "(registers.trail_bits)",
                                    t.depth, need_trail, cfg_trail));
      w.trail = cfg_trail;
      w.trail_why = fmt::format("configured (registers.trail_bits); the tree needs {}", need_trail);
    }
  } else {
    w.trail = 0;
    w.trail_why = "the stack method keeps no trail";
  }
  if (has_key) {
    if (cfg_key == 0) {
      if (need_key > kKeyBits)
        throw UserError(fmt::format("tree depth {} needs a {}-bit key; the model's registers hold at most {}", t.depth,
                                    need_key, kKeyBits));
      w.key = need_key;
      w.key_why = fmt::format("sized from the trace: tree depth {} + 1 (the root key 1 needs a bit)", t.depth);
    } else {
      if (cfg_key < need_key)
        throw UserError(fmt::format("tree depth {} needs a {}-bit key; the configured unit has {} (registers.key_bits)",
                                    t.depth, need_key, cfg_key));
      w.key = cfg_key;
      w.key_why = fmt::format("configured (registers.key_bits); the tree needs {}", need_key);
    }
  } else {
    w.key = 0;
    w.key_why = fmt::format("the {} method keeps no key", method_name(t.method));
  }
  if (cfg_addr == 0) {
    w.address = need_addr;
    w.address_why = fmt::format("sized from the trace: {} inner nodes and {} leaves need {} index bits and a leaf flag",
                                t.inner_nodes, t.leaves, need_addr - 1);
  } else {
    if (cfg_addr < need_addr)
      throw UserError(fmt::format("{} inner nodes and {} leaves need {}-bit node references; the configured unit has {} "
                                  "(registers.address_bits)",
                                  t.inner_nodes, t.leaves, need_addr, cfg_addr));
    w.address = cfg_addr;
    w.address_why = fmt::format("configured (registers.address_bits); the tree needs {}", need_addr);
  }
  return w;
}

uint64_t check_hash_sram(const TraceInfo& t, const Config& c) {
  if (t.method != Method::Hash) return 0;
  // Entry widths from the header; a header without them is taken at 32 bits.
  const uint64_t db = t.d_entry_bits ? t.d_entry_bits : 32, tb = t.t_entry_bits ? t.t_entry_bits : 32;
  const uint64_t bits = uint64_t(t.d_size) * db + uint64_t(t.t_size) * tb;
  const uint64_t bytes = (bits + 7) / 8;
  if (c.choice(P::hash_placement) != "sram") return bytes;
  const uint64_t have = c[P::hash_sram_kib] * 1024;
  if (bytes > have)
    throw UserError(fmt::format(
        "hash.placement \"sram\": the hash tables need {:.1f} KiB on chip (|D| = {} entries x {} bits + |T| = {} "
        "entries x {} bits), but hash.sram_kib is {}",
        double(bytes) / 1024.0, t.d_size, db, t.t_size, tb, c[P::hash_sram_kib]));
  return bytes;
}

}  // namespace ts::rtl
