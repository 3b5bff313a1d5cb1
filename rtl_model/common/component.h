#pragma once
// The one clock interface of every unit of the model (STYLE.md item 7, after
// ChampSim's operable): operate() once per cycle, why it is stuck in words,
// and the next cycle at which it can change anything, so the top level can
// skip cycles in which nothing happens without changing the cycle count.
#include <cstdint>
#include <limits>
#include <string>

#include "core/error.h"

namespace ts::rtl {

class StatSet;

/// "Never" for next_event_cycle(): the unit waits on another one.
inline constexpr uint64_t kNever = std::numeric_limits<uint64_t>::max();

class IComponent {
 public:
  virtual ~IComponent() = default;

  /// The unit's name in stats and messages, e.g. "node_fetch".
  virtual const char* name() const = 0;

  /// Advances the unit through cycle `cycle`. Cycles only increase. The top
  /// level may leave out cycles before next_event_cycle(): calling operate()
  /// for such a cycle must change nothing but the accounting.
  virtual void operate(uint64_t cycle) = 0;

  /// Contract: the earliest cycle after the last operate() at which this
  /// unit could do anything, or change its accounting state, given the state
  /// of every unit as it stands (kNever when it only waits for others). The
  /// top level asks right after the unit operated; what other units do later
  /// reaches it through the queues' wake-ups (a push wakes the consumer for
  /// the next cycle, a pop from a full queue its producers), so a unit
  /// learns of its neighbours only through queues, and of memory through the
  /// reply cycles (and retry cycles) it keeps itself.
  virtual uint64_t next_event_cycle() const = 0;

  /// Why the unit is waiting, in words a user can act on (which ray, which
  /// slot, on what); empty when it holds no work.
  virtual std::string stuck_reason() const = 0;

  /// Closes the cycle accounting at `end` (the first cycle not simulated).
  virtual void finish(uint64_t end) = 0;

  /// Adds the unit's statistics under "units.<name>." (and its own groups).
  virtual void report(StatSet& stats) const = 0;
};

/// Why a unit could not advance work it holds. One list for all units so the
/// stats name them the same way.
enum class Stall : uint8_t {
  None = 0,
  OutputFull,       ///< the next unit's input queue is full
  MemoryPort,       ///< the cache port was taken this cycle
  MemoryFull,       ///< too many memory misses in flight (memory.max_outstanding)
  OutstandingFull,  ///< the unit's own in-flight request limit is reached
  SlotsFull,        ///< dispatcher: a ray waits and every slot is taken
  kCount
};
inline constexpr int kStallCount = static_cast<int>(Stall::kCount);
const char* stall_name(Stall s);

/// Interval accounting for a unit whose state only changes when it operates:
/// the state set at cycle c holds until the next set(), so cycles the top
/// level skips are counted exactly as if they had been ticked. A unit that
/// operated in cycle c records its state from c on (close_step): its state
/// changes only at its next event, or in a cycle a neighbour wakes it for,
/// and it is operated there.
/// Work counts from the cycle it is visible to the unit (an entry pushed in
/// cycle c from c + 1), so the count does not depend on whether the unit
/// operated before or after its producer in cycle c.
class Activity {
 public:
  /// From cycle `now` on the unit holds work (`occupied`) and, when `stall`
  /// is not None, cannot advance it for that reason. The interval held so far
  /// is closed on every call, also when the state stays the same: its cycles
  /// then go to the same counters as when it goes on, and the call has no
  /// branch on whether the state changed (data: in cachegrind's branch
  /// model a third of the backtrack unit's steps mispredicted it; 2.5% of
  /// the host time for the restart method).
  void set(uint64_t now, bool occupied, Stall stall) {
    change(now, state_of(occupied, stall));
  }
  /// The end of a unit's step() in cycle `now`: its next event, which it
  /// returns, and its state from `now` on (one set()). `unit` (a final
  /// class, so the calls inline) answers occupied(t), stall(t) and
  /// next_event_cycle().
  ///
  /// The state set holds until the unit's next step, and so is also its
  /// state in the cycles skipped before it: by next_event_cycle()'s contract
  /// the unit's state changes at no cycle before its next event unless a
  /// neighbour's queue wakes it for that cycle (a push into its input, a
  /// pop from its full output). Each unit's next event therefore includes
  /// the cycle its input's next entry becomes visible (Queue::arrival_after),
  /// even when it cannot take that entry yet. Debug builds check that the
  /// state one cycle on is the same whenever the next event is later (in
  /// release builds those reads had cost about 4% of the host time).
  template <class Unit>
  [[gnu::always_inline]] uint64_t close_step(const Unit& unit, uint64_t now) {
    const uint64_t next = unit.next_event_cycle();
    set(now, unit.occupied(now), unit.stall(now));
#ifndef NDEBUG
    if (next != now + 1)
      TS_ASSERT(state_of(unit.occupied(now + 1), unit.stall(now + 1)) == state_,
                "a unit's state changes in the cycle after its step, before its next event (next_event_cycle misses it)");
#endif
    return next;
  }
  void finish(uint64_t end) { change(end, state_of(false, Stall::None)); }
  /// Cycles in which the unit held at least one operation.
  uint64_t busy() const { return busy_; }
  /// Cycles in which it could not advance for `s`.
  uint64_t stalled(Stall s) const { return stall_[static_cast<int>(s)]; }
  uint64_t stalled_total() const {
    uint64_t t = 0;
    for (int i = 1; i < kStallCount; ++i) t += stall_[i];
    return t;
  }

 private:
  // The state as one byte: occupied in bit 0, the stall above it.
  static uint8_t state_of(bool occupied, Stall stall) {
    return static_cast<uint8_t>((static_cast<unsigned>(stall) << 1) | (occupied ? 1u : 0u));
  }
  // Closes the interval of the state held since since_ at `now`.
  void change(uint64_t now, uint8_t st) {
    const uint64_t d = now - since_;
    busy_ += (state_ & 1u) ? d : 0;
    stall_[state_ >> 1] += d;
    since_ = now;
    state_ = st;
  }
  uint64_t since_ = 0, busy_ = 0;
  uint64_t stall_[kStallCount] = {};
  uint8_t state_ = 0;  ///< state_of(false, Stall::None)
};

/// Adds busy, stall and issue counts of a unit to `stats` under units.<name>.
void report_activity(StatSet& stats, const char* unit, const Activity& a, uint64_t ops, const char* ops_what);

}  // namespace ts::rtl
