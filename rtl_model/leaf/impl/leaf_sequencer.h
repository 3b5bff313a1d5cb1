#pragma once
// The leaf sequencer (see i_leaf_sequencer.h): one leaf at a time, one
// triangle a cycle into the triangle fetch stage; it takes the next leaf in
// the cycle after it sent the last triangle of the one before.
#include <string>

#include "rtl_model/leaf/i_leaf_sequencer.h"

namespace ts::rtl {

class LeafSequencer final : public ILeafSequencer {
 public:
  LeafSequencer(UnitContext& ctx, Queue<TriOp>* tri_fetch_in, Queue<SlotId>* returns);
  const char* name() const override { return "leaf_sequencer"; }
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
  Queue<TriOp>* tri_;
  Queue<SlotId>* ret_;
  int cur_ = -1;  ///< slot whose leaf is being walked
  uint64_t now_ = 0;
  Activity act_;
  uint64_t leaves_ = 0, tris_ = 0;
};

}  // namespace ts::rtl
