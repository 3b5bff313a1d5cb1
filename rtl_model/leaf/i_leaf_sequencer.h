#pragma once
// The leaf sequencer: walks the triangles of a leaf whose record arrived, one
// per cycle into the triangle fetch stage. It walks the triangles the trace
// tests (an any-hit ray stops at its hit), so no triangle past the hit is
// fetched.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class ILeafSequencer : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
