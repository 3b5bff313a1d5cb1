#include "rtl_model/box/impl/box_test.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

BoxTest::BoxTest(UnitContext& ctx, Queue<SlotId>* returns) : ctx_(ctx), out_(returns) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::box_queue_entries]));
  pipe_.init((*ctx.cfg)[P::box_latency], (*ctx.cfg)[P::box_issue_interval]);
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool BoxTest::occupied(uint64_t t) const { return !pipe_.empty() || in_.can_pop(t); }

[[gnu::always_inline]] inline Stall BoxTest::stall(uint64_t t) const {
  return pipe_.head_done(t) && !out_->can_push(t) ? Stall::OutputFull : Stall::None;
}

[[gnu::always_inline]] inline uint64_t BoxTest::next_event_cycle() const {
  uint64_t n = kNever;
  if (!pipe_.empty()) {
    const uint64_t d = pipe_.head_done_cycle();
    if (d > now_)
      n = d;
    else if (out_->can_push(now_ + 1))
      n = now_ + 1;
  }
  n = std::min(n, input_issue_event(in_, pipe_, now_));
  n = std::min(n, in_.arrival_after(now_));  // accounting: work arrives (Activity::close_step)
  return n;
}

void BoxTest::operate(uint64_t c) { step(c); }

uint64_t BoxTest::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  moved += hand_over_done(pipe_, *out_, ctx_, Where::Dispatcher, c);
  moved += issue_input(in_, pipe_, c);
  return end_step(ctx_, act_, *this, c, moved);
}

std::string BoxTest::stuck_reason() const {
  std::string r;
  if (!pipe_.empty())
    r = fmt::format("{} test(s) in the pipeline; the oldest, for {}, is done at cycle {}{}", pipe_.size(),
                    ctx_.who(pipe_.head()), pipe_.head_done_cycle(),
                    pipe_.head_done_cycle() <= now_ ? " and waits for room in the dispatcher's return queue" : "");
  if (!in_.empty())
    r += (r.empty() ? "" : "; ") + fmt::format("{} waits to enter the pipeline", ctx_.who(in_.front()));
  return r;
}

void BoxTest::report(StatSet& st) const {
  report_activity(st, "box_test", act_, pipe_.issued(), "nodes whose two child boxes were tested");
}

}  // namespace ts::rtl
