#include "rtl_model/common/component.h"

#include <string>

#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/slot.h"

namespace ts::rtl {

const char* stall_name(Stall s) {
  switch (s) {
    case Stall::None: return "none";
    case Stall::OutputFull: return "output_full";
    case Stall::MemoryPort: return "memory_port";
    case Stall::MemoryFull: return "memory_full";
    case Stall::OutstandingFull: return "outstanding_full";
    case Stall::SlotsFull: return "slots_full";
    case Stall::kCount: break;
  }
  return "?";
}

const char* where_name(Where w) {
  switch (w) {
    case Where::Free: return "free";
    case Where::Dispatcher: return "dispatcher";
    case Where::NodeFetch: return "node_fetch";
    case Where::BoxTest: return "box_test";
    case Where::LeafSeq: return "leaf_sequencer";
    case Where::TriFetch: return "tri_fetch";
    case Where::TriTest: return "tri_test";
    case Where::Backtrack: return "backtrack";
    case Where::Hash: return "hash_lookup";
  }
  return "?";
}

void report_activity(StatSet& st, const char* unit, const Activity& a, uint64_t ops, const char* ops_what) {
  const std::string p = std::string("units.") + unit + ".";
  st.add(p + "busy_cycles", a.busy(), "cycles", "cycles the unit held at least one operation");
  st.add(p + "stall_cycles", a.stalled_total(), "cycles", "cycles it held work it could not advance");
  for (int i = 1; i < kStallCount; ++i) {
    const Stall s = static_cast<Stall>(i);
    st.add(p + "stalls." + stall_name(s), a.stalled(s), "cycles", std::string("cycles stalled for: ") + stall_name(s));
  }
  if (ops_what) st.add(p + "ops", ops, "ops", ops_what);
}

}  // namespace ts::rtl
