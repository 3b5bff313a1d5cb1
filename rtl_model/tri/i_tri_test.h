#pragma once
// The triangle-test unit: a pipeline of tri.latency cycles taking one triangle
// every tri.issue_interval cycles; when a leaf's last triangle is tested the
// ray goes back to the dispatcher. The tests of one leaf are pipelined
// although each may shorten the ray: the unit resolves the closest hit after
// the tests, as a pipelined tester would.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class ITriTest : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
