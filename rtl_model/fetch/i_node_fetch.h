#pragma once
// The node fetch stage: reads a ray's inner node (64 bytes at node_base + ref
// * 64) or leaf record (8 bytes at leaf_base + leaf * 8) through the node
// cache, keeping up to fetch.outstanding reads in flight, and hands the node
// to the box-test unit or the leaf to the leaf sequencer.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class INodeFetch : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
