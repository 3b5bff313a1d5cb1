#pragma once
// The lines every unit's step() shares, said once: handing a ray on to the
// next unit, issuing from the input queue into a pipeline, the input's term
// of next_event_cycle(), and the end of the step (progress for the watchdog,
// then the interval accounting).
//
// Each helper returns what the step tallies (1 when it moved work, else 0),
// so the step keeps its own order of actions, which is part of the timing:
// which unit's hand-over comes first in a cycle decides who gets a queue's
// last entry. All are always_inline: bench_rtl --repeat 5 measured no loss
// against the lines they replace (the comparison is in the commit message),
// with --stats-out byte-identical.
//
// Left as it is: each unit's class still declares its own members (ctx_,
// now_, act_, finish(), step()). A common base class would move those hot
// fields within every unit, and the host speed of this model has swung by
// 25-60% with where such fields lie (4K aliasing, measured in session 6:
// see the comment on the heap-allocated Unit in rtl_model/model/cycle_model.cpp).
#include <algorithm>
#include <cstdint>

#include "rtl_model/common/component.h"
#include "rtl_model/common/pipeline.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

/// Moves the oldest ray of the unit's own FIFO `from` into the next unit's
/// input `to` in cycle `c`, when there is one and `to` has room; the ray is
/// then in unit `w` (stuck reports). Returns 1 when it moved.
template <class Fifo>
[[gnu::always_inline]] inline uint32_t hand_over(Fifo& from, Queue<SlotId>& to, UnitContext& ctx, Where w,
                                                 uint64_t c) {
  if (from.empty() || !to.can_push(c)) return 0;
  const SlotId id = from.pop();
  to.push(id, c);
  ctx.enter(id, w, c);
  return 1;
}

/// The same from the end of a pipeline: its oldest operation, once done.
[[gnu::always_inline]] inline uint32_t hand_over_done(Pipeline<SlotId>& from, Queue<SlotId>& to, UnitContext& ctx,
                                                      Where w, uint64_t c) {
  if (!from.head_done(c) || !to.can_push(c)) return 0;
  const SlotId id = from.retire();
  to.push(id, c);
  ctx.enter(id, w, c);
  return 1;
}

/// Issues the input queue's visible head into the pipeline in cycle `c`,
/// when the pipeline takes one. Returns 1 when it did.
template <class T>
[[gnu::always_inline]] inline uint32_t issue_input(Queue<T>& in, Pipeline<T>& pipe, uint64_t c) {
  if (!in.can_pop(c) || !pipe.can_issue(c)) return 0;
  pipe.issue(in.pop(c), c);
  return 1;
}

/// The input's term of next_event_cycle() for a unit that issues its input
/// into `pipe`: the first cycle after `now` in which the head is visible and
/// the pipeline takes it (kNever while the pipeline is full: its retire
/// wakes the unit).
template <class T>
[[gnu::always_inline]] inline uint64_t input_issue_event(const Queue<T>& in, const Pipeline<T>& pipe, uint64_t now) {
  if (in.empty() || pipe.full()) return kNever;
  return std::max({now + 1, in.head_visible(), pipe.next_issue()});
}

/// The end of every unit's step in cycle `c`: the work it moved counts as
/// progress for the watchdog, then Activity::close_step records the unit's
/// state and returns its next event.
template <class Unit>
[[gnu::always_inline]] inline uint64_t end_step(UnitContext& ctx, Activity& act, const Unit& unit, uint64_t c,
                                                uint32_t moved) {
  ctx.progress += moved;
  return act.close_step(unit, c);
}

}  // namespace ts::rtl
