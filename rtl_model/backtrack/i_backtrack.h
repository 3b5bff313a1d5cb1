#pragma once
// The backtrack unit: ctz, shift and xor of trail and key in backtrack.latency
// cycles. Then the target comes from the postponed-node register or an uncle
// or grand-uncle link (no memory), from the hash lookup pipeline, from a
// restart descent (node reads in series from the root), from a parent climb
// (4-byte parent links, then the parent node for the sibling's reference), or
// from a stack pop (a memory read when the entry had spilled).
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class IBacktrack : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
