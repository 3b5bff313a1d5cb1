#pragma once
// The triangle fetch stage: reads each triangle (48 bytes at tri_base + index
// * 48) through the triangle cache, up to tri.fetch_outstanding in flight, and
// hands it to the triangle-test unit.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class ITriFetch : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<TriOp>& input() = 0;
};

}  // namespace ts::rtl
