#include "golden/stats.h"

#include <fmt/format.h>

#include <bit>
#include <sstream>

#include "core/error.h"

namespace ts {

void TraversalCounts::add(const TraversalCounts& o) {
  rays += o.rays;
  node_fetches += o.node_fetches;
  leaves += o.leaves;
  box_tests += o.box_tests;
  tri_tests += o.tri_tests;
  for (int i = 0; i < 4; ++i) backtracks[i] += o.backtracks[i];
  for (int i = 0; i < kSourceCount; ++i) by_source[i] += o.by_source[i];
  restart_nodes += o.restart_nodes;
  parent_steps += o.parent_steps;
  tmask_culled += o.tmask_culled;
  max_stack = std::max(max_stack, o.max_stack);
  stack_sum += o.stack_sum;
}

nlohmann::json TraversalCounts::to_json() const {
  using nlohmann::json;
  json j;
  j["rays"] = rays;
  j["nodes_visited"] = nodes_visited();
  j["node_fetches"] = node_fetches;
  j["leaves"] = leaves;
  j["box_tests"] = box_tests;
  j["triangle_tests"] = tri_tests;
  j["backtracks"] = {{"0", backtracks[0]}, {"1", backtracks[1]}, {"2", backtracks[2]}, {"3+", backtracks[3]}};
  j["backtrack_sources"] = json::object();
  for (int i = 0; i < kSourceCount; ++i) j["backtrack_sources"][source_name(static_cast<Source>(i))] = by_source[i];
  j["lookups"] = {{"hash", by_source[int(Source::Hash)]},
                  {"postponed", by_source[int(Source::Postponed)]},
                  {"uncle", by_source[int(Source::Uncle)]},
                  {"grand_uncle", by_source[int(Source::GrandUncle)]},
                  {"restart_nodes", restart_nodes},
                  {"parent_steps", parent_steps}};
  j["tmask_culled_levels"] = tmask_culled;
  j["stack"] = {{"max_entries", max_stack}, {"mean_max_entries", rays ? double(stack_sum) / double(rays) : 0.0}};
  return j;
}

uint32_t StateBits::total() const {
  uint32_t t = 0;
  for (const auto& r : regs) t += r.second;
  return t;
}

nlohmann::json StateBits::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& r : regs) j[r.first] = r.second;
  j["total"] = total();
  return j;
}

uint32_t address_bits(std::size_t inner, std::size_t leaves) {
  const std::size_t m = std::max<std::size_t>(std::max(inner, leaves), 2);
  return static_cast<uint32_t>(std::bit_width(m - 1)) + 1;
}

StateBits state_bits(Method m, uint32_t blocks, uint32_t depth, uint32_t addr, uint32_t stack_used) {
  StateBits s;
  const uint32_t level_bits = static_cast<uint32_t>(std::bit_width(depth + 1u));
  s.regs.push_back({"node", addr});
  switch (m) {
    case Method::Stack:
      s.regs.push_back({"stack", stack_used * addr});
      s.regs.push_back({"stack_pointer", static_cast<uint32_t>(std::bit_width(kStackEntries))});
      break;
    case Method::Restart:
      s.regs.push_back({"trail", depth});
      s.regs.push_back({"key", depth + 1});
      break;
    case Method::Parent:
      s.regs.push_back({"trail", depth});
      break;
    case Method::Hash:
      s.regs.push_back({"trail", depth});
      s.regs.push_back({"key", depth + 1});
      if (blocks & kBlockPostponed) s.regs.push_back({"postponed", addr + level_bits + 1});
      if (blocks & (kBlockUncle | kBlockGrandUncle)) {
        const uint32_t links = ((blocks & kBlockUncle) ? addr : 0) + ((blocks & kBlockGrandUncle) ? addr : 0);
        s.regs.push_back({"uncle_links", links + level_bits});
      }
      if (blocks & kBlockTMask) s.regs.push_back({"tmask", depth});
      break;
  }
  return s;
}

const char* method_name(Method m) {
  switch (m) {
    case Method::Stack: return "stack";
    case Method::Restart: return "restart";
    case Method::Parent: return "parent";
    case Method::Hash: return "hash";
  }
  return "?";
}

Method parse_method(const std::string& s) {
  if (s == "stack") return Method::Stack;
  if (s == "restart") return Method::Restart;
  if (s == "parent") return Method::Parent;
  if (s == "hash") return Method::Hash;
  throw UserError(fmt::format("unknown method '{}': use stack, restart, parent or hash", s));
}

const char* source_name(Source s) {
  switch (s) {
    case Source::Postponed: return "postponed";
    case Source::Uncle: return "uncle";
    case Source::GrandUncle: return "grand_uncle";
    case Source::Hash: return "hash";
    case Source::Restart: return "restart";
    case Source::Parent: return "parent";
    case Source::Stack: return "stack";
  }
  return "?";
}

static const char* kBlockNames[] = {"uncle", "grand_uncle", "postponed", "tmask", "resume"};

std::string blocks_name(uint32_t b) {
  std::string out;
  for (int i = 0; i < 5; ++i)
    if (b & (1u << i)) {
      if (!out.empty()) out += ",";
      out += kBlockNames[i];
    }
  return out.empty() ? "none" : out;
}

uint32_t parse_blocks(const std::string& s) {
  if (s.empty() || s == "none") return 0;
  if (s == "all") return kAllBlocks;
  uint32_t b = 0;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    bool found = false;
    for (int i = 0; i < 5; ++i)
      if (item == kBlockNames[i]) {
        b |= 1u << i;
        found = true;
      }
    if (!found)
      throw UserError(fmt::format("unknown building block '{}': use uncle, grand_uncle, postponed, tmask, resume, all or none", item));
  }
  return b;
}

std::string method_refusal(Method m, uint32_t depth, bool have_hash) {
  switch (m) {
    case Method::Stack:
      if (depth > kStackEntries)
        return fmt::format("tree depth {} may need {} stack entries; the stack has {}", depth, depth, kStackEntries);
      return {};
    case Method::Parent:
      if (depth > kTrailBits) return fmt::format("tree depth {} needs a {}-bit trail; the unit has {}", depth, depth, kTrailBits);
      return {};
    case Method::Restart:
    case Method::Hash:
      if (depth > kTrailBits) return fmt::format("tree depth {} needs a {}-bit trail; the unit has {}", depth, depth, kTrailBits);
      if (depth + 1 > kKeyBits) return fmt::format("tree depth {} needs a {}-bit key; the unit has {}", depth, depth + 1, kKeyBits);
      if (m == Method::Hash && !have_hash) return "no hash map could be built for this tree";
      return {};
  }
  return "unknown method";
}

}  // namespace ts
