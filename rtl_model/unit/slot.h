#pragma once
// One entry of the ray dispatcher's slot table: a ray in flight, its
// architectural registers (key, bit trail, postponed-node register, uncle-link
// key, stack depth, hit record), the operation it is in, and where in the
// unit it waits. Kept compact: every unit reads the slots it works for.
#include <cstdint>
#include <vector>

#include "core/layout.h"
#include "core/methods.h"
#include "traces/event.h"

namespace ts::rtl {

using SlotId = uint16_t;

/// What a slot does next, as its events say.
enum class OpKind : uint8_t {
  None = 0,   ///< not started
  Inner,      ///< fetch an inner node and test both child boxes
  Leaf,       ///< read a leaf record and test its triangles
  Backtrack,  ///< find the next node (postponed, uncle, hash, restart, parent, stack pop)
  Done,       ///< the ray has finished
};

/// The unit a slot is in, for stuck reports.
enum class Where : uint8_t { Free = 0, Dispatcher, NodeFetch, BoxTest, LeafSeq, TriFetch, TriTest, Backtrack, Hash };
const char* where_name(Where w);

inline constexpr uint32_t kNoTri = 0xffffffffu;

struct Slot {
  // The ray.
  uint64_t ray = 0;             ///< index of the ray in its source
  uint64_t dispatch_cycle = 0;  ///< cycle it was loaded into the slot
  uint64_t since = 0;           ///< cycle it entered `where`
  uint32_t rec_prim = kNoTri;   ///< the RayRecord's result (source primitive, kNoHit for a miss)
  uint32_t rec_status = 0;      ///< the RayRecord's TraversalStatus

  // Event cursor: the next event to interpret.
  uint32_t ev = 0, ev_count = 0;
  const Event* events = nullptr;  ///< the ray's ev_count events (RaySource::next_view)

  // The current operation.
  uint32_t op_ev = 0;           ///< Leaf: first TriTest event; Backtrack: first walk event
  uint32_t op_n = 0;            ///< Leaf: triangles tested; Backtrack: memory reads of the walk
  uint32_t step = 0;            ///< Leaf: triangles issued; Backtrack: walk reads done
  uint32_t done = 0;            ///< Leaf: triangles tested so far
  NodeRef node = kNoRef;        ///< Inner, Leaf: the node visited; Backtrack: the target
  NodeRef walk_last = kNoRef;   ///< Parent: the inner node the climb ends in (its child refs are read)
  uint32_t hash_d = 0, hash_t = 0;  ///< Backtrack (hash): D and T indices of the lookup
  uint32_t stack_index = 0;     ///< Backtrack (stack): entry popped; after a push: entry written
  OpKind op = OpKind::None;
  Source src = Source::Hash;    ///< Backtrack: how the target is found (from the trace, checked)
  uint8_t distance = 0;         ///< Backtrack: levels up
  uint8_t box_hits = 0;         ///< Inner: hit0 | hit1 << 1
  Where where = Where::Free;
  bool spill_write = false;     ///< a push beyond the on-chip stack still has to be written
  bool stop = false;            ///< Leaf: an any-hit ray found its hit; it ends after this leaf

  // Registers, updated from the events exactly as the core updates them.
  uint64_t key = 1, trail = 0;
  uint64_t post_key = 0;        ///< postponed-node register: key of the node held
  uint64_t pad_key = 0;         ///< key of the last fetched inner node; its padding holds the uncle links
  uint32_t sp = 0, max_sp = 0;  ///< stack depth, deepest so far
  uint32_t level = 0;           ///< stack method: level of the current node (distances of pops)
  uint32_t hit_tri = kNoTri;    ///< hit record: the last triangle that hit
  bool post_valid = false;
  bool synced = true;           ///< false while a resumed ray's start key is not known yet
  bool leaf_hit = false;        ///< the current leaf had a hit (tmask culls after it)
};

}  // namespace ts::rtl
