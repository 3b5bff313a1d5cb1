#include "rtl_model/leaf/impl/leaf_sequencer.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

LeafSequencer::LeafSequencer(UnitContext& ctx, Queue<TriOp>* tri_fetch_in, Queue<SlotId>* returns)
    : ctx_(ctx), tri_(tri_fetch_in), ret_(returns) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::leaf_queue_entries]));
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool LeafSequencer::occupied(uint64_t t) const { return cur_ >= 0 || in_.can_pop(t); }

[[gnu::always_inline]] inline Stall LeafSequencer::stall(uint64_t t) const {
  if (cur_ < 0) return Stall::None;
  const Slot& s = ctx_.slots[cur_];
  return (s.op_n == 0 ? ret_->can_push(t) : tri_->can_push(t)) ? Stall::None : Stall::OutputFull;
}

[[gnu::always_inline]] inline uint64_t LeafSequencer::next_event_cycle() const {
  uint64_t n = kNever;
  if (cur_ >= 0) {
    const Slot& s = ctx_.slots[cur_];
    const bool room = s.op_n == 0 ? ret_->can_push(now_ + 1) : tri_->can_push(now_ + 1);
    if (room) n = now_ + 1;
  }
  // A waiting leaf becomes visible (and, behind a busy walk, changes nothing
  // but the accounting) at its own cycle.
  if (!in_.empty()) n = std::min(n, std::max(now_ + 1, in_.head_visible()));
  return n;
}

void LeafSequencer::operate(uint64_t c) { step(c); }

uint64_t LeafSequencer::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  if (cur_ < 0 && in_.can_pop(c)) {
    cur_ = in_.pop(c);
    Slot& s = ctx_.slots[cur_];
    s.step = 0;
    s.done = 0;
    ++leaves_;
    ++moved;
  }
  if (cur_ >= 0) {
    const SlotId id = static_cast<SlotId>(cur_);
    Slot& s = ctx_.slots[id];
    if (s.op_n == 0) {
      // No triangle to test (the trace tested none): the leaf is done.
      if (ret_->can_push(c)) {
        ret_->push(id, c);
        ctx_.enter(id, Where::Dispatcher, c);
        cur_ = -1;
        ++moved;
      }
    } else if (tri_->can_push(c)) {
      const Event& e = s.events[s.op_ev + s.step];
      tri_->push(TriOp{id, static_cast<uint32_t>(e.ref)}, c);
      ++s.step;
      ++tris_;
      ++moved;
      if (s.step == s.op_n) {
        ctx_.enter(id, Where::TriFetch, c);
        cur_ = -1;
      }
    }
  }
  return end_step(ctx_, act_, *this, c, moved);
}

std::string LeafSequencer::stuck_reason() const {
  std::string r;
  if (cur_ >= 0) {
    const Slot& s = ctx_.slots[cur_];
    r = fmt::format("walks the leaf of {}: triangle {} of {} waits for room in the triangle fetch queue",
                    ctx_.who(static_cast<SlotId>(cur_)), s.step + 1, s.op_n);
  }
  if (!in_.empty()) r += (r.empty() ? "" : "; ") + fmt::format("{} leaves wait", in_.size());
  return r;
}

void LeafSequencer::report(StatSet& st) const {
  report_activity(st, "leaf_sequencer", act_, leaves_, "leaves walked");
  st.add("units.leaf_sequencer.triangles", tris_, "triangles", "triangles sent to the triangle fetch stage");
}

}  // namespace ts::rtl
