#include "rtl_model/model/warm.h"

#include <vector>

#include "core/methods.h"

namespace ts::rtl {

void warm_ray(MemorySystem& memory, const AddressMap& am, bool sram, std::span<const Event> events) {
  NodeRef last_parent = kNoRef;
  for (const Event& e : events) {
    switch (static_cast<EventKind>(e.kind)) {
      case EventKind::NodeFetch:
      case EventKind::RestartFetch:
        memory.warm(Table::Nodes, am.node(e.ref), kNodeBytes, false);
        break;
      case EventKind::Leaf:
        memory.warm(Table::Leaves, am.leaf(e.ref), kLeafBytes, false);
        break;
      case EventKind::TriTest:
        memory.warm(Table::Triangles, am.tri(static_cast<uint32_t>(e.ref)), kTriBytes, false);
        break;
      case EventKind::HashRead:
        if (!sram) {
          memory.warm(Table::HashD, am.hash_d(static_cast<uint32_t>(e.ref)), am.d_entry_bytes, false);
          memory.warm(Table::HashT, am.hash_t(static_cast<uint32_t>(e.u64)), 4, false);
        }
        break;
      case EventKind::ParentStep:
        memory.warm(Table::Parents, am.parent_link(e.ref), 4, false);
        last_parent = static_cast<NodeRef>(static_cast<uint32_t>(e.u64));
        break;
      case EventKind::Backtrack:
        // A parent-link climb ends by reading the node it stops in.
        if (static_cast<Source>(e.b) == Source::Parent && last_parent != kNoRef)
          memory.warm(Table::Nodes, am.node(last_parent), kNodeBytes, false);
        last_parent = kNoRef;
        break;
      default:
        break;
    }
  }
}

}  // namespace ts::rtl
