#include "rtl_model/check/functional_check.h"

#include <fmt/format.h>

#include "core/error.h"
#include "core/platform.h"
#include "golden/stats.h"
#include "rtl_model/common/queue.h"

namespace ts::rtl {

const char* event_kind_name(uint8_t kind) {
  switch (static_cast<EventKind>(kind)) {
    case EventKind::NodeFetch: return "NodeFetch";
    case EventKind::BoxTest: return "BoxTest";
    case EventKind::Descend: return "Descend";
    case EventKind::Leaf: return "Leaf";
    case EventKind::TriTest: return "TriTest";
    case EventKind::Backtrack: return "Backtrack";
    case EventKind::HashRead: return "HashRead";
    case EventKind::RestartFetch: return "RestartFetch";
    case EventKind::ParentStep: return "ParentStep";
    case EventKind::StackOp: return "StackOp";
    case EventKind::TMaskCull: return "TMaskCull";
  }
  return "unknown";
}

namespace {
std::string ref_text(NodeRef r) {
  if (r == kNoRef) return "none";
  return is_leaf(r) ? fmt::format("leaf {}", leaf_index(r)) : fmt::format("node {}", r);
}
}  // namespace

std::string event_text(const Event& e) {
  switch (static_cast<EventKind>(e.kind)) {
    case EventKind::NodeFetch: return fmt::format("NodeFetch {} key {}", ref_text(e.ref), e.u64);
    case EventKind::BoxTest: return fmt::format("BoxTest {} hit0 {} hit1 {}", ref_text(e.ref), e.a & 1, (e.a >> 1) & 1);
    case EventKind::Descend:
      return fmt::format("Descend to {} child {}{}", ref_text(e.ref), e.a & 1, (e.a & 2) ? " postponing the other" : "");
    case EventKind::Leaf:
      return fmt::format("Leaf {} triangles {}+{}", ref_text(e.ref), e.u64 & 0xffffffffu, e.u64 >> 32);
    case EventKind::TriTest: return fmt::format("TriTest triangle {} {}", e.ref, e.a ? "hit" : "miss");
    case EventKind::Backtrack:
      return fmt::format("Backtrack distance {} via {} to {} key {}", e.a,
                         e.b < kSourceCount ? source_name(static_cast<Source>(e.b)) : "?", ref_text(e.ref), e.u64);
    case EventKind::HashRead: return fmt::format("HashRead D[{}] T[{}]", e.ref, e.u64);
    case EventKind::RestartFetch: return fmt::format("RestartFetch {}", ref_text(e.ref));
    case EventKind::ParentStep:
      return fmt::format("ParentStep from {} to {}", ref_text(e.ref), ref_text(static_cast<NodeRef>(static_cast<uint32_t>(e.u64))));
    case EventKind::StackOp: return fmt::format("StackOp {} depth {}", e.a ? "push" : "pop", e.ref);
    case EventKind::TMaskCull: return fmt::format("TMaskCull bits {:#x}", e.u64);
  }
  return fmt::format("event of unknown kind {}", e.kind);
}

FunctionalCheck::FunctionalCheck(const TraceInfo& t, const RegisterWidths& w, uint32_t slots, uint32_t onchip,
                                 std::span<const uint32_t> tri_prim)
    : t_(t), w_(w), onchip_(onchip), tri_prim_(tri_prim) {
  const bool hash = t.method == Method::Hash;
  use_post_ = hash && (t.blocks & kBlockPostponed);
  use_uncle_ = hash && (t.blocks & kBlockUncle);
  use_gu_ = hash && (t.blocks & kBlockGrandUncle);
  use_tmask_ = hash && (t.blocks & kBlockTMask) && !t.any_hit;
  if (t.method == Method::Stack) {
    key_stack_.assign(std::size_t(slots) * kStackEntries, 0);
    level_stack_.assign(std::size_t(slots) * kStackEntries, 0);
  }
}

void FunctionalCheck::fail(const Slot& s, SlotId id, const Event* ev, uint32_t at, const std::string& what) const {
  std::string where = at < s.ev_count ? fmt::format("event {} ({})", at, event_text(ev[at]))
                                      : fmt::format("after its last event ({} events)", s.ev_count);
  throw UserError(fmt::format("trace check failed: ray {} (slot {}), {}: {}", s.ray, id, where, what));
}

void FunctionalCheck::fail_expected(const Slot& s, SlotId id, const Event* ev, EventKind k, const char* context) const {
  if (s.ev >= s.ev_count)
    fail(s, id, ev, s.ev, fmt::format("expected a {} event ({}), but the ray's events end", event_kind_name(uint8_t(k)), context));
  fail(s, id, ev, s.ev, fmt::format("expected a {} event ({})", event_kind_name(uint8_t(k)), context));
}

OpKind FunctionalCheck::begin(SlotId id, Slot& s, const Event* ev) {
  s.ev = 0;
  s.key = 1;
  s.trail = 0;
  s.post_valid = false;
  s.post_key = 0;
  s.pad_key = 0;
  s.sp = s.max_sp = 0;
  s.level = 0;
  s.hit_tri = kNoTri;
  s.synced = true;
  s.leaf_hit = false;
  s.stop = false;
  s.spill_write = false;
  s.op = OpKind::None;
  ++c_.rays;
  if (s.ev_count == 0) {
    if (s.rec_status != kStatusOk) return finish(id, s, ev);
    fail(s, id, ev, 0, "the ray has no events; every traversal fetches the root");
  }
  const Event& e = ev[0];
  if (e.kind == static_cast<uint8_t>(EventKind::Leaf) && t_.resume) {
    // A resumed ray starts in the primary hit's leaf, whose key the trace
    // does not give; the first backtrack tells it (resume_new_ray: every
    // level above is postponed, so that backtrack is to the sibling).
    s.synced = false;
    return visit(id, s, ev, e.ref, "the ray's start");
  }
  return visit(id, s, ev, root_, "the root");
}

OpKind FunctionalCheck::visit(SlotId id, Slot& s, const Event* ev, NodeRef expect, const char* why) {
  if (s.ev >= s.ev_count) {
    if (s.rec_status != kStatusOk) return finish(id, s, ev);
    fail(s, id, ev, s.ev, fmt::format("expected the fetch of {} ({}), but the ray's events end", ref_text(expect), why));
  }
  const Event& e = ev[s.ev];
  if (e.kind == static_cast<uint8_t>(EventKind::NodeFetch)) {
    if (e.ref < 0 || static_cast<uint32_t>(e.ref) >= t_.inner_nodes)
      fail(s, id, ev, s.ev, fmt::format("inner node {} is outside the trace's {} inner nodes", e.ref, t_.inner_nodes));
    if (expect != kNoRef && e.ref != expect)
      fail(s, id, ev, s.ev, fmt::format("the unit fetches {} next ({}), but the trace fetches {}", ref_text(expect), why, ref_text(e.ref)));
    if (!s.synced) fail(s, id, ev, s.ev, "a resumed ray fetches an inner node before its first backtrack");
    if (s.op == OpKind::None && expect == kNoRef) {
      if (e.u64 != 1) fail(s, id, ev, s.ev, fmt::format("a ray starts at the root, key 1, not key {}", e.u64));
      root_ = e.ref;
    }
    // Keys are the core's and the unit's only for trees a 64-bit key holds.
    if (t_.depth < 64 && e.u64 != s.key)
      fail(s, id, ev, s.ev, fmt::format("the fetch is for key {}, but the key register holds {}", e.u64, s.key));
    s.node = e.ref;
    s.pad_key = s.key;
    ++s.ev;
    const Event& b = expect_event(s, id, ev, EventKind::BoxTest, "the child boxes of the node just fetched");
    if (b.ref != s.node) fail(s, id, ev, s.ev, fmt::format("the box test is of {}, not of the node fetched, {}", ref_text(b.ref), ref_text(s.node)));
    s.box_hits = b.a & 3;
    ++s.ev;
    ++c_.node_fetches;
    s.op = OpKind::Inner;
    return OpKind::Inner;
  }
  if (e.kind == static_cast<uint8_t>(EventKind::Leaf)) {
    if (!is_leaf(e.ref) || e.ref == kNoRef || leaf_index(e.ref) >= t_.leaves)
      fail(s, id, ev, s.ev, fmt::format("{} is not one of the trace's {} leaves", ref_text(e.ref), t_.leaves));
    if (expect != kNoRef && e.ref != expect)
      fail(s, id, ev, s.ev, fmt::format("the unit visits {} next ({}), but the trace visits {}", ref_text(expect), why, ref_text(e.ref)));
    if (s.op == OpKind::None && expect == kNoRef && !t_.resume) root_ = e.ref;  // a tree that is one leaf
    const uint32_t first = static_cast<uint32_t>(e.u64), count = static_cast<uint32_t>(e.u64 >> 32);
    if (count == 0 || uint64_t(first) + count > t_.triangles)
      fail(s, id, ev, s.ev, fmt::format("triangles {}+{} are outside the trace's {} triangles", first, count, t_.triangles));
    s.node = e.ref;
    ++s.ev;
    s.op_ev = s.ev;
    s.leaf_hit = false;
    s.stop = false;
    uint32_t n = 0;
    while (s.ev < s.ev_count && ev[s.ev].kind == static_cast<uint8_t>(EventKind::TriTest)) {
      const Event& tt = ev[s.ev];
      if (n >= count || static_cast<uint32_t>(tt.ref) != first + n)
        fail(s, id, ev, s.ev, fmt::format("the leaf's triangles are tested in order from {}: expected triangle {}", first, first + n));
      ++n;
      ++s.ev;
      if (tt.a) {
        s.hit_tri = static_cast<uint32_t>(tt.ref);
        s.leaf_hit = true;
        ++c_.tri_hits;
        if (t_.any_hit) {
          s.stop = true;  // the first hit ends an any-hit ray
          break;
        }
      }
    }
    if (!s.stop && n != count && s.rec_status == kStatusOk)
      fail(s, id, ev, s.ev, fmt::format("the leaf holds {} triangles but {} were tested", count, n));
    s.op_n = n;
    ++c_.leaves;
    c_.tri_tests += n;
    s.op = OpKind::Leaf;
    return OpKind::Leaf;
  }
  if (s.rec_status != kStatusOk) return finish(id, s, ev);
  fail(s, id, ev, s.ev, fmt::format("expected the fetch of {} ({})", ref_text(expect), why));
}

OpKind FunctionalCheck::next(SlotId id, Slot& s, const Event* ev) {
  switch (s.op) {
    case OpKind::Inner: {
      if (s.box_hits == 0) return backtrack_or_end(id, s, ev);
      const bool both = s.box_hits == 3;
      bool pushed = false;
      if (t_.method == Method::Stack && both) {
        if (s.ev >= s.ev_count && s.rec_status != kStatusOk) return finish(id, s, ev);  // stack overflow
        const Event& p = expect_event(s, id, ev, EventKind::StackOp, "both children were hit: the far one is pushed");
        if (p.a != 1 || static_cast<uint32_t>(p.ref) != s.sp + 1)
          fail(s, id, ev, s.ev, fmt::format("expected a push to depth {}", s.sp + 1));
        if (s.sp + 1 > kStackEntries) fail(s, id, ev, s.ev, fmt::format("the stack holds {} entries", kStackEntries));
        ++s.ev;
        pushed = true;
      }
      const Event& d = expect_event(s, id, ev, EventKind::Descend, "a child box was hit");
      const int child = d.a & 1;
      const bool postponed = (d.a & 2) != 0;
      if (postponed != both)
        fail(s, id, ev, s.ev, both ? "both child boxes were hit, so the other child must be postponed"
                                   : "only one child box was hit, so nothing can be postponed");
      if (!((s.box_hits >> child) & 1)) fail(s, id, ev, s.ev, fmt::format("child {}'s box was not hit", child));
      ++s.ev;
      ++c_.descends;
      if (t_.method == Method::Stack) {
        if (pushed) {
          key_stack_[std::size_t(id) * kStackEntries + s.sp] = (s.key << 1) | static_cast<uint64_t>(1 - child);
          level_stack_[std::size_t(id) * kStackEntries + s.sp] = static_cast<uint16_t>(s.level + 1);
          s.stack_index = s.sp;
          ++s.sp;
          if (s.sp > s.max_sp) s.max_sp = s.sp;
          ++c_.stack_pushes;
          if (s.stack_index >= onchip_) {
            s.spill_write = true;
            ++c_.stack_spill_writes;
          }
        }
        s.key = (s.key << 1) | static_cast<uint64_t>(child);
        ++s.level;
      } else {
        if (log2_floor64(s.key) + 1 > t_.depth && t_.depth < 64)
          fail(s, id, ev, s.ev - 1, fmt::format("the descent goes below the tree depth {} of the trace header", t_.depth));
        // Without branches on `both` (trace data the host mispredicts).
        s.trail = (s.trail << 1) | static_cast<uint64_t>(both);
        s.key = (s.key << 1) | static_cast<uint64_t>(child);
        s.post_key = mask_select(both, s.key ^ 1u, s.post_key);
        s.post_valid = s.post_valid | both;
      }
      return visit(id, s, ev, d.ref, "the child the Descend entered");
    }
    case OpKind::Leaf: {
      if (s.stop) {
        if (s.ev != s.ev_count)
          fail(s, id, ev, s.ev, "an any-hit ray ends at its first hit, but the events go on");
        return finish(id, s, ev);
      }
      if (s.ev < s.ev_count && ev[s.ev].kind == static_cast<uint8_t>(EventKind::TMaskCull)) {
        const uint64_t bits = ev[s.ev].u64;
        if (!use_tmask_) fail(s, id, ev, s.ev, "a t-interval cull, but block tmask is off for this trace");
        if (!s.synced) fail(s, id, ev, s.ev, "a t-interval cull before a resumed ray's first backtrack");
        if (!s.leaf_hit) fail(s, id, ev, s.ev, "a t-interval cull after a leaf without a hit");
        if (bits == 0 || (bits & ~s.trail))
          fail(s, id, ev, s.ev, fmt::format("the cull removes bits {:#x} that the trail {:#x} does not hold", bits, s.trail));
        s.trail &= ~bits;
        ++c_.tmask_culls;
        c_.tmask_culled_levels += static_cast<uint64_t>(__builtin_popcountll(bits));
        ++s.ev;
      }
      return backtrack_or_end(id, s, ev);
    }
    case OpKind::Backtrack:
      return visit(id, s, ev, s.node, "the backtrack's target");
    default:
      TS_PANIC("FunctionalCheck::next on a slot without an operation");
  }
}

OpKind FunctionalCheck::finish(SlotId id, Slot& s, const Event* ev) {
  if (s.rec_status != kStatusOk) {
    // The core stopped early (stack overflow, bad tree): no end state to check.
    ++c_.rays_bad_status;
  } else {
    if (t_.method == Method::Stack) {
      if (s.sp != 0 && !s.stop)
        fail(s, id, ev, s.ev, fmt::format("the events end with {} entries still on the stack", s.sp));
    } else if (s.synced && s.trail != 0 && !s.stop) {
      fail(s, id, ev, s.ev, fmt::format("the events end while the trail {:#x} still holds postponed levels", s.trail));
    }
    const bool hit = s.hit_tri != kNoTri;
    if (hit != (s.rec_prim != kNoHit))
      fail(s, id, ev, s.ev,
           hit ? fmt::format("triangle {} hit, but the ray record says the ray missed", s.hit_tri)
               : fmt::format("no triangle hit, but the ray record has primitive {}", s.rec_prim));
    if (hit && !tri_prim_.empty()) {
      if (s.hit_tri >= tri_prim_.size()) fail(s, id, ev, s.ev, fmt::format("triangle {} has no primitive", s.hit_tri));
      if (tri_prim_[s.hit_tri] != s.rec_prim)
        fail(s, id, ev, s.ev, fmt::format("the last hit is triangle {} (primitive {}), but the ray record has primitive {}",
                                          s.hit_tri, tri_prim_[s.hit_tri], s.rec_prim));
    }
    if (hit) ++c_.rays_hit;
  }
  if (s.max_sp > c_.max_stack) c_.max_stack = s.max_sp;
  c_.stack_sum += s.max_sp;
  s.op = OpKind::Done;
  return OpKind::Done;
}

OpKind FunctionalCheck::backtrack_or_end(SlotId id, Slot& s, const Event* ev) {
  if (s.ev >= s.ev_count) return finish(id, s, ev);
  const NodeRef from = s.node;

  if (t_.method == Method::Stack) {
    const Event& p = expect_event(s, id, ev, EventKind::StackOp, "nothing left to visit here: the stack is popped");
    if (p.a != 0 || s.sp == 0 || static_cast<uint32_t>(p.ref) != s.sp - 1)
      fail(s, id, ev, s.ev, s.sp == 0 ? std::string("the stack is empty, so the ray should end here")
                                      : fmt::format("expected a pop to depth {}", s.sp - 1));
    ++s.ev;
    const Event& b = expect_event(s, id, ev, EventKind::Backtrack, "the pop's target");
    --s.sp;
    const uint64_t key = key_stack_[std::size_t(id) * kStackEntries + s.sp];
    // As for the trail methods: the popped node is the sibling of the
    // ancestor `distance` levels above the current node.
    const uint32_t target_level = level_stack_[std::size_t(id) * kStackEntries + s.sp];
    const uint32_t n = s.level - target_level;
    if (b.b != static_cast<uint16_t>(Source::Stack)) fail(s, id, ev, s.ev, "a stack pop's target comes from the stack");
    if (b.a != (n > 255 ? 255u : n))
      fail(s, id, ev, s.ev, fmt::format("distance {}, but the popped entry is {} level(s) up (level {} to {})", b.a, n,
                                        s.level, target_level));
    if (t_.depth < 64 && b.u64 != key)
      fail(s, id, ev, s.ev, fmt::format("the popped entry holds key {}, not {}", key, b.u64));
    s.level = target_level;
    s.key = key;
    s.stack_index = s.sp;
    s.src = Source::Stack;
    s.distance = static_cast<uint8_t>(n > 255 ? 255 : n);
    s.node = b.ref;
    s.op_ev = s.ev;
    s.op_n = s.sp >= onchip_ ? 1 : 0;  // a spilled entry is read back from memory
    s.step = 0;
    ++s.ev;
    ++c_.stack_pops;
    if (s.op_n) ++c_.stack_spill_reads;
    ++c_.backtracks[n < 3 ? n : 3];
    ++c_.by_source[static_cast<int>(Source::Stack)];
    s.op = OpKind::Backtrack;
    return OpKind::Backtrack;
  }

  // Trail methods. A resumed ray learns its start key from its first backtrack.
  if (!s.synced) {
    uint32_t i = s.ev;
    while (i < s.ev_count && ev[i].kind != static_cast<uint8_t>(EventKind::Backtrack)) ++i;
    if (i == s.ev_count) fail(s, id, ev, s.ev, "a resumed ray's leaf is followed by events that are no backtrack");
    const Event& b = ev[i];
    if (b.a != 0) fail(s, id, ev, i, "a resumed ray postpones every level above its leaf, so it first backtracks to the sibling (distance 0)");
    const uint64_t key0 = b.u64 ^ 1u;
    if (key0 < 2) fail(s, id, ev, i, "a resumed ray's first backtrack cannot reach the root");
    const uint32_t level = log2_floor64(key0);
    s.key = key0;
    s.trail = level >= 64 ? ~0ull : ((1ull << level) - 1);
    s.synced = true;
  }
  if (s.trail == 0)
    fail(s, id, ev, s.ev, "the trail is empty, so the ray should end here, but the events go on");
  const uint32_t n = ctz64(s.trail);
  s.trail = (s.trail >> n) ^ 1u;
  const uint64_t key = (s.key >> n) ^ 1u;
  s.key = key;

  Source want;
  if (use_post_ && s.post_valid && s.post_key == key)
    want = Source::Postponed;
  else if (use_uncle_ && key == (s.pad_key ^ 1u))
    want = Source::Uncle;
  else if (use_gu_ && key == ((s.pad_key >> 1) ^ 1u))
    want = Source::GrandUncle;
  else if (t_.method == Method::Hash)
    want = Source::Hash;
  else if (t_.method == Method::Restart)
    want = Source::Restart;
  else
    want = Source::Parent;

  s.op_ev = s.ev;
  s.op_n = 0;
  s.step = 0;
  s.walk_last = kNoRef;
  if (want == Source::Hash) {
    const Event& h = expect_event(s, id, ev, EventKind::HashRead,
                                  "no register or uncle link holds the target, so the hash map is read");
    if (static_cast<uint32_t>(h.ref) >= t_.d_size || h.u64 >= t_.t_size)
      fail(s, id, ev, s.ev, fmt::format("the hash tables have |D| = {} and |T| = {} entries", t_.d_size, t_.t_size));
    s.hash_d = static_cast<uint32_t>(h.ref);
    s.hash_t = static_cast<uint32_t>(h.u64);
    ++s.ev;
    ++c_.hash_lookups;
  } else if (want == Source::Restart) {
    // Descent from the root along the target key's bits: one fetch per level above it.
    const uint32_t level = log2_floor64(key);
    for (uint32_t i = 0; i < level; ++i) {
      const Event& r = expect_event(s, id, ev, EventKind::RestartFetch, "the restart descent from the root");
      if (r.ref < 0 || static_cast<uint32_t>(r.ref) >= t_.inner_nodes)
        fail(s, id, ev, s.ev, "a restart descent fetches inner nodes only");
      if (i == 0 && root_ != kNoRef && r.ref != root_)
        fail(s, id, ev, s.ev, fmt::format("a restart descent starts at the root, {}", ref_text(root_)));
      ++s.ev;
    }
    s.op_n = level;
    c_.restart_nodes += level;
  } else if (want == Source::Parent) {
    // n + 1 parent links from the current node, then the last parent's child refs.
    NodeRef below = from;
    for (uint32_t i = 0; i <= n; ++i) {
      const Event& p = expect_event(s, id, ev, EventKind::ParentStep, "the climb through parent links");
      const NodeRef to = static_cast<NodeRef>(static_cast<uint32_t>(p.u64));
      if (p.ref != below)
        fail(s, id, ev, s.ev, fmt::format("the climb goes on from {}, not {}", ref_text(below), ref_text(p.ref)));
      if (to < 0 || static_cast<uint32_t>(to) >= t_.inner_nodes)
        fail(s, id, ev, s.ev, "a parent link leads to an inner node");
      below = to;
      ++s.ev;
    }
    s.walk_last = below;
    s.op_n = n + 2;  // n + 1 link reads and the parent node itself
    c_.parent_steps += n + 1;
  }
  const Event& b = expect_event(s, id, ev, EventKind::Backtrack, "the backtrack itself");
  if (b.a != (n > 255 ? 255u : n))
    fail(s, id, ev, s.ev, fmt::format("distance {}, but ctz(trail) = {}", b.a, n));
  if (b.u64 != key && t_.depth < 64)
    fail(s, id, ev, s.ev, fmt::format("key {}, but (key >> {}) ^ 1 = {}", b.u64, n, key));
  if (b.b != static_cast<uint16_t>(want)) {
    std::string why;
    switch (want) {
      case Source::Postponed: why = fmt::format("the postponed-node register holds key {}", key); break;
      case Source::Uncle: why = fmt::format("key {} is the uncle of the last fetched node's children (its key {})", key, s.pad_key); break;
      case Source::GrandUncle: why = fmt::format("key {} is the grand uncle of the last fetched node's children (its key {})", key, s.pad_key); break;
      default:
        why = fmt::format("no register holds key {} (postponed register {}, last fetched node key {})", key,
                          s.post_valid ? fmt::format("key {}", s.post_key) : std::string("empty"), s.pad_key);
    }
    fail(s, id, ev, s.ev, fmt::format("the trace finds the target via {}, but the unit finds it via {}: {}",
                                      b.b < kSourceCount ? source_name(static_cast<Source>(b.b)) : "?",
                                      source_name(want), why));
  }
  if (b.ref == kNoRef || (is_leaf(b.ref) ? leaf_index(b.ref) >= t_.leaves : static_cast<uint32_t>(b.ref) >= t_.inner_nodes))
    fail(s, id, ev, s.ev, "the target is not a node of the trace's tree");
  if (s.post_valid && s.post_key == key) s.post_valid = false;  // consumed, whichever way it was found
  s.src = want;
  s.distance = static_cast<uint8_t>(n > 255 ? 255 : n);
  s.node = b.ref;
  ++s.ev;
  ++c_.backtracks[n < 3 ? n : 3];
  ++c_.by_source[static_cast<int>(want)];
  s.op = OpKind::Backtrack;
  return OpKind::Backtrack;
}

}  // namespace ts::rtl
