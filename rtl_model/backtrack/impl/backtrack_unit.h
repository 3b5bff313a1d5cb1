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
  std::string stuck_reason() const override;
  void finish(uint64_t end) override { act_.finish(end); }
  void report(StatSet& stats) const override;
  Queue<SlotId>& input() override { return in_; }

 private:
  MemRequest walk_read(SlotId id) const;

  UnitContext& ctx_;
  Queue<SlotId> in_;
  Queue<SlotId>* ret_;
  Queue<SlotId>* hash_;
  Pipeline<SlotId> pipe_;
  Fifo<SlotId> walk_wait_, to_ret_, to_hash_;
  TimedHeap<SlotId> walk_flight_;
  uint64_t now_ = 0, retry_at_ = 0;
  /// It moved work in its last cycle, so its state (busy, stalled) may be
  /// different from the next cycle on: that cycle is an event for it.
  bool acted_ = false;
  Stall refused_ = Stall::None;
  Activity act_;
  uint64_t walk_reads_ = 0;
};

}  // namespace ts::rtl
