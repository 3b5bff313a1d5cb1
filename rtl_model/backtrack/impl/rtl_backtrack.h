#pragma once
// The backtrack unit as RTL (backtrack.impl = rtl): rtl_model/rtl/bt_unit.sv,
// Verilated, clocked once per cycle in place of BacktrackUnit, with the same
// input queue, outputs, memory system, statistics and accounting.
//
// The RTL computes from its own registers: before a ray's backtrack enters,
// the ray's events since its last backtrack are applied to the RTL's
// register file through its command port (a ray starts, a node is fetched
// with its uncle links, a descent with the other child's reference, a
// t-interval cull), with the node data taken from the scene's arrays (the
// trace holds no node contents). What the RTL then computes (distance, key,
// trail, source, the target's reference, where a spilled entry lies) is
// compared with what the trace says, which the functional check has already
// checked; the first difference is a UserError naming the ray, the cycle and
// both values. Spilled stack entries are kept, as written, in a shadow of the
// stack's memory and read back at the address the RTL asks for.
//
// Models the hash and stack methods (restart and parent walks are not in the
// RTL): the Unit refuses the others with backtrack.impl = rtl.
#include <memory>
#include <string>
#include <vector>

#include "core/traverse.h"
#include "rtl_model/backtrack/i_backtrack.h"

class Vbt_unit;
class VerilatedContext;

namespace ts::rtl {

class RtlBacktrack final : public IBacktrack {
 public:
  /// Slots, replies per cycle and widths the Verilated unit is built with
  /// (rtl_model/CMakeLists.txt passes the same numbers to Verilator).
  static constexpr uint32_t kSlots = 256, kLanes = 16, kMaxOnchip = 64, kLatency = 1;

  /// `hash_keys`: the payload of `hash_in`, the key of each slot's lookup
  /// (RtlHashLookup::input_keys).
  RtlBacktrack(UnitContext& ctx, const SceneView& scene, Queue<SlotId>* returns, Queue<SlotId>* hash_in,
               std::vector<uint64_t>* hash_keys);
  ~RtlBacktrack() override;
  const char* name() const override { return "backtrack"; }
  void operate(uint64_t cycle) override;
  /// Only for the watchdog's report: the unit is clocked in every cycle.
  uint64_t next_event_cycle() const override;
  std::string stuck_reason() const override;
  void finish(uint64_t end) override { act_.finish(end); }
  void report(StatSet& stats) const override;
  Queue<SlotId>& input() override { return in_; }

 private:
  friend class Activity;
  bool occupied(uint64_t t) const;
  Stall stall(uint64_t t) const;
  void edge();
  void command(uint8_t op, SlotId slot, uint64_t a, uint64_t b, uint32_t r0, uint32_t r1);
  /// Applies the slot's events since its last backtrack to the RTL's registers.
  void sync(SlotId id);
  [[noreturn]] void differ(SlotId id, const std::string& what) const;

  UnitContext& ctx_;
  SceneView scene_;
  Queue<SlotId> in_;
  Queue<SlotId>* ret_;
  Queue<SlotId>* hash_;
  std::unique_ptr<VerilatedContext> vctx_;
  std::unique_ptr<Vbt_unit> m_;
  bool stack_;
  uint32_t onchip_;
  /// Per slot: the ray its RTL registers hold, the next event to apply, the
  /// inner node last fetched (for the other child of a descent).
  struct Track {
    uint64_t ray = ~0ull, dispatch = ~0ull;
    uint32_t cursor = 0;
    NodeRef node = kNoRef;
  };
  std::vector<Track> track_;
  std::vector<uint32_t> spilled_;   ///< the stack's spill area: kStackEntries entries per slot
  std::vector<uint32_t> reply_;     ///< per slot: the data of its walk read in flight
  std::vector<uint64_t>* hash_keys_;
  TimingWheel<SlotId> flight_;
  uint64_t now_ = 0, retry_at_ = 0;
  Stall refused_ = Stall::None;
  Activity act_;
  uint64_t issued_ = 0, walk_reads_ = 0;
};

}  // namespace ts::rtl
