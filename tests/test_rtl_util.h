#pragma once
// Small trees built by hand for the unit-model tests, and a helper to record
// rays over them into a MemoryRaySource. Each leaf holds triangles in planes
// x = const; a ray along +x from x = -1 at y = z = 0 passes through every
// box whose triangles are placed at y = 0. "Hit" triangles contain the ray's
// line; "box-only" triangles have a box the ray passes through but a shape
// it misses, so a tree of them is traversed completely.
#include <cstdint>
#include <memory>
#include <vector>

#include "core/traverse.h"
#include "hash/mphf.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/model.h"
#include "rtl_model/source/record.h"

namespace ts::rtl::test {

/// A triangle in the plane x = `x`, around y = `y`. `hit`: the ray along +x
/// at y = z = 0 hits it when y == 0; otherwise its box still holds that line
/// (y == 0) but the triangle does not.
inline Tri tri_at(float x, float y, bool hit, uint32_t prim) {
  Tri t{};
  if (hit) {
    t.v0 = {x, y - 0.5f, -0.5f};
    t.v1 = {x, y + 0.5f, -0.5f};
    t.v2 = {x, y, 0.5f};
  } else {
    t.v0 = {x, y - 0.5f, -0.5f};
    t.v1 = {x, y + 0.5f, -0.5f};
    t.v2 = {x, y + 0.5f, 0.2f};
  }
  t.prim = prim;
  return t;
}

/// A tree as nested nodes: a leaf (tris non-empty) or an inner node (l, r).
struct Spec {
  std::vector<Tri> tris;
  std::shared_ptr<Spec> l, r;
};
using SpecP = std::shared_ptr<Spec>;
inline SpecP leaf(std::vector<Tri> tris) {
  auto s = std::make_shared<Spec>();
  s->tris = std::move(tris);
  return s;
}
inline SpecP inner(SpecP l, SpecP r) {
  auto s = std::make_shared<Spec>();
  s->l = std::move(l);
  s->r = std::move(r);
  return s;
}

/// A complete tree of `levels` levels below the root (2^levels leaves), one
/// triangle per leaf at x = 1, 2, ... in leaf order; box-only unless `hit`.
inline SpecP complete(uint32_t levels, bool hit, uint32_t* next_x) {
  if (levels == 0) {
    const uint32_t i = (*next_x)++;
    return leaf({tri_at(float(1 + i), 0.0f, hit, i)});
  }
  SpecP l = complete(levels - 1, hit, next_x);
  SpecP r = complete(levels - 1, hit, next_x);
  return inner(l, r);
}

/// The laid-out tree: depth-first, left child first; keys, parents, uncle and
/// grand-uncle references, depth, and (when it builds) the hash map.
struct Toy {
  std::vector<Node> nodes;
  std::vector<Leaf> leaves;
  std::vector<Tri> tris;
  std::vector<NodeRef> node_parent, leaf_parent;
  std::vector<uint64_t> node_keys, leaf_keys;
  NodeRef root = kNoRef;
  uint32_t depth = 0;
  PerfectHash hash;

  SceneView view() const {
    SceneView v;
    v.nodes = nodes.data();
    v.leaves = leaves.data();
    v.tris = tris.data();
    v.node_parent = node_parent.data();
    v.leaf_parent = leaf_parent.data();
    v.node_count = static_cast<uint32_t>(nodes.size());
    v.leaf_count = static_cast<uint32_t>(leaves.size());
    v.tri_count = static_cast<uint32_t>(tris.size());
    v.root = root;
    v.depth = depth;
    if (!hash.t.empty()) v.hash = hash.view();
    return v;
  }
  NodeRef ref_of_key(uint64_t k) const {
    for (std::size_t i = 0; i < node_keys.size(); ++i)
      if (node_keys[i] == k) return static_cast<NodeRef>(i);
    for (std::size_t i = 0; i < leaf_keys.size(); ++i)
      if (leaf_keys[i] == k) return leaf_ref(static_cast<uint32_t>(i));
    return kNoRef;
  }
};

inline Aabb lay_out(Toy& t, const Spec& s, uint64_t key, uint32_t level, NodeRef parent, NodeRef* out) {
  if (level > t.depth) t.depth = level;
  if (!s.l) {
    Leaf lf{static_cast<uint32_t>(t.tris.size()), static_cast<uint32_t>(s.tris.size())};
    Aabb b;
    for (const Tri& tr : s.tris) {
      t.tris.push_back(tr);
      b.grow(tr.v0);
      b.grow(tr.v1);
      b.grow(tr.v2);
    }
    *out = leaf_ref(static_cast<uint32_t>(t.leaves.size()));
    t.leaves.push_back(lf);
    t.leaf_parent.push_back(parent);
    t.leaf_keys.push_back(key);
    return b;
  }
  const NodeRef me = static_cast<NodeRef>(t.nodes.size());
  *out = me;
  t.nodes.push_back(Node{});
  t.node_parent.push_back(parent);
  t.node_keys.push_back(key);
  NodeRef cl, cr;
  const Aabb bl = lay_out(t, *s.l, key * 2, level + 1, me, &cl);
  const Aabb br = lay_out(t, *s.r, key * 2 + 1, level + 1, me, &cr);
  Node& n = t.nodes[me];
  n.set_child_box(0, bl);
  n.set_child_box(1, br);
  n.child[0] = cl;
  n.child[1] = cr;
  Aabb b = bl;
  b.grow(br);
  return b;
}

inline Toy build(const SpecP& root, bool with_hash = true) {
  Toy t;
  lay_out(t, *root, 1, 0, kNoRef, &t.root);
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const uint64_t k = t.node_keys[i];
    t.nodes[i].uncle = k > 1 ? t.ref_of_key(k ^ 1) : kNoRef;
    t.nodes[i].grand_uncle = k > 3 ? t.ref_of_key((k >> 1) ^ 1) : kNoRef;
  }
  if (with_hash) {
    std::vector<uint64_t> keys;
    std::vector<NodeRef> vals;
    for (std::size_t i = 0; i < t.nodes.size(); ++i) {
      keys.push_back(t.node_keys[i]);
      vals.push_back(static_cast<NodeRef>(i));
    }
    for (std::size_t i = 0; i < t.leaves.size(); ++i) {
      keys.push_back(t.leaf_keys[i]);
      vals.push_back(leaf_ref(static_cast<uint32_t>(i)));
    }
    t.hash = build_perfect_hash(keys, vals, HashOptions{});
  }
  return t;
}

/// The ray along +x through y = z = 0.
inline Ray x_ray() {
  Ray r;
  r.org = {-1.0f, 0.0f, 0.0f};
  r.dir = {1.0f, 0.0f, 0.0f};
  r.tmin = 0.0f;
  r.tmax = 1e30f;
  return r;
}

/// A recorded workload: rays over a toy tree with their header.
struct Workload {
  MemoryRaySource source;
  TraceHeader header;
};

inline std::unique_ptr<Workload> record(const Toy& t, Method m, uint32_t blocks, std::vector<Ray> rays,
                                        const std::string& ray_type = "primary",
                                        std::vector<ResumePoint> resume = {}) {
  auto w = std::make_unique<Workload>();
  TraversalParams prm;
  prm.method = m;
  prm.blocks = m == Method::Hash ? blocks : 0;
  prm.any_hit = ray_type == "shadow";
  const SceneView v = t.view();
  record_rays(v, rays, prm, w->source, resume);
  w->header = header_for(v, prm, ray_type, 0, 0);
  return w;
}

/// Runs the cycle model; the source is rewound first so a workload can be run again.
inline nlohmann::json run_cycle(Workload& w, const Config& c) {
  w.source.rewind();
  auto m = make_model("cycle");
  return m->run(w.source, w.header, c);
}

/// A configuration from overrides given as JSON.
inline Config cfg(const nlohmann::json& j) { return Config::from_json(j.is_null() ? nlohmann::json::object() : j, "test"); }

/// The leaves where two results differ, as "path: a vs b" lines (for readable failures).
inline std::string json_diff(const nlohmann::json& a, const nlohmann::json& b) {
  std::string out;
  for (const auto& d : nlohmann::json::diff(a, b)) {
    const std::string path = d["path"].get<std::string>();
    const nlohmann::json::json_pointer p(path);
    out += path + ": " + (a.contains(p) ? a[p].dump() : "absent") + " vs " + (b.contains(p) ? b[p].dump() : "absent") + "\n";
  }
  return out;
}

}  // namespace ts::rtl::test
