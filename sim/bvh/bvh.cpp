#include "bvh/bvh.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <unordered_set>

#include "core/error.h"

namespace ts {

BuildQuality parse_quality(const std::string& s) {
  if (s == "low") return BuildQuality::Low;
  if (s == "medium") return BuildQuality::Medium;
  if (s == "high") return BuildQuality::High;
  throw UserError(fmt::format("unknown BVH quality '{}': use low, medium or high", s));
}

const char* quality_name(BuildQuality q) {
  switch (q) {
    case BuildQuality::Low: return "low";
    case BuildQuality::Medium: return "medium";
    case BuildQuality::High: return "high";
  }
  return "?";
}

namespace {

// Embree's intermediate tree, allocated with its thread-local allocator.
struct ENode {
  bool leaf;
};
struct EInner : ENode {
  ENode* child[2];
  Aabb box[2];
};
struct ELeaf : ENode {
  uint32_t count;
  uint32_t prims[1];  // count entries
};

struct BuildContext {
  const Scene* scene;
};

void* create_node(RTCThreadLocalAllocator alloc, unsigned int child_count, void*) {
  TS_ASSERT(child_count == 2, "binary build asked for a node of another arity");
  auto* n = static_cast<EInner*>(rtcThreadLocalAlloc(alloc, sizeof(EInner), 16));
  n->leaf = false;
  n->child[0] = n->child[1] = nullptr;
  return n;
}

void set_children(void* node, void** children, unsigned int count, void*) {
  auto* n = static_cast<EInner*>(node);
  for (unsigned i = 0; i < count; ++i) n->child[i] = static_cast<ENode*>(children[i]);
}

void set_bounds(void* node, const RTCBounds** bounds, unsigned int count, void*) {
  auto* n = static_cast<EInner*>(node);
  for (unsigned i = 0; i < count; ++i) {
    n->box[i].lo = {bounds[i]->lower_x, bounds[i]->lower_y, bounds[i]->lower_z};
    n->box[i].hi = {bounds[i]->upper_x, bounds[i]->upper_y, bounds[i]->upper_z};
  }
}

void* create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t count, void*) {
  auto* l = static_cast<ELeaf*>(
      rtcThreadLocalAlloc(alloc, sizeof(ELeaf) + sizeof(uint32_t) * (count == 0 ? 0 : count - 1), 16));
  l->leaf = true;
  l->count = static_cast<uint32_t>(count);
  for (size_t i = 0; i < count; ++i) l->prims[i] = prims[i].primID;
  // Embree partitions in parallel, so the order inside a leaf may vary from
  // run to run; sorting makes the layout deterministic.
  std::sort(l->prims, l->prims + count);
  return l;
}

// Spatial split of a triangle reference (quality high): the part of the
// triangle on each side of the plane, clipped to the reference's box.
void split_primitive(const RTCBuildPrimitive* prim, unsigned int dim, float pos, RTCBounds* left,
                     RTCBounds* right, void* user) {
  const Scene& scene = *static_cast<BuildContext*>(user)->scene;
  Aabb lb, rb;
  const Vec3 v[3] = {scene.vertex(prim->primID, 0), scene.vertex(prim->primID, 1),
                     scene.vertex(prim->primID, 2)};
  for (int i = 0; i < 3; ++i) {
    const Vec3 a = v[i], b = v[(i + 1) % 3];
    if (a[dim] <= pos) lb.grow(a);
    if (a[dim] >= pos) rb.grow(a);
    if ((a[dim] < pos && b[dim] > pos) || (a[dim] > pos && b[dim] < pos)) {
      const float t = (pos - a[dim]) / (b[dim] - a[dim]);
      Vec3 p = a + (b - a) * t;
      p[dim] = pos;
      lb.grow(p);
      rb.grow(p);
    }
  }
  const Aabb box{{prim->lower_x, prim->lower_y, prim->lower_z}, {prim->upper_x, prim->upper_y, prim->upper_z}};
  auto clip = [&](Aabb b, RTCBounds* out) {
    b.lo = vmax(b.lo, box.lo);
    b.hi = vmin(b.hi, box.hi);
    out->lower_x = b.lo.x; out->lower_y = b.lo.y; out->lower_z = b.lo.z;
    out->upper_x = b.hi.x; out->upper_y = b.hi.y; out->upper_z = b.hi.z;
  };
  Aabb lclip = lb, rclip = rb;
  lclip.hi[dim] = std::min(lclip.hi[dim], pos);
  rclip.lo[dim] = std::max(rclip.lo[dim], pos);
  clip(lclip, left);
  clip(rclip, right);
}

struct DeviceHolder {
  RTCDevice device = nullptr;
  std::string last_error;
  ~DeviceHolder() {
    if (device) rtcReleaseDevice(device);
  }
};

void on_embree_error(void* user, RTCError, const char* str) {
  static_cast<DeviceHolder*>(user)->last_error = str ? str : "unknown Embree error";
}

}  // namespace

Bvh build_bvh(const Scene& scene, const BuildOptions& opt) {
  if (opt.max_leaf_size < 1 || opt.max_leaf_size > 8)
    throw UserError(fmt::format("leaf size {} is out of range: use 1 to 8 triangles", opt.max_leaf_size));
  if (opt.max_depth < 1 || opt.max_depth > 1024)
    throw UserError(fmt::format("maximum depth {} is out of range: use 1 to 1024", opt.max_depth));
  const std::size_t n = scene.triangle_count();
  if (n == 0) throw UserError(fmt::format("{}: no triangles to build a BVH from", scene.name));
  if (n >= (1u << 30)) throw UserError(fmt::format("{}: {} triangles is more than trailsim's 2^30", scene.name, n));

  const auto t0 = std::chrono::steady_clock::now();
  DeviceHolder dev;
  const std::string cfg = opt.threads ? fmt::format("threads={}", opt.threads) : std::string();
  dev.device = rtcNewDevice(cfg.empty() ? nullptr : cfg.c_str());
  if (!dev.device) throw UserError("Embree could not create a device");
  rtcSetDeviceErrorFunction(dev.device, on_embree_error, &dev);

  const bool spatial = opt.quality == BuildQuality::High;
  std::vector<RTCBuildPrimitive> prims(spatial ? 2 * n : n);
  for (std::size_t i = 0; i < n; ++i) {
    Aabb b;
    for (int c = 0; c < 3; ++c) b.grow(scene.vertex(i, c));
    RTCBuildPrimitive& p = prims[i];
    p.lower_x = b.lo.x; p.lower_y = b.lo.y; p.lower_z = b.lo.z;
    p.upper_x = b.hi.x; p.upper_y = b.hi.y; p.upper_z = b.hi.z;
    p.geomID = 0;
    p.primID = static_cast<unsigned>(i);
  }

  BuildContext ctx{&scene};
  RTCBVH ebvh = rtcNewBVH(dev.device);
  RTCBuildArguments args = rtcDefaultBuildArguments();
  args.byteSize = sizeof(args);
  args.buildQuality = opt.quality == BuildQuality::Low ? RTC_BUILD_QUALITY_LOW
                      : opt.quality == BuildQuality::Medium ? RTC_BUILD_QUALITY_MEDIUM
                                                            : RTC_BUILD_QUALITY_HIGH;
  args.maxBranchingFactor = 2;
  args.maxDepth = opt.max_depth;
  args.sahBlockSize = 1;
  args.minLeafSize = 1;
  args.maxLeafSize = opt.max_leaf_size;
  args.traversalCost = 1.0f;
  args.intersectionCost = 1.0f;
  args.bvh = ebvh;
  args.primitives = prims.data();
  args.primitiveCount = n;
  args.primitiveArrayCapacity = prims.size();
  args.createNode = create_node;
  args.setNodeChildren = set_children;
  args.setNodeBounds = set_bounds;
  args.createLeaf = create_leaf;
  args.splitPrimitive = spatial ? split_primitive : nullptr;
  args.userPtr = &ctx;
  auto* eroot = static_cast<ENode*>(rtcBuildBVH(&args));
  if (!eroot) {
    rtcReleaseBVH(ebvh);
    throw UserError(fmt::format("{}: Embree's BVH build failed: {}", scene.name,
                                dev.last_error.empty() ? "no reason given" : dev.last_error));
  }

  // Depth-first conversion, left child first, with an explicit stack so that
  // very deep trees do not overflow the host stack.
  Bvh bvh;
  bvh.options = opt;
  bvh.source_triangles = n;
  struct Item {
    const ENode* node;
    NodeRef parent;
    int side;
    uint32_t level;
  };
  std::vector<Item> work{{eroot, kNoRef, 0, 0}};
  while (!work.empty()) {
    const Item it = work.back();
    work.pop_back();
    if (it.level > 1000) {
      rtcReleaseBVH(ebvh);
      throw UserError(fmt::format("{}: BVH deeper than 1000 levels", scene.name));
    }
    NodeRef ref;
    if (it.node->leaf) {
      const auto* l = static_cast<const ELeaf*>(it.node);
      Leaf leaf{static_cast<uint32_t>(bvh.tris.size()), l->count};
      for (uint32_t i = 0; i < l->count; ++i) {
        const uint32_t p = l->prims[i];
        Tri t{};
        t.v0 = scene.vertex(p, 0);
        t.v1 = scene.vertex(p, 1);
        t.v2 = scene.vertex(p, 2);
        t.prim = p;
        bvh.tris.push_back(t);
      }
      ref = leaf_ref(static_cast<uint32_t>(bvh.leaves.size()));
      bvh.leaves.push_back(leaf);
    } else {
      const auto* e = static_cast<const EInner*>(it.node);
      Node node{};
      node.set_child_box(0, e->box[0]);
      node.set_child_box(1, e->box[1]);
      node.child[0] = node.child[1] = kNoRef;
      node.uncle = node.grand_uncle = kNoRef;
      ref = static_cast<NodeRef>(bvh.nodes.size());
      bvh.nodes.push_back(node);
      // Right pushed first so that the left subtree is laid out first.
      work.push_back({e->child[1], ref, 1, it.level + 1});
      work.push_back({e->child[0], ref, 0, it.level + 1});
    }
    if (it.parent == kNoRef) {
      bvh.root = ref;
    } else {
      bvh.nodes[it.parent].child[it.side] = ref;
    }
  }
  rtcReleaseBVH(ebvh);
  finish_layout(bvh);
  bvh.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return bvh;
}

void finish_layout(Bvh& bvh) {
  if (bvh.root == kNoRef) TS_PANIC("finish_layout on a tree without root");
  bvh.node_keys.assign(bvh.nodes.size(), 0);
  bvh.leaf_keys.assign(bvh.leaves.size(), 0);
  bvh.node_parent.assign(bvh.nodes.size(), kNoRef);
  bvh.leaf_parent.assign(bvh.leaves.size(), kNoRef);
  bvh.depth = 0;
  // Keys, parents and depth by an explicit-stack walk (deep trees must not
  // overflow the host stack). A key of a node at level L needs L+1 bits:
  // trees deeper than 63 levels cannot be keyed in 64 bits. The tree is still
  // laid out (the stack and parent methods and the atlas use it); methods that
  // need keys refuse it (golden/stats.h method_refusal).
  struct Item {
    NodeRef ref;
    NodeRef parent;
    uint64_t key;
    uint32_t level;
  };
  std::vector<Item> work{{bvh.root, kNoRef, 1, 0}};
  while (!work.empty()) {
    const Item it = work.back();
    work.pop_back();
    if (is_leaf(it.ref)) {
      bvh.leaf_keys[leaf_index(it.ref)] = it.key;
      bvh.leaf_parent[leaf_index(it.ref)] = it.parent;
      bvh.depth = std::max(bvh.depth, it.level);
    } else {
      bvh.node_keys[it.ref] = it.key;
      bvh.node_parent[it.ref] = it.parent;
      const Node& nd = bvh.nodes[it.ref];
      work.push_back({nd.child[1], it.ref, it.key * 2 + 1, it.level + 1});
      work.push_back({nd.child[0], it.ref, it.key * 2, it.level + 1});
    }
  }
  bvh.keys_valid = bvh.depth <= 63;
  if (!bvh.keys_valid) {
    std::fill(bvh.node_keys.begin(), bvh.node_keys.end(), 0);
    std::fill(bvh.leaf_keys.begin(), bvh.leaf_keys.end(), 0);
  }
  // Uncle and grand-uncle references, from the parents.
  auto sibling = [&](NodeRef r) -> NodeRef {
    const NodeRef p = is_leaf(r) ? bvh.leaf_parent[leaf_index(r)] : bvh.node_parent[r];
    if (p == kNoRef) return kNoRef;
    return bvh.nodes[p].child[0] == r ? bvh.nodes[p].child[1] : bvh.nodes[p].child[0];
  };
  for (std::size_t i = 0; i < bvh.nodes.size(); ++i) {
    const NodeRef self = static_cast<NodeRef>(i);
    bvh.nodes[i].uncle = sibling(self);
    const NodeRef parent = bvh.node_parent[i];
    bvh.nodes[i].grand_uncle = parent == kNoRef ? kNoRef : sibling(parent);
  }
  bvh.bounds = Aabb{};
  for (const Node& nd : bvh.nodes) {
    bvh.bounds.grow(nd.child_box(0));
    bvh.bounds.grow(nd.child_box(1));
  }
  if (bvh.nodes.empty())
    for (const Tri& t : bvh.tris) {
      bvh.bounds.grow(t.v0);
      bvh.bounds.grow(t.v1);
      bvh.bounds.grow(t.v2);
    }
}

std::string validate_bvh(const Bvh& bvh) {
  if (bvh.root == kNoRef) return "no root";
  if (bvh.node_keys.size() != bvh.nodes.size() || bvh.leaf_keys.size() != bvh.leaves.size())
    return "key arrays do not match the node arrays";
  std::vector<uint32_t> seen_tri(bvh.source_triangles, 0);
  std::vector<uint8_t> seen_node(bvh.nodes.size(), 0), seen_leaf(bvh.leaves.size(), 0);
  std::unordered_set<uint64_t> keys;
  uint32_t depth = 0;
  struct Item {
    NodeRef ref;
    uint64_t key;
    uint32_t level;
    NodeRef parent;
    Aabb box;  // the box the parent stores for it
    bool has_box;
  };
  std::vector<Item> work{{bvh.root, 1, 0, kNoRef, {}, false}};
  while (!work.empty()) {
    const Item it = work.back();
    work.pop_back();
    if (bvh.keys_valid && !keys.insert(it.key).second) return fmt::format("key {} appears twice", it.key);
    if (bvh.keys_valid && bvh.key_of(it.ref) != it.key)
      return fmt::format("node {} stores key {} but its place in the tree is key {}", it.ref, bvh.key_of(it.ref), it.key);
    const NodeRef parent = is_leaf(it.ref) ? bvh.leaf_parent[leaf_index(it.ref)] : bvh.node_parent[it.ref];
    if (parent != it.parent) return fmt::format("node of key {} has the wrong parent link", it.key);
    if (is_leaf(it.ref)) {
      const uint32_t li = leaf_index(it.ref);
      if (li >= bvh.leaves.size()) return fmt::format("leaf reference {} out of range", li);
      if (seen_leaf[li]++) return fmt::format("leaf {} reached twice", li);
      const Leaf& l = bvh.leaves[li];
      if (l.count == 0 || l.count > bvh.options.max_leaf_size || uint64_t(l.first) + l.count > bvh.tris.size())
        return fmt::format("leaf {} has a bad triangle range [{}, +{})", li, l.first, l.count);
      depth = std::max(depth, it.level);
      for (uint32_t t = l.first; t < l.first + l.count; ++t) {
        const Tri& tri = bvh.tris[t];
        if (tri.prim >= bvh.source_triangles) return fmt::format("triangle {} has primitive id {} out of range", t, tri.prim);
        seen_tri[tri.prim]++;
        if (it.has_box) {
          Aabb tb;
          tb.grow(tri.v0); tb.grow(tri.v1); tb.grow(tri.v2);
          // With spatial splits a reference is clipped; its box need only
          // overlap, so the full-triangle check applies without them.
          if (bvh.options.quality != BuildQuality::High && !it.box.contains(tb))
            return fmt::format("leaf of key {}: its box does not enclose triangle {}", it.key, tri.prim);
        }
      }
    } else {
      if (it.ref >= static_cast<NodeRef>(bvh.nodes.size())) return fmt::format("node reference {} out of range", it.ref);
      if (seen_node[it.ref]++) return fmt::format("node {} reached twice", it.ref);
      const Node& nd = bvh.nodes[it.ref];
      for (int c = 0; c < 2; ++c) {
        if (nd.child[c] == kNoRef) return fmt::format("node of key {} lacks child {}", it.key, c);
        const Aabb cb = nd.child_box(c);
        if (it.has_box && !it.box.contains(cb))
          return fmt::format("node of key {}: the box of child {} is not inside the node's own box", it.key, c);
        // Grand-children boxes must lie inside this child's box.
        if (!is_leaf(nd.child[c])) {
          const Node& ch = bvh.nodes[nd.child[c]];
          if (!cb.contains(ch.child_box(0)) || !cb.contains(ch.child_box(1)))
            return fmt::format("node of key {}: the boxes of its children do not fit inside its box", 2 * it.key + c);
        }
        work.push_back({nd.child[c], 2 * it.key + static_cast<uint64_t>(c), it.level + 1, it.ref, cb, true});
      }
      // Uncle and grand uncle: the nodes of keys k^1 and (k>>1)^1.
      const uint64_t k = it.key;
      auto sibling_key_ref = [&](NodeRef r) -> NodeRef {
        const NodeRef p = is_leaf(r) ? bvh.leaf_parent[leaf_index(r)] : bvh.node_parent[r];
        if (p == kNoRef) return kNoRef;
        return bvh.nodes[p].child[0] == r ? bvh.nodes[p].child[1] : bvh.nodes[p].child[0];
      };
      const NodeRef want_uncle = sibling_key_ref(it.ref);
      if (nd.uncle != want_uncle) return fmt::format("node of key {}: uncle reference is wrong", k);
      if (bvh.keys_valid && want_uncle != kNoRef && bvh.key_of(want_uncle) != (k ^ 1))
        return fmt::format("node of key {}: uncle has key {}, expected {}", k, bvh.key_of(want_uncle), k ^ 1);
      const NodeRef want_gu = it.parent == kNoRef ? kNoRef : sibling_key_ref(it.parent);
      if (nd.grand_uncle != want_gu) return fmt::format("node of key {}: grand-uncle reference is wrong", k);
      if (bvh.keys_valid && want_gu != kNoRef && bvh.key_of(want_gu) != ((k >> 1) ^ 1))
        return fmt::format("node of key {}: grand uncle has key {}, expected {}", k, bvh.key_of(want_gu), (k >> 1) ^ 1);
    }
  }
  for (std::size_t i = 0; i < seen_node.size(); ++i)
    if (!seen_node[i]) return fmt::format("inner node {} is not reachable from the root", i);
  for (std::size_t i = 0; i < seen_leaf.size(); ++i)
    if (!seen_leaf[i]) return fmt::format("leaf {} is not reachable from the root", i);
  for (std::size_t p = 0; p < seen_tri.size(); ++p) {
    if (seen_tri[p] == 0) return fmt::format("source triangle {} is in no leaf", p);
    if (bvh.options.quality != BuildQuality::High && seen_tri[p] != 1)
      return fmt::format("source triangle {} is in {} leaves without spatial splits", p, seen_tri[p]);
  }
  if (depth != bvh.depth) return fmt::format("depth is {} but the deepest leaf is at level {}", bvh.depth, depth);
  return {};
}

SceneView scene_view(const Bvh& bvh, const HashView* hash) {
  SceneView v;
  v.nodes = bvh.nodes.data();
  v.leaves = bvh.leaves.data();
  v.tris = bvh.tris.data();
  v.node_parent = bvh.node_parent.data();
  v.leaf_parent = bvh.leaf_parent.data();
  v.node_count = static_cast<uint32_t>(bvh.nodes.size());
  v.leaf_count = static_cast<uint32_t>(bvh.leaves.size());
  v.tri_count = static_cast<uint32_t>(bvh.tris.size());
  v.root = bvh.root;
  v.depth = bvh.depth;
  if (hash) v.hash = *hash;
  return v;
}

uint64_t fnv1a(const void* data, std::size_t bytes, uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

uint64_t fingerprint(const Bvh& bvh) {
  uint64_t h = fnv1a(bvh.nodes.data(), bvh.nodes.size() * sizeof(Node));
  h = fnv1a(bvh.leaves.data(), bvh.leaves.size() * sizeof(Leaf), h);
  h = fnv1a(bvh.tris.data(), bvh.tris.size() * sizeof(Tri), h);
  h = fnv1a(&bvh.root, sizeof(bvh.root), h);
  return h;
}

}  // namespace ts
