#include "rtl_model/box/impl/box_test.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/stats/stat_set.h"

namespace ts::rtl {

BoxTest::BoxTest(UnitContext& ctx, Queue<SlotId>* returns) : ctx_(ctx), out_(returns) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::box_queue_entries]));
  pipe_.init((*ctx.cfg)[P::box_latency], (*ctx.cfg)[P::box_issue_interval]);
}

void BoxTest::operate(uint64_t c) {
  now_ = c;
  const uint64_t progress0 = ctx_.progress;
  Stall st = Stall::None;
  if (pipe_.head_done(c)) {
    if (out_->can_push(c)) {
      const SlotId id = pipe_.retire();
      out_->push(id, c);
      ctx_.enter(id, Where::Dispatcher, c);
      ++ctx_.progress;
    } else {
      st = Stall::OutputFull;
    }
  }
  if (in_.can_pop(c) && pipe_.can_issue(c)) {
    pipe_.issue(in_.pop(c), c);
    ++ctx_.progress;
  }
  acted_ = ctx_.progress != progress0;
  act_.set(c, !pipe_.empty() || in_.can_pop(c), st);
}

uint64_t BoxTest::next_event_cycle() const {
  uint64_t n = acted_ ? now_ + 1 : kNever;
  if (!pipe_.empty()) {
    const uint64_t d = pipe_.head_done_cycle();
    if (d > now_)
      n = d;
    else if (out_->can_push(now_ + 1))
      n = now_ + 1;
  }
  if (!in_.empty() && in_.head_visible() > now_) n = std::min(n, in_.head_visible());
  if (!in_.empty() && !pipe_.full()) n = std::min(n, std::max({now_ + 1, in_.head_visible(), pipe_.next_issue()}));
  return n;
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
