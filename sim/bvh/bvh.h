#pragma once
// A binary SAH BVH built by Embree's rtcBuildBVH and laid out for traversal:
// 64-byte keyed nodes (core/layout.h), leaves as triangle ranges, triangles in
// leaf order. Node order is a depth-first walk, left child first, so the same
// scene and options give byte-identical arrays.
#include <cstdint>
#include <string>
#include <vector>

#include "core/layout.h"
#include "core/traverse.h"
#include "scene/scene.h"

namespace ts {

enum class BuildQuality : uint8_t { Low, Medium, High };

struct BuildOptions {
  BuildQuality quality = BuildQuality::Medium;  ///< High adds spatial splits
  uint32_t max_leaf_size = 4;                   ///< triangles per leaf, 1..8
  uint32_t max_depth = 1024;                    ///< Embree's maxDepth
  uint32_t threads = 0;                         ///< build threads; 0: all cores
};

/// Parses "low" / "medium" / "high"; throws UserError otherwise.
BuildQuality parse_quality(const std::string& s);
const char* quality_name(BuildQuality q);

struct Bvh {
  std::vector<Node> nodes;          ///< inner nodes; nodes[0] is the root unless the root is a leaf
  std::vector<Leaf> leaves;
  std::vector<Tri> tris;            ///< in leaf order; with spatial splits a triangle may appear in several leaves
  std::vector<uint64_t> node_keys;  ///< heap key of each inner node
  std::vector<uint64_t> leaf_keys;  ///< heap key of each leaf
  std::vector<NodeRef> node_parent; ///< parent inner node of each inner node (kNoRef for the root)
  std::vector<NodeRef> leaf_parent; ///< parent inner node of each leaf (kNoRef for a root leaf)
  NodeRef root = kNoRef;
  uint32_t depth = 0;               ///< largest leaf level (root is level 0)
  bool keys_valid = true;           ///< false when depth > 63: keys need depth+1 bits; keys are then 0
  Aabb bounds;
  BuildOptions options;
  double build_seconds = 0;         ///< Embree build plus layout conversion
  std::size_t source_triangles = 0;

  std::size_t node_count() const { return nodes.size() + leaves.size(); }
  /// Key of any reference.
  uint64_t key_of(NodeRef r) const { return is_leaf(r) ? leaf_keys[leaf_index(r)] : node_keys[r]; }
};

/// Builds the BVH of `scene`. Throws UserError for options out of range or
/// when Embree fails.
Bvh build_bvh(const Scene& scene, const BuildOptions& options);

/// Fills what follows from the tree's shape: keys, parents, depth,
/// keys_valid, uncle and grand-uncle references, bounds. Needs nodes (children
/// and boxes), leaves, tris and root. build_bvh ends with it; tests that make
/// trees by hand call it too.
void finish_layout(Bvh& bvh);

/// Checks every invariant of the layout and returns the first violation in
/// words, or an empty string: child boxes enclose their subtrees, each leaf
/// range is in bounds, each source triangle is in at least one leaf (exactly
/// one without spatial splits), keys are unique and follow the tree shape,
/// depth is right, parent, uncle and grand-uncle references point at the
/// right nodes.
std::string validate_bvh(const Bvh& bvh);

/// The raw view the traversal core reads, over `bvh`'s arrays and, when
/// given, a hash map's tables (empty hash fields otherwise).
SceneView scene_view(const Bvh& bvh, const HashView* hash);

/// 64-bit FNV-1a over the node, leaf and triangle arrays: the BVH part of a
/// trace fingerprint.
uint64_t fingerprint(const Bvh& bvh);

/// FNV-1a of raw bytes, continued from `h`.
uint64_t fnv1a(const void* data, std::size_t bytes, uint64_t h = 1469598103934665603ull);

}  // namespace ts
