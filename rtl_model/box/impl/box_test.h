#pragma once
// The box-test unit (see i_box_test.h): a Pipeline; its results go to the
// dispatcher's return queue, one a cycle.
#include <string>

#include "rtl_model/box/i_box_test.h"
#include "rtl_model/common/pipeline.h"

namespace ts::rtl {

class BoxTest final : public IBoxTest {
 public:
  BoxTest(UnitContext& ctx, Queue<SlotId>* returns);
  const char* name() const override { return "box_test"; }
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
  Queue<SlotId>* out_;
  Pipeline<SlotId> pipe_;
  uint64_t now_ = 0;
  Activity act_;
};

}  // namespace ts::rtl
