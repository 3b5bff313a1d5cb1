#pragma once
// The ray dispatcher (see i_dispatcher.h). Per cycle, in this order: retry
// rays whose next unit was full, take up to dispatcher.width results back,
// then load up to dispatcher.rays_per_cycle new rays into free slots (a slot
// freed this cycle is reused at once). A ray's first operation is sent in
// the cycle it is loaded.
#include <memory>
#include <string>
#include <vector>

#include "rtl_model/check/functional_check.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/dispatcher/i_dispatcher.h"
#include "rtl_model/source/ray_source.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class Dispatcher final : public IDispatcher {
 public:
  /// `returns` is the queue the units hand results back through; the
  /// dispatcher is its consumer (the top level owns it, as every unit is
  /// built with it).
  Dispatcher(UnitContext& ctx, FunctionalCheck& check, RaySource& source, Queue<SlotId>* returns,
             Queue<SlotId>* fetch_in, Queue<SlotId>* backtrack_in);

  const char* name() const override { return "dispatcher"; }
  void operate(uint64_t cycle) override;
  uint64_t next_event_cycle() const override;
  /// operate(cycle), then next_event_cycle(): one direct call for the clock
  /// loop, with both inlined.
  uint64_t step(uint64_t cycle);
  std::string stuck_reason() const override;
  void finish(uint64_t end) override;
  void report(StatSet& stats) const override;

  Queue<SlotId>& returns() override { return returns_; }
  bool finished() const override { return !staged_ && in_flight_ == 0; }
  uint64_t rays_retired() const override { return retired_; }
  uint64_t last_retire_cycle() const override { return last_retire_; }
  int oldest_slot() const override;

 private:
  enum Target { kFetch = 0, kBacktrack = 1, kTargets = 2 };
  void stage_next();
  void admit(uint64_t now);
  void route(SlotId id, OpKind k, uint64_t now);
  bool try_send(SlotId id, Target t, uint64_t now);  // false: the ray must wait
  void retire(SlotId id, uint64_t now);
  /// The stall from cycle t on, as things stand (the accounting of the cycles
  /// after one it operated in).
  Stall stall_from(uint64_t t) const;

  UnitContext& ctx_;
  FunctionalCheck& check_;
  RaySource& source_;
  Queue<SlotId>* out_[kTargets];
  Fifo<SlotId> wait_[kTargets];  ///< rays whose next unit was full, oldest first
  Queue<SlotId>& returns_;
  Fifo<SlotId> free_;

  // The next ray, read ahead so the dispatcher knows whether one waits.
  RayRecord staged_rec_{};
  std::span<const Event> staged_view_;
  std::shared_ptr<const void> staged_keep_;
  std::vector<Event> staged_events_;  ///< the copy, for a source that copies
  bool staged_ = false;
  uint64_t next_ray_ = 0;

  uint32_t width_, rays_per_cycle_;
  uint64_t now_ = 0;
  Stall blocked_ = Stall::None;      ///< why the oldest waiting ray could not be sent this cycle
  uint64_t retry_at_ = 0;           ///< a refused spill write is retried from this cycle
  Stall spill_refused_ = Stall::MemoryPort;  ///< why it was refused
  bool slots_stall_ = false;

  // Counters.
  Activity act_;
  uint64_t in_flight_ = 0, max_in_flight_ = 0, flight_integral_ = 0, flight_since_ = 0;
  uint64_t retired_ = 0, last_retire_ = 0, latency_sum_ = 0, latency_max_ = 0, latency_min_ = ~0ull;
  uint64_t decisions_ = 0, spill_writes_ = 0;
};

}  // namespace ts::rtl
