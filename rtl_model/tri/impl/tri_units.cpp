#include "rtl_model/tri/impl/tri_units.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

TriFetch::TriFetch(UnitContext& ctx, Queue<SlotId>* test_in) : ctx_(ctx), test_(test_in) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::tri_fetch_queue_entries]));
  max_outstanding_ = static_cast<uint32_t>((*ctx.cfg)[P::tri_fetch_outstanding]);
  flight_.reserve(max_outstanding_);
  flight_.set_lane((*ctx.cfg)[P::cache_triangles_hit_latency]);
  done_.reserve(max_outstanding_);
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool TriFetch::occupied(uint64_t t) const { return outstanding_ > 0 || in_.can_pop(t); }

[[gnu::always_inline]] inline Stall TriFetch::stall(uint64_t t) const {
  if (in_.can_pop(t)) {
    if (outstanding_ >= max_outstanding_) return Stall::OutstandingFull;
    if (t < retry_at_) return refused_;
  }
  if (!done_.empty() && !test_->can_push(t)) return Stall::OutputFull;
  return Stall::None;
}

[[gnu::always_inline]] inline uint64_t TriFetch::next_event_cycle() const {
  uint64_t n = flight_.top_ready();
  if (!done_.empty() && test_->can_push(now_ + 1)) n = now_ + 1;
  if (!in_.empty() && outstanding_ < max_outstanding_)
    n = std::min(n, std::max({now_ + 1, in_.head_visible(), retry_at_}));
  n = std::min(n, in_.arrival_after(now_));  // accounting: work arrives (Activity::close_step)
  return n;
}

void TriFetch::operate(uint64_t c) { step(c); }

uint64_t TriFetch::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  while (flight_.top_ready() <= c) done_.push(flight_.pop());
  if (!done_.empty() && test_->can_push(c)) {
    const TriOp op = done_.pop();
    test_->push(op.slot, c);
    --outstanding_;
    ++moved;
  }
  if (in_.can_pop(c) && outstanding_ < max_outstanding_ && c >= retry_at_) {
    {
      const TriOp op = in_.front();
      MemRequest r;
      r.addr = ctx_.amap->tri(op.tri);
      r.bytes = kTriBytes;
      r.table = Table::Triangles;
      r.slot = op.slot;
      const MemReply rep = ctx_.mem->access(r, c);
      if (rep.taken()) {
        in_.pop(c);
        flight_.push(rep.ready, op, c);
        ++outstanding_;
        ++reads_;
        ++moved;
      } else {
        refused_ = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
        retry_at_ = ctx_.mem->retry_cycle(rep.refused, c);
      }
    }
  }
  return end_step(ctx_, act_, *this, c, moved);
}

std::string TriFetch::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  if (!flight_.empty()) {
    uint64_t ready;
    const TriOp& op = flight_.top(&ready);
    add(fmt::format("{} triangle read(s) in flight; the first back is triangle {} for {}, due at cycle {}",
                    flight_.size(), op.tri, ctx_.who(op.slot), ready));
  }
  if (!done_.empty()) add(fmt::format("triangle {} for {} waits for room in the triangle-test queue", done_.front().tri,
                                      ctx_.who(done_.front().slot)));
  if (!in_.empty())
    add(fmt::format("triangle {} for {} waits to be read ({})", in_.front().tri, ctx_.who(in_.front().slot),
                    outstanding_ >= max_outstanding_ ? "tri.fetch_outstanding reads are in flight"
                    : refused_ == Stall::MemoryFull ? "memory.max_outstanding misses are in flight"
                                                    : "the triangle cache port is taken"));
  return r;
}

void TriFetch::report(StatSet& st) const {
  report_activity(st, "tri_fetch", act_, reads_, "triangle reads issued");
}

TriTest::TriTest(UnitContext& ctx, Queue<SlotId>* returns) : ctx_(ctx), out_(returns) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::tri_queue_entries]));
  pipe_.init((*ctx.cfg)[P::tri_latency], (*ctx.cfg)[P::tri_issue_interval]);
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool TriTest::occupied(uint64_t t) const { return !pipe_.empty() || in_.can_pop(t); }

[[gnu::always_inline]] inline Stall TriTest::stall(uint64_t t) const {
  if (!pipe_.head_done(t)) return Stall::None;
  const Slot& s = ctx_.slots[pipe_.head()];
  return s.done + 1 >= s.op_n && !out_->can_push(t) ? Stall::OutputFull : Stall::None;
}

[[gnu::always_inline]] inline uint64_t TriTest::next_event_cycle() const {
  uint64_t n = kNever;
  if (!pipe_.empty()) {
    const uint64_t d = pipe_.head_done_cycle();
    if (d > now_) {
      n = d;
    } else {
      const Slot& s = ctx_.slots[pipe_.head()];
      if (s.done + 1 < s.op_n || out_->can_push(now_ + 1)) n = now_ + 1;
    }
  }
  n = std::min(n, input_issue_event(in_, pipe_, now_));
  n = std::min(n, in_.arrival_after(now_));  // accounting: work arrives (Activity::close_step)
  return n;
}

void TriTest::operate(uint64_t c) { step(c); }

uint64_t TriTest::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  if (pipe_.head_done(c)) {
    const SlotId id = pipe_.head();
    Slot& s = ctx_.slots[id];
    if (s.done + 1 < s.op_n) {
      // Not the leaf's last triangle: the result stays in the slot's hit record.
      pipe_.retire();
      ++s.done;
      ++moved;
    } else if (out_->can_push(c)) {
      pipe_.retire();
      ++s.done;
      out_->push(id, c);
      ctx_.enter(id, Where::Dispatcher, c);
      ++moved;
    }
  }
  if (in_.can_pop(c) && pipe_.can_issue(c)) {
    const SlotId id = in_.pop(c);
    ctx_.enter(id, Where::TriTest, c);
    pipe_.issue(id, c);
    ++moved;
  }
  return end_step(ctx_, act_, *this, c, moved);
}

std::string TriTest::stuck_reason() const {
  std::string r;
  if (!pipe_.empty())
    r = fmt::format("{} test(s) in the pipeline; the oldest, for {}, is done at cycle {}", pipe_.size(),
                    ctx_.who(pipe_.head()), pipe_.head_done_cycle());
  if (!in_.empty()) r += (r.empty() ? "" : "; ") + fmt::format("{} waits to enter the pipeline", ctx_.who(in_.front()));
  return r;
}

void TriTest::report(StatSet& st) const {
  report_activity(st, "tri_test", act_, pipe_.issued(), "triangles tested");
}

}  // namespace ts::rtl
