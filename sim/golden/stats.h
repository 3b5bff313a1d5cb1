#pragma once
// Counting hooks and the per-ray state accounting of the golden model.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/methods.h"
#include "core/traverse.h"

namespace ts {

/// Counts of one ray or of a batch (sums). Counted into locals in the hook and
/// added once per ray (STYLE.md item 8).
struct TraversalCounts {
  uint64_t rays = 0;
  uint64_t node_fetches = 0;   ///< inner nodes loaded for their child boxes
  uint64_t leaves = 0;         ///< leaves entered
  uint64_t box_tests = 0;      ///< child boxes tested (2 per node fetch)
  uint64_t tri_tests = 0;
  std::array<uint64_t, 4> backtracks{};  ///< by distance: 0 sibling, 1 uncle, 2 grand uncle, 3 and more
  std::array<uint64_t, kSourceCount> by_source{};  ///< backtracks by how the target was found
  uint64_t restart_nodes = 0;  ///< nodes fetched by restart descents
  uint64_t parent_steps = 0;   ///< parent links followed
  uint64_t tmask_culled = 0;   ///< postponed levels discarded by tmask
  uint64_t max_stack = 0;      ///< deepest stack used by any ray
  uint64_t stack_sum = 0;      ///< sum over rays of the deepest stack each used

  uint64_t nodes_visited() const { return node_fetches + leaves; }
  void add(const TraversalCounts& o);
  nlohmann::json to_json() const;
};

/// Hooks that count (and optionally record the leaves visited, in order).
struct CountingHooks : NullHooks {
  static constexpr bool kTracksKeys = true;
  TraversalCounts c;
  uint64_t cur_stack = 0, ray_max_stack = 0;
  std::vector<NodeRef>* leaf_order = nullptr;
  TS_HD void node_fetch(NodeRef, uint64_t) { ++c.node_fetches; c.box_tests += 2; }
  TS_HD void leaf(NodeRef r, uint32_t, uint32_t) {
    ++c.leaves;
    if (leaf_order) leaf_order->push_back(r);
  }
  TS_HD void tri_test(uint32_t, bool) { ++c.tri_tests; }
  TS_HD void backtrack(uint32_t d, Source s, NodeRef, uint64_t) {
    ++c.backtracks[d < 3 ? d : 3];
    ++c.by_source[static_cast<int>(s)];
  }
  TS_HD void restart_fetch(NodeRef) { ++c.restart_nodes; }
  TS_HD void parent_step(NodeRef, NodeRef) { ++c.parent_steps; }
  TS_HD void stack_op(bool, uint32_t depth) {
    cur_stack = depth;
    if (depth > ray_max_stack) ray_max_stack = depth;
  }
  TS_HD void tmask_cull(uint64_t bits) {
#if defined(__CUDA_ARCH__)
    c.tmask_culled += static_cast<uint64_t>(__popcll(bits));
#else
    c.tmask_culled += static_cast<uint64_t>(__builtin_popcountll(bits));
#endif
  }
  /// Call after each ray.
  void end_ray() {
    ++c.rays;
    c.max_stack = ray_max_stack > c.max_stack ? ray_max_stack : c.max_stack;
    c.stack_sum += ray_max_stack;
    ray_max_stack = cur_stack = 0;
  }
};

/// Architectural state of one ray in bits, per register, for a method on a
/// tree of `depth` levels with `addr_bits`-bit node references. A trail needs
/// one bit per level below the root; a key one more than the depth.
struct StateBits {
  std::vector<std::pair<std::string, uint32_t>> regs;
  uint32_t total() const;
  nlohmann::json to_json() const;
};
StateBits state_bits(Method m, uint32_t blocks, uint32_t depth, uint32_t addr_bits, uint32_t stack_entries_used);

/// Bits of a node reference for a tree: the larger of the inner node and leaf
/// index widths, plus the leaf flag.
uint32_t address_bits(std::size_t inner_nodes, std::size_t leaves);

const char* method_name(Method m);
Method parse_method(const std::string& s);
const char* source_name(Source s);
/// "uncle,grand_uncle,..." from block bits ("none" for 0) and back.
std::string blocks_name(uint32_t blocks);
uint32_t parse_blocks(const std::string& s);
/// Why `m` cannot run on a tree of `depth` levels, or empty when it can.
std::string method_refusal(Method m, uint32_t depth, bool have_hash);

}  // namespace ts
