#pragma once
// The node fetch stage (see i_node_fetch.h). Per cycle: replies that arrived
// move to a done list; the oldest done inner node goes to the box-test unit
// and the oldest done leaf to the leaf sequencer (one each a cycle); then the
// head of the input queue is offered to the node cache.
#include <string>

#include "rtl_model/fetch/i_node_fetch.h"

namespace ts::rtl {

class NodeFetch final : public INodeFetch {
 public:
  NodeFetch(UnitContext& ctx, Queue<SlotId>* box_in, Queue<SlotId>* leaf_in);
  const char* name() const override { return "node_fetch"; }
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
  UnitContext& ctx_;
  Queue<SlotId> in_;
  Queue<SlotId>* box_;
  Queue<SlotId>* leaf_;
  TimingWheel<SlotId> flight_;
  Fifo<SlotId> done_inner_, done_leaf_;
  uint32_t outstanding_ = 0, max_outstanding_;
  uint64_t now_ = 0, retry_at_ = 0;
  Stall refused_ = Stall::None;  ///< why the last offer was refused (until retry_at_)
  Activity act_;
  uint64_t inner_reads_ = 0, leaf_reads_ = 0;
};

}  // namespace ts::rtl
