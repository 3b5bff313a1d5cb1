#pragma once
// The box-test unit: tests both child boxes of a fetched node in a pipeline of
// box.latency cycles that takes one node every box.issue_interval cycles, and
// returns the result to the dispatcher.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class IBoxTest : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
