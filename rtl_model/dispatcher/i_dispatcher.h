#pragma once
// The ray dispatcher: owns the slot table. It loads rays into free slots,
// takes each unit result back (box test, leaf done, backtrack target found),
// updates the ray's registers through the functional check, and sends the
// ray to the unit of its next operation: node fetch for an inner node or a
// leaf, the backtrack unit for a backtrack. It also writes stack entries that
// spill past the on-chip stack.
#include <cstdint>

#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/slot.h"

namespace ts::rtl {

class IDispatcher : public IComponent {
 public:
  /// Where the units hand finished operations back (valid/ready).
  virtual Queue<SlotId>& returns() = 0;
  /// Every ray of the source has been loaded and retired.
  virtual bool finished() const = 0;
  virtual uint64_t rays_retired() const = 0;
  /// The cycle the last ray retired.
  virtual uint64_t last_retire_cycle() const = 0;
  /// The slot that has waited longest where it is, or -1 when none is in use.
  virtual int oldest_slot() const = 0;
};

}  // namespace ts::rtl
