#pragma once
// The traversal core: written once, compiled for the host (golden model,
// capture) and with nvcc (cuda/). No heap, no exceptions, no virtual calls.
// Tracing and counting attach through a hooks object whose empty methods cost
// nothing (STYLE.md item 2; see NullHooks for the contract).
//
// Bit trail (DESIGN.md): descending into a child, key = key<<1 | went_right and
// trail = trail<<1 | both_children_hit. Backtracking: done if trail == 0, else
// n = ctz(trail), trail = (trail>>n) ^ 1, key = (key>>n) ^ 1, and the node of
// `key` is found by the method: hash map (Hash), descent from the root
// (Restart) or parent links (Parent). All trail methods and the stack visit
// the same leaves in the same order (near child first: the one with the
// smaller entry distance, child 0 on a tie) unless tmask culls.
#include <cstdint>

#include "core/hash_view.h"
#include "core/layout.h"
#include "core/methods.h"
#include "core/platform.h"
#include "core/ray.h"

namespace ts {

/// Everything the core reads, as raw spans (valid on host or device).
struct SceneView {
  const Node* nodes = nullptr;
  const Leaf* leaves = nullptr;
  const Tri* tris = nullptr;
  const NodeRef* node_parent = nullptr;  ///< Parent method: parent of each inner node
  const NodeRef* leaf_parent = nullptr;  ///< Parent method: parent of each leaf
  uint32_t node_count = 0, leaf_count = 0, tri_count = 0;
  NodeRef root = kNoRef;
  uint32_t depth = 0;
  HashView hash;
};

struct TraversalParams {
  Method method = Method::Hash;
  uint32_t blocks = 0;  ///< Block bits; used by the Hash method only
  bool any_hit = false;
};

/// Where a paused ray goes on (block `resume`): the node to continue in, its
/// key, the trail, and (for a leaf) the first triangle still to test.
struct ResumePoint {
  NodeRef node = kNoRef;
  uint64_t key = 0;
  uint64_t trail = 0;
  uint32_t next_tri = 0;
  bool valid = false;
};

/// Builds the resume point for a ray whose origin or direction changed: start
/// in `leaf` (of key `key`), and mark every level above it as postponed.
TS_HD TS_INLINE ResumePoint resume_new_ray(NodeRef leaf, uint64_t key) {
  ResumePoint r;
  const uint32_t level = log2_floor64(key);
  r.node = leaf;
  r.key = key;
  r.trail = level == 0 ? 0 : (level >= 64 ? ~0ull : ((1ull << level) - 1));
  r.next_tri = 0;
  r.valid = leaf != kNoRef && key != 0;
  return r;
}

/// The hooks contract. Every call happens in traversal order; arguments are
/// what the unit would see. A hooks type must provide all of these.
struct NullHooks {
  /// Whether the stack method must track keys and levels for this hooks
  /// type (backtrack distances, Hit::leaf_key). NullHooks does not, so the
  /// timing kernels hold only the 64-entry stack of references.
  static constexpr bool kTracksKeys = false;
  /// An inner node (64 bytes at nodes[ref]) is fetched for its child boxes.
  TS_HD void node_fetch(NodeRef, uint64_t /*key*/) {}
  /// The two child boxes were tested; hit0/hit1 their outcomes.
  TS_HD void box_test(NodeRef, bool /*hit0*/, bool /*hit1*/) {}
  /// Right after box_test: each child box's entry and exit distance as the
  /// slab test computed them (exit already clamped to the closest hit so far);
  /// a box is hit when near <= far. For the ray explainer; recorders that keep
  /// only the hit bits leave it empty.
  TS_HD void box_intervals(NodeRef, float /*near0*/, float /*far0*/, float /*near1*/, float /*far1*/) {}
  /// Descent into child `child` (0 left, 1 right) of the last fetched node;
  /// `postponed` when the other child was hit too and goes on the trail/stack.
  TS_HD void descend(NodeRef /*to*/, int /*child*/, bool /*postponed*/) {}
  /// A leaf is entered (its 8-byte record read); triangles first..first+count.
  TS_HD void leaf(NodeRef, uint32_t /*first*/, uint32_t /*count*/) {}
  /// One triangle tested; hit when it became the new closest (or any) hit.
  TS_HD void tri_test(uint32_t /*tri*/, bool /*hit*/) {}
  /// A backtrack by `distance` levels (0 sibling, 1 uncle, ...) to `target`
  /// of key `key`, found through `src` (for stack pops too).
  TS_HD void backtrack(uint32_t /*distance*/, Source /*src*/, NodeRef /*target*/, uint64_t /*key*/) {}
  /// Hash lookup reads: D[d_index], then T[t_index].
  TS_HD void hash_read(uint32_t /*d_index*/, uint32_t /*t_index*/) {}
  /// Restart descent fetched inner node `ref`.
  TS_HD void restart_fetch(NodeRef) {}
  /// Parent method read the parent link of `from`, arriving at inner node `to`.
  TS_HD void parent_step(NodeRef /*from*/, NodeRef /*to*/) {}
  /// Stack push/pop, with the depth after the operation.
  TS_HD void stack_op(bool /*push*/, uint32_t /*depth*/) {}
  /// tmask cleared postponed levels after a hit (bits removed from the trail).
  TS_HD void tmask_cull(uint64_t /*removed_bits*/) {}
};

namespace detail {

template <class H, class = void>
struct TracksKeys {
  static constexpr bool value = true;
};
template <class H>
struct TracksKeys<H, decltype(void(H::kTracksKeys))> {
  static constexpr bool value = H::kTracksKeys;
};

struct BoxPair {
  bool hit0, hit1;
  float n0, n1, f0, f1;
};

TS_HD TS_INLINE BoxPair test_children(const RayPre& p, const Node& nd, float tmax) {
  BoxPair b;
  b.hit0 = box_test(p, nd.child_box(0), tmax, &b.n0, &b.f0);
  b.hit1 = box_test(p, nd.child_box(1), tmax, &b.n1, &b.f1);
  return b;
}

/// Tests the triangles of a leaf from `from` on; returns true when any-hit
/// should stop. Updates hit and tmax.
template <class H>
TS_HD TS_INLINE bool leaf_tris(const SceneView& s, const Ray& ray, const RayPre& p, const Leaf& lf, uint32_t from,
                               NodeRef ref, uint64_t key, bool any_hit, Hit& hit, float& tmax, H& hooks, bool& found,
                               uint32_t& stop_at) {
  for (uint32_t i = from; i < lf.count; ++i) {
    const uint32_t ti = lf.first + i;
    float t, u, v;
    const bool h = tri_test(p, ray, s.tris[ti], tmax, &t, &u, &v);
    hooks.tri_test(ti, h);
    if (h) {
      tmax = t;
      hit.t = t;
      hit.u = u;
      hit.v = v;
      hit.prim = s.tris[ti].prim;
      hit.leaf = ref;
      hit.leaf_key = key;
      found = true;
      if (any_hit) {
        stop_at = i + 1;
        return true;
      }
    }
  }
  return false;
}

}  // namespace detail

/// Traverses one ray. For any-hit rays with `pause` non-null, the state to
/// resume from is written there on a hit (continuing finds the next hit).
/// `start` (block resume) continues from a ResumePoint instead of the root.
template <class H>
TS_HD Hit traverse(const SceneView& s, const Ray& ray, const TraversalParams& prm, H& hooks,
                   const ResumePoint* start = nullptr, ResumePoint* pause = nullptr) {
  Hit hit;
  hit.t = ray.tmax;
  const RayPre p = precompute(ray);
  float tmax = ray.tmax;
  const bool any_hit = prm.any_hit;

  if (prm.method == Method::Stack) {
    constexpr bool kKeys = detail::TracksKeys<H>::value;
    NodeRef stack[kStackEntries];
    uint32_t sp = 0;
    NodeRef node = s.root;
    // Keys and levels serve the hooks (distances) and Hit::leaf_key only;
    // the stack itself needs neither, and without them they compile away.
    uint64_t key = kKeys ? 1 : 0;
    uint32_t level = 0;
    uint64_t key_stack[kKeys ? kStackEntries : 1];
    uint16_t level_stack[kKeys ? kStackEntries : 1];
    for (;;) {
      if (!is_leaf(node)) {
        const Node& nd = s.nodes[node];
        hooks.node_fetch(node, key);
        const detail::BoxPair b = detail::test_children(p, nd, tmax);
        hooks.box_test(node, b.hit0, b.hit1);
        hooks.box_intervals(node, b.n0, b.f0, b.n1, b.f1);
        if (b.hit0 || b.hit1) {
          int near = b.hit0 ? 0 : 1;
          const bool both = b.hit0 && b.hit1;
          if (both) {
            near = b.n1 < b.n0 ? 1 : 0;
            if (sp == kStackEntries) {
              hit.status = kStatusStackOverflow;
              return hit;
            }
            if constexpr (kKeys) {
              key_stack[sp] = (key << 1) | static_cast<uint64_t>(1 - near);
              level_stack[sp] = static_cast<uint16_t>(level + 1);
            }
            stack[sp++] = nd.child[1 - near];
            hooks.stack_op(true, sp);
          }
          hooks.descend(nd.child[near], near, both);
          node = nd.child[near];
          if constexpr (kKeys) {
            key = (key << 1) | static_cast<uint64_t>(near);
            ++level;
          }
          continue;
        }
      } else {
        const Leaf& lf = s.leaves[leaf_index(node)];
        hooks.leaf(node, lf.first, lf.count);
        bool found = false;
        uint32_t stop_at = 0;
        if (detail::leaf_tris(s, ray, p, lf, 0, node, key, any_hit, hit, tmax, hooks, found, stop_at)) return hit;
      }
      if (sp == 0) return hit;
      node = stack[--sp];
      uint32_t distance = 0;
      if constexpr (kKeys) {
        // As for the trail methods: the popped node is the sibling of the
        // ancestor `distance` levels above the current node.
        key = key_stack[sp];
        distance = level - level_stack[sp];
        level = level_stack[sp];
      }
      hooks.stack_op(false, sp);
      hooks.backtrack(distance, Source::Stack, node, key);
    }
  }

  // Trail methods.
  const bool hash_m = prm.method == Method::Hash;
  const uint32_t blocks = hash_m ? prm.blocks : 0u;
  const bool use_post = (blocks & kBlockPostponed) != 0;
  const bool use_uncle = (blocks & kBlockUncle) != 0;
  const bool use_gu = (blocks & kBlockGrandUncle) != 0;
  const bool use_tmask = (blocks & kBlockTMask) != 0 && !any_hit;

  NodeRef node = s.root;
  uint64_t key = 1, trail = 0, mask = 0;
  uint32_t first_tri = 0;
  // Postponed-node register (ref and its key).
  NodeRef post_ref = kNoRef;
  uint64_t post_key = 0;
  bool post_valid = false;
  // Padding of the last fetched inner node: its key, uncle and grand uncle.
  uint64_t pad_key = 0;
  NodeRef pad_uncle = kNoRef, pad_gu = kNoRef;
  if (start && start->valid) {
    node = start->node;
    key = start->key;
    trail = start->trail;
    mask = ~0ull;
    first_tri = start->next_tri;
  }
  for (;;) {
    bool backtrack = true;
    if (!is_leaf(node)) {
      const Node& nd = s.nodes[node];
      hooks.node_fetch(node, key);
      pad_key = key;
      pad_uncle = nd.uncle;
      pad_gu = nd.grand_uncle;
      const detail::BoxPair b = detail::test_children(p, nd, tmax);
      hooks.box_test(node, b.hit0, b.hit1);
      hooks.box_intervals(node, b.n0, b.f0, b.n1, b.f1);
      if (b.hit0 || b.hit1) {
        const bool both = b.hit0 && b.hit1;
        int near = b.hit0 ? 0 : 1;
        if (both) near = b.n1 < b.n0 ? 1 : 0;
        trail = (trail << 1) | (both ? 1u : 0u);
        key = (key << 1) | static_cast<uint64_t>(near);
        if (use_tmask) {
          // One where the postponed (far) child's interval overlaps the near
          // child's; zero where it starts after the near one ends. The far
          // entry distance is shrunk by the same relative bound as exits are
          // grown, so rounding never discards a level that overlaps.
          bool overlap = true;
          if (both) {
            const float fn = near == 0 ? b.f0 : b.f1;
            const float nf = near == 0 ? b.n1 : b.n0;
            overlap = nf * (2.0f - kFarScale) <= fn;
          }
          mask = (mask << 1) | (overlap ? 1u : 0u);
        }
        if (both) {
          post_ref = nd.child[1 - near];
          post_key = key ^ 1;
          post_valid = true;
        }
        hooks.descend(nd.child[near], near, both);
        node = nd.child[near];
        first_tri = 0;
        backtrack = false;
      }
    } else {
      const Leaf& lf = s.leaves[leaf_index(node)];
      if (first_tri == 0) hooks.leaf(node, lf.first, lf.count);
      bool found = false;
      uint32_t stop_at = 0;
      const bool stop = detail::leaf_tris(s, ray, p, lf, first_tri, node, key, any_hit, hit, tmax, hooks, found, stop_at);
      first_tri = 0;
      if (stop) {
        if (pause) {
          pause->node = node;
          pause->key = key;
          pause->trail = trail;
          pause->next_tri = stop_at;
          pause->valid = true;
        }
        return hit;
      }
      if (found && use_tmask) {
        const uint64_t cut = trail & ~mask;
        if (cut) {
          trail &= mask;
          hooks.tmask_cull(cut);
        }
      }
    }
    if (!backtrack) continue;
    if (trail == 0) {
      if (pause) pause->valid = false;
      return hit;
    }
    const uint32_t n = ctz64(trail);
    trail = (trail >> n) ^ 1u;
    mask >>= n;
    const NodeRef from = node;
    key = (key >> n) ^ 1u;
    NodeRef target = kNoRef;
    Source src;
    if (use_post && post_valid && post_key == key) {
      target = post_ref;
      src = Source::Postponed;
      post_valid = false;
    } else if (use_uncle && pad_uncle != kNoRef && key == (pad_key ^ 1u)) {
      target = pad_uncle;
      src = Source::Uncle;
    } else if (use_gu && pad_gu != kNoRef && key == ((pad_key >> 1) ^ 1u)) {
      target = pad_gu;
      src = Source::GrandUncle;
    } else if (hash_m) {
      uint32_t di, ti;
      target = hash_lookup(s.hash, key, &di, &ti);
      hooks.hash_read(di, ti);
      src = Source::Hash;
    } else if (prm.method == Method::Restart) {
      // Descend from the root along the bits of the target key.
      const uint32_t level = log2_floor64(key);
      NodeRef r = s.root;
      for (int i = static_cast<int>(level) - 1; i >= 0; --i) {
        if (is_leaf(r)) {
          hit.status = kStatusBadTree;
          return hit;
        }
        hooks.restart_fetch(r);
        r = s.nodes[r].child[(key >> i) & 1u];
      }
      target = r;
      src = Source::Restart;
    } else {
      // Climb n+1 parent links from the current node, then take the other
      // child of the node reached: no key needed, the refs tell the side.
      NodeRef below = from;
      NodeRef up = kNoRef;
      for (uint32_t i = 0; i <= n; ++i) {
        up = is_leaf(below) ? s.leaf_parent[leaf_index(below)] : s.node_parent[below];
        if (up == kNoRef) {
          hit.status = kStatusBadTree;
          return hit;
        }
        hooks.parent_step(below, up);
        if (i < n) below = up;
      }
      const Node& pn = s.nodes[up];
      target = pn.child[0] == below ? pn.child[1] : pn.child[0];
      src = Source::Parent;
    }
    if (post_valid && post_key == key) post_valid = false;  // consumed whichever way it was found
    hooks.backtrack(n, src, target, key);
    node = target;
    first_tri = 0;
  }
}

}  // namespace ts
