#pragma once
// The hash lookup pipeline (see i_hash_lookup.h). Per cycle: T reads that
// came back finish their lookup, D reads that came back queue for their T
// read, finished hashing queues for its D read; then one T read and one D
// read are offered (T first: it belongs to the older lookup), one finished
// lookup goes back to the dispatcher, and one new lookup may enter.
#include <string>

#include "rtl_model/common/pipeline.h"
#include "rtl_model/hash/i_hash_lookup.h"

namespace ts::rtl {

class HashLookup final : public IHashLookup {
 public:
  HashLookup(UnitContext& ctx, Queue<SlotId>* returns);
  const char* name() const override { return "hash_lookup"; }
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
  struct ReadStage {
    Fifo<SlotId> wait;
    TimingWheel<SlotId> flight;
    uint64_t retry_at = 0, reads = 0;
    Stall refused = Stall::None;
  };
  /// Offers the head of `st`'s wait list as a read of `table` (a refusal
  /// sets its retry cycle).
  void issue(ReadStage& st, Table table, uint64_t now);

  UnitContext& ctx_;
  Queue<SlotId> in_;
  Queue<SlotId>* ret_;
  Pipeline<SlotId> arith_;
  ReadStage d_, t_;
  Fifo<SlotId> done_;
  bool sram_;
  uint64_t sram_latency_;
  uint64_t now_ = 0;
  Activity act_;
};

}  // namespace ts::rtl
