#pragma once
// The unit model's validation hook (STYLE.md item 11): while the cycle model
// replays a ray, this keeps the slot's own registers (key, trail,
// postponed-node register, uncle-link key, stack) updated from the events
// exactly as the traversal core (core/traverse.h) updates them, and checks
// every step the trace claims: a Backtrack's distance is ctz(trail) and its
// key (key >> n) ^ 1, its source is the one the unit's priority order gives
// (postponed register, uncle link, grand-uncle link, then the method's own
// way), a Descend's child is the next node fetched, walks start and chain
// where they must, and the result agrees with the RayRecord. The first
// difference throws a UserError naming the ray, the slot, the event and what
// differed.
//
// It also splits the event stream into the unit's operations (OpKind), so the
// timing model never interprets events itself.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rtl_model/unit/slot.h"
#include "rtl_model/unit/trace_info.h"
#include "traces/event.h"

namespace ts::rtl {

/// What the check counted while interpreting (plain counters: it runs once
/// per operation, in the hot loop).
struct CheckCounts {
  uint64_t rays = 0, rays_hit = 0, rays_bad_status = 0;
  uint64_t node_fetches = 0, leaves = 0, tri_tests = 0, tri_hits = 0, descends = 0;
  std::array<uint64_t, 4> backtracks{};            ///< by distance: 0, 1, 2, 3 and more
  std::array<uint64_t, kSourceCount> by_source{};  ///< by Source
  uint64_t hash_lookups = 0, restart_nodes = 0, parent_steps = 0;
  uint64_t tmask_culls = 0, tmask_culled_levels = 0;
  uint64_t stack_pushes = 0, stack_pops = 0, stack_spill_writes = 0, stack_spill_reads = 0;
  uint32_t max_stack = 0;
  uint64_t stack_sum = 0;  ///< sum over rays of the deepest stack each used
  uint64_t nodes_visited() const { return node_fetches + leaves; }
};

class FunctionalCheck {
 public:
  /// `tri_prim` maps a triangle index to its source primitive for the result
  /// check (empty: only hit or miss is compared). `onchip_entries` is the
  /// stack's on-chip depth (deeper pushes are marked for a spill write).
  FunctionalCheck(const TraceInfo& t, const RegisterWidths& w, uint32_t slots, uint32_t onchip_entries,
                  std::span<const uint32_t> tri_prim);

  /// Starts the ray held in `s` (its ray, record fields and event count are
  /// set): resets the registers and returns its first operation.
  OpKind begin(SlotId id, Slot& s, const Event* ev);

  /// The slot's current operation has finished in the timing model: applies
  /// the events up to and including the next operation's and returns it
  /// (Done when the ray ends, after the result check).
  OpKind next(SlotId id, Slot& s, const Event* ev);

  const CheckCounts& counts() const { return c_; }

 private:
  OpKind visit(SlotId id, Slot& s, const Event* ev, NodeRef expect, const char* why);
  OpKind backtrack_or_end(SlotId id, Slot& s, const Event* ev);
  OpKind finish(SlotId id, Slot& s, const Event* ev);
  [[noreturn, gnu::cold, gnu::noinline]] void fail(const Slot& s, SlotId id, const Event* ev, uint32_t at,
                                                   const std::string& what) const;
  [[noreturn, gnu::cold, gnu::noinline]] void fail_expected(const Slot& s, SlotId id, const Event* ev, EventKind k,
                                                            const char* context) const;
  /// The slot's next event, which must be of kind k (else fail_expected).
  const Event& expect_event(const Slot& s, SlotId id, const Event* ev, EventKind k, const char* context) const {
    if (s.ev >= s.ev_count || ev[s.ev].kind != static_cast<uint8_t>(k)) fail_expected(s, id, ev, k, context);
    return ev[s.ev];
  }

  TraceInfo t_;
  RegisterWidths w_;
  uint32_t onchip_;
  std::span<const uint32_t> tri_prim_;
  bool use_post_, use_uncle_, use_gu_, use_tmask_;
  NodeRef root_ = kNoRef;             ///< learnt from the first ray that fetches key 1
  std::vector<uint64_t> key_stack_;   ///< stack method: the key of each stack entry, per slot
  std::vector<uint16_t> level_stack_; ///< stack method: the level of each stack entry, per slot
  CheckCounts c_;
};

/// Name of an event kind ("Backtrack").
const char* event_kind_name(uint8_t kind);
/// An event in words, for messages.
std::string event_text(const Event& e);

}  // namespace ts::rtl
