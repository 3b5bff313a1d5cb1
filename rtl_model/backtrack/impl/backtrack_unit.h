#pragma once
// The backtrack unit (see i_backtrack.h). Per cycle: walk reads that came
// back advance their walk; the oldest finished computation is routed by its
// source (done at once, to the hash pipeline, or to a walk); the oldest walk
// offers its next read to the node (or stack) cache; one done ray goes back
// to the dispatcher and one lookup to the hash pipeline; a new backtrack
// enters the compute pipeline.
#include <string>

#include "rtl_model/backtrack/i_backtrack.h"
#include "rtl_model/common/pipeline.h"

namespace ts::rtl {

class BacktrackUnit final : public IBacktrack {
 public:
  BacktrackUnit(UnitContext& ctx, Queue<SlotId>* returns, Queue<SlotId>* hash_in);
  const char* name() const override { return "backtrack"; }
  void operate(uint64_t cycle) override;
  uint64_t next_event_cycle() const override;
  /// operate(cycle), then next_event_cycle(): one direct call for the clock
  /// loop, with both inlined.
  uint64_t step(uint64_t cycle);
  std::string stuck_reason() const override;
  void finish(uint64_t end) override { act_.finish(end); }
  void report(StatSet& stats) const override;
  Queue<SlotId>& input() override { return in_; }

 private:
  /// The unit's state in cycle t after it acted (t = the cycle operated, or
  /// the next one, as it stands): for the interval accounting.
  friend class Activity;  // close_step reads the state below
  bool occupied(uint64_t t) const;
  Stall stall(uint64_t t) const;
  MemRequest walk_read(SlotId id) const;
  Table walk_table(const Slot& s) const;

  UnitContext& ctx_;
  Queue<SlotId> in_;
  Queue<SlotId>* ret_;
  Queue<SlotId>* hash_;
  Pipeline<SlotId> pipe_;
  Fifo<SlotId> walk_wait_, to_ret_, to_hash_;
  TimingWheel<SlotId> walk_flight_;
  uint64_t now_ = 0, retry_at_ = 0;
  Stall refused_ = Stall::None;
  Activity act_;
  uint64_t walk_reads_ = 0;
};

}  // namespace ts::rtl
