#pragma once
// Hand-built hard cases: trees of an exact depth, and key sets that stress
// the hash construction. Used by the atlas and the tests.
#include <cstdint>
#include <vector>

#include "bvh/bvh.h"
#include "rays/rays.h"
#include "scene/scene.h"

namespace ts {

struct HardTree {
  Scene scene;
  Bvh bvh;
};

/// A "caterpillar" of exactly `depth` levels (1..1000): spine node l holds
/// leaf l (triangle l, x in [l, l+0.9]) as child 0 and the rest of the spine
/// as child 1. Triangle i is (i,0,0), (i+0.9,0,0), (i,0.9,0.9).
HardTree caterpillar(uint32_t depth);

/// Rays for a caterpillar: one along -x through every box (near child is the
/// spine, so a stack grows to `depth` entries; it hits no triangle, being
/// parallel to them), and one along -z onto each triangle.
RayBatch caterpillar_rays(uint32_t depth, RayType type);

/// Keys of a complete binary tree with 2^levels leaves (1 .. 2^(levels+1)-1).
std::vector<uint64_t> complete_tree_keys(uint32_t levels);
/// Keys of a caterpillar of `depth` levels (depth <= 63).
std::vector<uint64_t> caterpillar_keys(uint32_t depth);

}  // namespace ts
