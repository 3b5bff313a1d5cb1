#include "golden/hard_cases.h"

#include <fmt/format.h>

#include <numeric>

#include "core/error.h"

namespace ts {

HardTree caterpillar(uint32_t depth) {
  if (depth < 1 || depth > 1000) throw UserError(fmt::format("caterpillar depth {} out of range 1..1000", depth));
  HardTree h;
  h.scene.name = fmt::format("caterpillar:depth={}", depth);
  h.scene.source = "procedural";
  const uint32_t leaves = depth + 1;
  for (uint32_t i = 0; i < leaves; ++i) {
    const float x = float(i);
    h.scene.positions.push_back({x, 0, 0});
    h.scene.positions.push_back({x + 0.9f, 0, 0});
    h.scene.positions.push_back({x, 0.9f, 0.9f});
  }
  finalize_scene(h.scene);
  Bvh& b = h.bvh;
  b.options.max_leaf_size = 1;
  b.source_triangles = leaves;
  for (uint32_t i = 0; i < leaves; ++i) {
    Tri t{};
    t.v0 = h.scene.vertex(i, 0);
    t.v1 = h.scene.vertex(i, 1);
    t.v2 = h.scene.vertex(i, 2);
    t.prim = i;
    b.tris.push_back(t);
    b.leaves.push_back({i, 1});
  }
  auto leaf_box = [&](uint32_t i) {
    Aabb a;
    a.grow(b.tris[i].v0);
    a.grow(b.tris[i].v1);
    a.grow(b.tris[i].v2);
    return a;
  };
  // Spine nodes 0..depth-1; node l's child 1 is node l+1, the last one's is
  // the last leaf. Boxes from the back.
  b.nodes.resize(depth);
  Aabb rest = leaf_box(depth);
  for (int l = static_cast<int>(depth) - 1; l >= 0; --l) {
    Node& n = b.nodes[l];
    n.child[0] = leaf_ref(static_cast<uint32_t>(l));
    n.child[1] = l + 1 < static_cast<int>(depth) ? static_cast<NodeRef>(l + 1) : leaf_ref(depth);
    n.set_child_box(0, leaf_box(static_cast<uint32_t>(l)));
    n.set_child_box(1, rest);
    rest.grow(leaf_box(static_cast<uint32_t>(l)));
  }
  b.root = 0;
  finish_layout(b);
  return h;
}

RayBatch caterpillar_rays(uint32_t depth, RayType type) {
  RayBatch out;
  out.type = type;
  out.width = depth + 2;
  out.height = 1;
  out.spp = 1;
  Ray r;
  r.org = {float(depth) + 2.0f, 0.05f, 0.1f};
  r.dir = {-1, 0, 0};
  r.tmin = 0;
  r.tmax = INFINITY;
  out.rays.push_back(r);
  out.pixel.push_back(0);
  for (uint32_t i = 0; i <= depth; ++i) {
    r.org = {float(i) + 0.2f, 0.1f, 5.0f};
    r.dir = {0, 0, -1};
    r.tmax = type == RayType::Shadow ? 10.0f : INFINITY;
    out.rays.push_back(r);
    out.pixel.push_back(i + 1);
  }
  return out;
}

std::vector<uint64_t> complete_tree_keys(uint32_t levels) {
  std::vector<uint64_t> k((2ull << levels) - 1);
  std::iota(k.begin(), k.end(), 1ull);
  return k;
}

std::vector<uint64_t> caterpillar_keys(uint32_t depth) {
  // Spine keys 1, 3, 7, ... (always the right child); leaves hang left.
  std::vector<uint64_t> k;
  uint64_t spine = 1;
  for (uint32_t l = 0; l < depth; ++l) {
    k.push_back(spine);
    k.push_back(spine * 2);  // leaf
    spine = spine * 2 + 1;
  }
  k.push_back(spine);
  return k;
}

}  // namespace ts
