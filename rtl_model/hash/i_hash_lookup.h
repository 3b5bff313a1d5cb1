#pragma once
// The hash lookup pipeline: hash.latency cycles of hashing arithmetic, then
// two dependent reads, D then T, through the hash cache (hash.placement
// memory) or from on-chip SRAM (sram: hash.sram_latency cycles each, one read
// per table per cycle). One lookup enters every hash.issue_interval cycles.
#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/unit/context.h"

namespace ts::rtl {

class IHashLookup : public IComponent {
 public:
  /// The unit's input (valid/ready): producers check can_push, then push.
  virtual Queue<SlotId>& input() = 0;
};

}  // namespace ts::rtl
