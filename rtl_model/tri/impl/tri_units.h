#pragma once
// The triangle fetch stage and the triangle-test unit (see i_tri_fetch.h,
// i_tri_test.h).
#include <string>

#include "rtl_model/common/pipeline.h"
#include "rtl_model/tri/i_tri_fetch.h"
#include "rtl_model/tri/i_tri_test.h"

namespace ts::rtl {

class TriFetch final : public ITriFetch {
 public:
  TriFetch(UnitContext& ctx, Queue<SlotId>* test_in);
  const char* name() const override { return "tri_fetch"; }
  void operate(uint64_t cycle) override;
  uint64_t next_event_cycle() const override;
  /// operate(cycle), then next_event_cycle(): one direct call for the clock
  /// loop, with both inlined.
  uint64_t step(uint64_t cycle);
  std::string stuck_reason() const override;
  void finish(uint64_t end) override { act_.finish(end); }
  void report(StatSet& stats) const override;
  Queue<TriOp>& input() override { return in_; }

 private:
  /// The unit's state in cycle t after it acted (t = the cycle operated, or
  /// the next one, as it stands): for the interval accounting.
  friend class Activity;  // close_step reads the state below
  bool occupied(uint64_t t) const;
  Stall stall(uint64_t t) const;
  UnitContext& ctx_;
  Queue<TriOp> in_;
  Queue<SlotId>* test_;
  TimingWheel<TriOp> flight_;
  Fifo<TriOp> done_;
  uint32_t outstanding_ = 0, max_outstanding_;
  uint64_t now_ = 0, retry_at_ = 0, reads_ = 0;
  Stall refused_ = Stall::None;
  Activity act_;
};

class TriTest final : public ITriTest {
 public:
  TriTest(UnitContext& ctx, Queue<SlotId>* returns);
  const char* name() const override { return "tri_test"; }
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
