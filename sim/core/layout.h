#pragma once
// The keyed node layout that the traversal core, the CUDA kernels, the trace
// fingerprints and the unit model all read (STYLE.md item 3). Plain data with
// explicit sizes; every array is indexed by 32-bit references.
#include <cstdint>
#include <type_traits>

#include "core/platform.h"
#include "core/vec.h"

namespace ts {

/// A reference to a node: >= 0 is the index of an inner node in `nodes`;
/// < 0 is a leaf, ~ref being its index in `leaves`. kNoRef means "none"
/// (the root's sibling, for example).
using NodeRef = int32_t;
inline constexpr NodeRef kNoRef = INT32_MIN;
TS_HD TS_INLINE bool is_leaf(NodeRef r) { return r < 0; }
TS_HD TS_INLINE uint32_t leaf_index(NodeRef r) { return static_cast<uint32_t>(~r); }
TS_HD TS_INLINE NodeRef leaf_ref(uint32_t leaf) { return ~static_cast<NodeRef>(leaf); }

/// Two-child inner node, 64 bytes: the Aila-Laine layout (child boxes as
/// xy / xy / zz float4 words, then the child references) with the 8 free bytes
/// holding the uncle and grand-uncle references.
///
/// Which uncle: this node N has heap key k and holds the boxes of its children
/// 2k and 2k+1. Seen from those children, N's sibling (key k^1) is their uncle
/// and N's parent's sibling (key (k>>1)^1) their grand uncle. So backtracking
/// from a leaf child of N by 1 or 2 levels, or from N itself (no child hit) by
/// 0 or 1 levels, finds its target here without a hash lookup.
struct alignas(64) Node {
  float c0_lo_x, c0_hi_x, c0_lo_y, c0_hi_y;  // 16 bytes: child 0 box, x and y
  float c1_lo_x, c1_hi_x, c1_lo_y, c1_hi_y;  // 16 bytes: child 1 box, x and y
  float c0_lo_z, c0_hi_z, c1_lo_z, c1_hi_z;  // 16 bytes: both child boxes, z
  NodeRef child[2];                           //  8 bytes: key 2k (left), 2k+1 (right)
  NodeRef uncle;                              //  4 bytes: node of key k^1, or kNoRef
  NodeRef grand_uncle;                        //  4 bytes: node of key (k>>1)^1, or kNoRef

  TS_HD Aabb child_box(int c) const {
    Aabb b;
    if (c == 0) {
      b.lo = {c0_lo_x, c0_lo_y, c0_lo_z};
      b.hi = {c0_hi_x, c0_hi_y, c0_hi_z};
    } else {
      b.lo = {c1_lo_x, c1_lo_y, c1_lo_z};
      b.hi = {c1_hi_x, c1_hi_y, c1_hi_z};
    }
    return b;
  }
  void set_child_box(int c, const Aabb& b) {
    if (c == 0) {
      c0_lo_x = b.lo.x; c0_hi_x = b.hi.x; c0_lo_y = b.lo.y; c0_hi_y = b.hi.y;
      c0_lo_z = b.lo.z; c0_hi_z = b.hi.z;
    } else {
      c1_lo_x = b.lo.x; c1_hi_x = b.hi.x; c1_lo_y = b.lo.y; c1_hi_y = b.hi.y;
      c1_lo_z = b.lo.z; c1_hi_z = b.hi.z;
    }
  }
};
static_assert(sizeof(Node) == 64);
static_assert(std::is_trivially_copyable_v<Node>);

/// A leaf: a range of consecutive triangles in `tris`.
struct Leaf {
  uint32_t first;  // 4 bytes: index of the first triangle
  uint32_t count;  // 4 bytes: number of triangles (>= 1)
};
static_assert(sizeof(Leaf) == 8);

/// A triangle as a GPU kernel reads it: three float4 words, 48 bytes.
/// `prim` is the index of the triangle in the source scene (and in Embree's
/// reference geometry), so results compare by primitive.
struct alignas(16) Tri {
  Vec3 v0;        // 12 bytes
  uint32_t prim;  //  4 bytes: source triangle index
  Vec3 v1;        // 12 bytes
  uint32_t pad1;  //  4 bytes
  Vec3 v2;        // 12 bytes
  uint32_t pad2;  //  4 bytes
};
static_assert(sizeof(Tri) == 48);
static_assert(std::is_trivially_copyable_v<Tri>);

/// Byte sizes the unit model and the trace fingerprint use for addresses.
inline constexpr uint32_t kNodeBytes = sizeof(Node);
inline constexpr uint32_t kLeafBytes = sizeof(Leaf);
inline constexpr uint32_t kTriBytes = sizeof(Tri);

}  // namespace ts
