#pragma once
// Trace events: one fixed 16-byte record per thing the traversal unit does,
// written by the host capture and by the CUDA kernels (RecordingHooks below is
// the one recorder both use), read by the unit model. Layout in FORMAT.md.
#include <cstdint>
#include <type_traits>

#include "core/methods.h"
#include "core/platform.h"
#include "core/traverse.h"

namespace ts {

enum class EventKind : uint8_t {
  NodeFetch = 1,     ///< ref = inner node, u64 = key
  BoxTest = 2,       ///< ref = inner node, a = hit0 | hit1 << 1
  Descend = 3,       ///< ref = child entered, a = child index | postponed << 1
  Leaf = 4,          ///< ref = leaf, u64 = first | count << 32
  TriTest = 5,       ///< ref = triangle index, a = hit
  Backtrack = 6,     ///< ref = target, a = distance (255 = 255 or more), b = Source, u64 = target key
  HashRead = 7,      ///< ref = D index, u64 = T index
  RestartFetch = 8,  ///< ref = inner node fetched by a restart descent
  ParentStep = 9,    ///< ref = from, u64 = to (parent inner node)
  StackOp = 10,      ///< a = push (1) or pop (0), ref = depth after it
  TMaskCull = 11,    ///< u64 = trail bits removed
};
inline constexpr uint8_t kEventKindMax = 11;

struct Event {
  uint8_t kind;  // 1 byte: EventKind
  uint8_t a;     // 1 byte: small argument, see EventKind
  uint16_t b;    // 2 bytes: small argument, see EventKind
  int32_t ref;   // 4 bytes: node, leaf, triangle or table index
  uint64_t u64;  // 8 bytes: key or second argument
};
static_assert(sizeof(Event) == 16);
static_assert(std::is_trivially_copyable_v<Event>);

/// Hooks that append events to a bounded buffer (host vector or device
/// memory). When the buffer is full, `overflow` is set and counting goes on,
/// so the caller can report how many events the ray needed.
struct RecordingHooks {
  Event* out = nullptr;
  uint32_t capacity = 0;
  uint32_t count = 0;  ///< events the ray produced (may exceed capacity)
  TS_HD TS_INLINE void put(EventKind k, uint8_t a, uint16_t b, int32_t ref, uint64_t u) {
    if (count < capacity) {
      Event& e = out[count];
      e.kind = static_cast<uint8_t>(k);
      e.a = a;
      e.b = b;
      e.ref = ref;
      e.u64 = u;
    }
    ++count;
  }
  TS_HD bool overflow() const { return count > capacity; }
  TS_HD void node_fetch(NodeRef r, uint64_t key) { put(EventKind::NodeFetch, 0, 0, r, key); }
  TS_HD void box_test(NodeRef r, bool h0, bool h1) {
    put(EventKind::BoxTest, static_cast<uint8_t>((h0 ? 1 : 0) | (h1 ? 2 : 0)), 0, r, 0);
  }
  TS_HD void box_intervals(NodeRef, float, float, float, float) {}  // intervals are not traced
  TS_HD void descend(NodeRef to, int child, bool postponed) {
    put(EventKind::Descend, static_cast<uint8_t>(child | (postponed ? 2 : 0)), 0, to, 0);
  }
  TS_HD void leaf(NodeRef r, uint32_t first, uint32_t cnt) {
    put(EventKind::Leaf, 0, 0, r, static_cast<uint64_t>(first) | (static_cast<uint64_t>(cnt) << 32));
  }
  TS_HD void tri_test(uint32_t tri, bool hit) { put(EventKind::TriTest, hit ? 1 : 0, 0, static_cast<int32_t>(tri), 0); }
  TS_HD void backtrack(uint32_t d, Source s, NodeRef target, uint64_t key) {
    put(EventKind::Backtrack, static_cast<uint8_t>(d > 255 ? 255 : d), static_cast<uint16_t>(s), target, key);
  }
  TS_HD void hash_read(uint32_t di, uint32_t ti) { put(EventKind::HashRead, 0, 0, static_cast<int32_t>(di), ti); }
  TS_HD void restart_fetch(NodeRef r) { put(EventKind::RestartFetch, 0, 0, r, 0); }
  TS_HD void parent_step(NodeRef from, NodeRef to) {
    put(EventKind::ParentStep, 0, 0, from, static_cast<uint64_t>(static_cast<uint32_t>(to)));
  }
  TS_HD void stack_op(bool push, uint32_t depth) { put(EventKind::StackOp, push ? 1 : 0, 0, static_cast<int32_t>(depth), 0); }
  TS_HD void tmask_cull(uint64_t bits) { put(EventKind::TMaskCull, 0, 0, 0, bits); }
};

}  // namespace ts
