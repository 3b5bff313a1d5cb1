#pragma once
// The hash lookup pipeline as RTL (backtrack.impl = rtl):
// rtl_model/rtl/hash_unit.sv, Verilated, clocked once per cycle in place of
// HashLookup, with the same input queue, outputs, memory system (or on-chip
// SRAM timing), statistics and accounting.
//
// The RTL hashes the key the RTL backtrack unit computed, and reads D and T
// through its request ports; the replies carry the entries of the scene's
// own tables at the index the RTL asked for. The RTL takes one reply per
// table a cycle; replies the memory system has ready beyond that wait here,
// in order (the C++ unit takes them all into its wait queue, but issues from
// it one a cycle, so the schedule is the same). The D and T indices it reads
// and the node it finds are compared with the trace; the first difference is
// a UserError naming the ray, the cycle and both values.
#include <memory>
#include <string>
#include <vector>

#include "core/traverse.h"
#include "rtl_model/hash/i_hash_lookup.h"

class Vhash_unit;
class VerilatedContext;

namespace ts::rtl {

class RtlHashLookup final : public IHashLookup {
 public:
  /// Slots and latency the Verilated unit is built with.
  static constexpr uint32_t kSlots = 256, kLatency = 4;

  RtlHashLookup(UnitContext& ctx, const SceneView& scene, Queue<SlotId>* returns);
  ~RtlHashLookup() override;
  const char* name() const override { return "hash_lookup"; }
  void operate(uint64_t cycle) override;
  /// Only for the watchdog's report: the unit is clocked in every cycle.
  uint64_t next_event_cycle() const override;
  std::string stuck_reason() const override;
  void finish(uint64_t end) override { act_.finish(end); }
  void report(StatSet& stats) const override;
  Queue<SlotId>& input() override { return in_; }
  /// The payload of input(): the key of each slot's lookup, written by the
  /// producer when it pushes the slot (the RTL backtrack unit's key).
  std::vector<uint64_t>& input_keys() { return keys_; }

 private:
  friend class Activity;
  bool occupied(uint64_t t) const;
  Stall stall(uint64_t t) const;
  struct ReadStage {
    TimingWheel<SlotId> flight;
    /// Replies back from memory that wait for the unit's one reply a cycle
    /// (in the order they came back).
    Fifo<SlotId> back;
    std::vector<uint32_t> data;  ///< per slot: the entry its read in flight returns
    uint64_t retry_at = 0, reads = 0;
    Stall refused = Stall::None;
  };
  /// Offers the RTL's request for `table` (index, address, slot); true when taken.
  bool offer(ReadStage& st, Table table, SlotId id, uint32_t index, uint64_t addr, uint64_t now);
  [[noreturn]] void differ(SlotId id, const std::string& what) const;

  UnitContext& ctx_;
  SceneView scene_;
  std::vector<uint64_t> keys_;
  Queue<SlotId> in_;
  Queue<SlotId>* ret_;
  std::unique_ptr<VerilatedContext> vctx_;
  std::unique_ptr<Vhash_unit> m_;
  ReadStage d_, t_;
  bool sram_;
  uint64_t sram_latency_;
  uint64_t now_ = 0;
  Activity act_;
  uint64_t issued_ = 0;
};

}  // namespace ts::rtl
