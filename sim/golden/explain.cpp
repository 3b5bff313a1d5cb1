#include "golden/explain.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "golden/exact.h"

namespace ts {

namespace {

/// Records every hook call of one traversal as an ExplainStep. The triangle
/// tests are repeated with the core's own tri_test against the whole ray to
/// get their intermediate values: t does not depend on tmax, which only
/// decides whether a hit counts, and that decision is the hook's `hit`.
struct ExplainHooks : NullHooks {
  static constexpr bool kTracksKeys = true;
  const SceneView* view = nullptr;
  RayPre pre{};
  Ray ray{};
  std::vector<ExplainStep>* steps = nullptr;
  float tmax = INFINITY;
  uint64_t key = 1;
  int last_node = -1;

  ExplainStep& push(ExplainStep::Kind k, NodeRef ref) {
    ExplainStep s;
    s.kind = k;
    s.ref = ref;
    s.key = key;
    s.tmax = tmax;
    steps->push_back(s);
    return steps->back();
  }
  void node_fetch(NodeRef r, uint64_t k) {
    key = k;
    push(ExplainStep::Kind::Node, r);
    last_node = static_cast<int>(steps->size()) - 1;
  }
  void box_test(NodeRef, bool h0, bool h1) {
    ExplainStep& s = (*steps)[last_node];
    s.hit[0] = h0;
    s.hit[1] = h1;
  }
  void box_intervals(NodeRef, float n0, float f0, float n1, float f1) {
    ExplainStep& s = (*steps)[last_node];
    s.tnear[0] = n0;
    s.tfar[0] = f0;
    s.tnear[1] = n1;
    s.tfar[1] = f1;
  }
  void descend(NodeRef, int child, bool postponed) {
    ExplainStep& s = (*steps)[last_node];
    s.descend = child;
    s.postponed = postponed;
    key = (key << 1) | static_cast<uint64_t>(child);
  }
  void leaf(NodeRef r, uint32_t first, uint32_t count) {
    ExplainStep& s = push(ExplainStep::Kind::Leaf, r);
    s.first = first;
    s.count = count;
  }
  void tri_test(uint32_t ti, bool hit) {
    ExplainStep& s = push(ExplainStep::Kind::Tri, kNoRef);
    s.tri = ti;
    s.prim = view->tris[ti].prim;
    s.tri_hit = hit;
    float t, u, v;
    ts::tri_test(pre, ray, view->tris[ti], INFINITY, &t, &u, &v, &s.detail);
    if (hit) tmax = s.detail.t;
  }
  void backtrack(uint32_t d, Source src, NodeRef target, uint64_t k) {
    key = k;
    ExplainStep& s = push(ExplainStep::Kind::Backtrack, target);
    s.distance = d;
    s.source = src;
  }
  void restart_fetch(NodeRef r) { push(ExplainStep::Kind::RestartFetch, r); }
  void parent_step(NodeRef from, NodeRef to) {
    ExplainStep& s = push(ExplainStep::Kind::ParentStep, to);
    s.bits = static_cast<uint64_t>(static_cast<uint32_t>(from));
  }
  void tmask_cull(uint64_t bits) { push(ExplainStep::Kind::TMaskCull, kNoRef).bits = bits; }
};

const char* outcome_words(TriOutcome o) {
  switch (o) {
    case kTriHit: return "hit";
    case kTriOutsideEdge: return "miss: the edge functions have mixed signs (the ray passes outside an edge)";
    case kTriEdgeOnPlane: return "miss: U + V + W = 0 (ray in the plane, or a zero-area triangle)";
    case kTriParallel: return "miss: the ray is parallel to the plane (double recomputation)";
    case kTriOutOfRange: return "miss: t outside [tmin, tmax)";
  }
  return "?";
}

TriExplain explain_tri(const Scene& scene, const RayPre& pre, const Ray& r, uint32_t prim) {
  TriExplain x;
  x.prim = prim;
  for (int c = 0; c < 3; ++c) x.v[c] = scene.vertex(prim, c);
  Tri tri{};
  tri.v0 = x.v[0];
  tri.v1 = x.v[1];
  tri.v2 = x.v[2];
  tri.prim = prim;
  float t, u, v;
  x.f_hit = tri_test(pre, r, tri, r.tmax, &t, &u, &v, &x.f);
  // The same question in double from the float inputs: the sign of
  // d . ((q - o) x (r - o)) for each edge (q, r), and the plane's t.
  auto sub = [&](Vec3 a) {
    return std::array<double, 3>{double(a.x) - r.org.x, double(a.y) - r.org.y, double(a.z) - r.org.z};
  };
  const std::array<double, 3> d{r.dir.x, r.dir.y, r.dir.z};
  auto triple = [&](const std::array<double, 3>& q, const std::array<double, 3>& w) {
    return d[0] * (q[1] * w[2] - q[2] * w[1]) + d[1] * (q[2] * w[0] - q[0] * w[2]) + d[2] * (q[0] * w[1] - q[1] * w[0]);
  };
  const auto A = sub(x.v[0]), B = sub(x.v[1]), C = sub(x.v[2]);
  x.e_bc = triple(B, C);
  x.e_ca = triple(C, A);
  x.e_ab = triple(A, B);
  x.hit_double = (x.e_bc >= 0 && x.e_ca >= 0 && x.e_ab >= 0) || (x.e_bc <= 0 && x.e_ca <= 0 && x.e_ab <= 0);
  x.hit_double = x.hit_double && !(x.e_bc == 0 && x.e_ca == 0 && x.e_ab == 0);
  const std::array<double, 3> e1{B[0] - A[0], B[1] - A[1], B[2] - A[2]}, e2{C[0] - A[0], C[1] - A[1], C[2] - A[2]};
  const std::array<double, 3> n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                                e1[0] * e2[1] - e1[1] * e2[0]};
  const double den = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
  x.t_double = den == 0 ? NAN : (n[0] * A[0] + n[1] * A[1] + n[2] * A[2]) / den;
  x.hit_double = x.hit_double && x.t_double >= r.tmin && x.t_double < r.tmax;
  const exact::RayTriangle ex = exact::ray_triangle(r, x.v[0], x.v[1], x.v[2]);
  for (int k = 0; k < 3; ++k) x.exact_edge[k] = ex.edge[k];
  x.exact_hit = ex.hit;
  x.exact_t = ex.parallel ? NAN : ex.t_approx;
  return x;
}

// Where the two part on one path: the first place our traversal did not go
// down the path, in words.
void find_parting(EmbreePath& path, const Explanation& e) {
  const auto& st = e.steps;
  for (std::size_t k = 0; k < path.nodes.size(); ++k) {
    const PathNode& pn = path.nodes[k];
    if (pn.resumed_below) continue;  // entered by resuming in a leaf below it
    if (pn.ours_step < 0) {
      path.part_at = static_cast<int>(k);
      if (k == 0) {
        path.part_why = "our traversal never fetched the root";
      } else {
        const PathNode& up = path.nodes[k - 1];
        if (up.resumed_below) {
          path.part_why = fmt::format(
              "our traversal never fetched node {}: the ray resumed below its parent and the traversal {} before "
              "backtracking to it", pn.node, e.ours.hit() && e.type == RayType::Shadow ? "stopped at its first hit" : "ended");
        } else {
          const ExplainStep& s = st[up.ours_step];
          path.part_why = fmt::format(
              "our traversal never fetched node {}: its box was hit in step {} and {}, and the traversal {} before "
              "coming back to it",
              pn.node, up.ours_step + 1, s.descend == up.child ? "descended into" : "postponed",
              e.ours.hit() && e.type == RayType::Shadow ? "stopped at its first hit" : "ended");
        }
      }
      return;
    }
    const ExplainStep& s = st[pn.ours_step];
    if (!s.hit[pn.child]) {
      path.part_at = static_cast<int>(k);
      path.part_why = fmt::format("our box test of child {} missed in step {}: interval [{}, {}]{}", pn.child,
                                  pn.ours_step + 1, float_both(s.tnear[pn.child]), float_both(s.tfar[pn.child]),
                                  pn.hit ? fmt::format(" (the far end clamped to the closest hit so far, t {})",
                                                       float_both(s.tmax))
                                         : "");
      return;
    }
  }
  path.part_at = static_cast<int>(path.nodes.size());
  if (path.leaf_step < 0) {
    path.part_why = "our traversal never entered this leaf (its box was hit; the traversal ended before coming back)";
  } else if (path.tri_step < 0) {
    path.part_why = "our traversal entered this leaf but did not test the triangle (it stopped at an earlier hit)";
  } else if (!st[path.tri_step].tri_hit) {
    path.part_why = fmt::format("the triangle test in step {} says {}", path.tri_step + 1,
                                outcome_words(st[path.tri_step].detail.outcome));
    if (st[path.tri_step].detail.outcome == kTriOutOfRange)
      path.part_why += fmt::format(" (t {}, closest so far {})", float_both(st[path.tri_step].detail.t),
                                   float_both(st[path.tri_step].tmax));
  } else if (e.ours.prim == e.path_prim) {
    path.part_at = -2;
    path.part_why = "none: our traversal hit this triangle and kept it";
  } else {
    path.part_why = fmt::format("the triangle test in step {} hit at t {}, but prim {} at t {} was taken as closer",
                                path.tri_step + 1, float_both(st[path.tri_step].detail.t), e.ours.prim,
                                float_both(e.ours.t));
  }
}

std::string hex(float f) { return fmt::format("{:a}", f); }

std::string vec_both(Vec3 v) {
  return fmt::format("({:.9g}, {:.9g}, {:.9g})  hex ({}, {}, {})", v.x, v.y, v.z, hex(v.x), hex(v.y), hex(v.z));
}

std::string box_words(const Aabb& b) {
  return fmt::format("[{:.9g} {:.9g} {:.9g}]..[{:.9g} {:.9g} {:.9g}]", b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y,
                     b.hi.z);
}

std::string hit_words(const Hit& h) {
  if (h.status != kStatusOk) return fmt::format("traversal status {}", h.status);
  if (!h.hit()) return "miss";
  return fmt::format("prim {} at t {}", h.prim, float_both(h.t));
}

}  // namespace

std::string float_both(float f) { return fmt::format("{:.9g} ({})", f, hex(f)); }

Explanation explain_ray(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayBatch& batch,
                        std::size_t i, const MethodConfig& cfg, const EmbreeReference& embree, uint32_t path_prim) {
  if (i >= batch.rays.size())
    throw UserError(fmt::format("--ray {}: the batch has {} rays (0 to {})", i, batch.rays.size(),
                                batch.rays.size() == 0 ? 0 : batch.rays.size() - 1));
  Explanation e;
  e.index = i;
  e.ray = batch.rays[i];
  e.type = batch.type;
  e.config = cfg;
  const std::string refused = method_refusal(cfg.method, bvh.depth, view.hash.t != nullptr);
  if (!refused.empty()) throw UserError(fmt::format("{}: {}", cfg.name(), refused));
  ExplainHooks hooks;
  hooks.view = &view;
  hooks.pre = precompute(e.ray);
  hooks.ray = e.ray;
  hooks.steps = &e.steps;
  if (cfg.method == Method::Hash && (cfg.blocks & kBlockResume) && i < batch.resume.size() && batch.resume[i].valid) {
    hooks.key = batch.resume[i].key;
    e.start_key = batch.resume[i].key;
  }
  e.ours = trace_one(view, batch, i, cfg, hooks);
  // Embree's closest hit, for shadow rays too (rtcOccluded1 names no
  // triangle); the check itself compares occlusion for them.
  const bool shadow = batch.type == RayType::Shadow;
  e.embree = embree.intersect(e.ray);
  RefHit judged = e.embree;
  if (shadow) judged.occluded = embree.occluded(e.ray).occluded;
  e.embree.occluded = judged.occluded;
  e.verdict = judge_ray(scene, e.ray, shadow, e.ours, judged);

  // The path to every leaf that holds Embree's triangle (or the one asked for).
  e.path_prim = path_prim != kNoHit ? path_prim : e.embree.prim;
  if (e.path_prim != kNoHit) {
    std::map<NodeRef, int> fetched, entered;
    std::map<uint32_t, int> tested;
    for (std::size_t k = 0; k < e.steps.size(); ++k) {
      const ExplainStep& s = e.steps[k];
      if (s.kind == ExplainStep::Kind::Node) fetched.emplace(s.ref, static_cast<int>(k));
      if (s.kind == ExplainStep::Kind::Leaf) entered.emplace(s.ref, static_cast<int>(k));
      if (s.kind == ExplainStep::Kind::Tri) tested.emplace(s.tri, static_cast<int>(k));
    }
    for (uint32_t li = 0; li < bvh.leaves.size(); ++li) {
      const Leaf& lf = bvh.leaves[li];
      for (uint32_t k = 0; k < lf.count; ++k) {
        if (bvh.tris[lf.first + k].prim != e.path_prim) continue;
        EmbreePath path;
        path.tri = lf.first + k;
        path.leaf = leaf_ref(li);
        path.leaf_key = bvh.leaf_keys[li];
        for (NodeRef cur = path.leaf;;) {
          const NodeRef up = is_leaf(cur) ? bvh.leaf_parent[leaf_index(cur)] : bvh.node_parent[cur];
          if (up == kNoRef) break;
          PathNode pn;
          pn.node = up;
          pn.key = bvh.node_keys[up];
          pn.child = bvh.nodes[up].child[0] == cur ? 0 : 1;
          pn.box = bvh.nodes[up].child_box(pn.child);
          pn.hit = box_test(hooks.pre, pn.box, e.ray.tmax, &pn.tnear, &pn.tfar);
          const auto it = fetched.find(up);
          pn.ours_step = it == fetched.end() ? -1 : it->second;
          // A resumed ray starts in a leaf: the nodes above it are passed
          // without a fetch (the trail marks their other children postponed).
          if (pn.ours_step < 0 && e.start_key && pn.key && log2_floor64(e.start_key) > log2_floor64(pn.key) &&
              (e.start_key >> (log2_floor64(e.start_key) - log2_floor64(pn.key))) == pn.key)
            pn.resumed_below = true;
          path.nodes.push_back(pn);
          cur = up;
        }
        std::reverse(path.nodes.begin(), path.nodes.end());
        for (std::size_t d = 0; d < path.nodes.size(); ++d) path.nodes[d].level = static_cast<uint32_t>(d);
        const auto le = entered.find(path.leaf);
        path.leaf_step = le == entered.end() ? -1 : le->second;
        const auto te = tested.find(path.tri);
        path.tri_step = te == tested.end() ? -1 : te->second;
        find_parting(path, e);
        e.paths.push_back(std::move(path));
      }
    }
    e.tris.push_back(explain_tri(scene, hooks.pre, e.ray, e.path_prim));
  }
  if (e.ours.hit() && e.ours.prim != e.path_prim) e.tris.push_back(explain_tri(scene, hooks.pre, e.ray, e.ours.prim));
  return e;
}

std::string explanation_text(const Explanation& e) {
  std::string o;
  auto line = [&](const std::string& s) { o += s + "\n"; };
  line(fmt::format("ray {} ({} ray), method {}", e.index, ray_type_name(e.type), e.config.name()));
  line(fmt::format("  origin     {}", vec_both(e.ray.org)));
  line(fmt::format("  direction  {}", vec_both(e.ray.dir)));
  line(fmt::format("  tmin {}, tmax {}", float_both(e.ray.tmin), float_both(e.ray.tmax)));
  if (e.start_key) line(fmt::format("  resumes in the leaf of key {} (block resume: the primary ray's hit)", e.start_key));
  line(fmt::format("ours:   {}", hit_words(e.ours)));
  if (e.type == RayType::Shadow)
    line(fmt::format("Embree: {} (closest hit: {})", e.embree.occluded ? "occluded" : "not occluded",
                     e.embree.prim == kNoHit ? "none" : fmt::format("prim {} at t {}", e.embree.prim, float_both(e.embree.t))));
  else
    line(fmt::format("Embree: {}", e.embree.prim == kNoHit ? std::string("miss")
                                                            : fmt::format("prim {} at t {}", e.embree.prim, float_both(e.embree.t))));
  static const char* kinds[] = {"agree", "MISMATCH", "Embree is wrong", "tie"};
  line(fmt::format("verdict: {}{}", kinds[static_cast<int>(e.verdict.kind)], e.verdict.why.empty() ? "" : ": " + e.verdict.why));

  // The first place where the two part, to mark in the step list too.
  int part_step = -1;
  for (const EmbreePath& p : e.paths) {
    if (p.part_at < 0) continue;
    if (p.part_at < static_cast<int>(p.nodes.size())) {
      part_step = p.nodes[p.part_at].ours_step;
      if (part_step < 0 && p.part_at > 0) part_step = p.nodes[p.part_at - 1].ours_step;
    } else {
      part_step = p.tri_step >= 0 ? p.tri_step : p.leaf_step;
    }
    break;
  }

  line("");
  line(fmt::format("our traversal, {} steps (box intervals [near, far]; far is clamped to the closest hit so far):",
                   e.steps.size()));
  for (std::size_t k = 0; k < e.steps.size(); ++k) {
    const ExplainStep& s = e.steps[k];
    const std::string mark = static_cast<int>(k) == part_step ? ">>> " : "    ";
    const std::string n = fmt::format("{}{:4} ", mark, k + 1);
    switch (s.kind) {
      case ExplainStep::Kind::Node: {
        std::string c[2];
        for (int j = 0; j < 2; ++j)
          c[j] = fmt::format("child {} {} [{:.9g}, {:.9g}]", j, s.hit[j] ? "hit " : "miss", s.tnear[j], s.tfar[j]);
        std::string then = s.descend < 0 ? "no child hit: backtrack"
                                         : fmt::format("descend to child {}{}", s.descend, s.postponed ? ", other postponed" : "");
        line(fmt::format("{}node {} key {} (level {}): {}; {}; {}", n, s.ref, s.key,
                         s.key ? log2_floor64(s.key) : 0, c[0], c[1], then));
        break;
      }
      case ExplainStep::Kind::Leaf:
        line(fmt::format("{}leaf {} key {}: triangles {}..{}", n, leaf_index(s.ref), s.key, s.first,
                         s.first + s.count - 1));
        break;
      case ExplainStep::Kind::Tri:
        line(fmt::format("{}  triangle {} (prim {}): {}{}", n, s.tri, s.prim,
                         s.tri_hit ? fmt::format("hit at t {}, the closest so far", float_both(s.detail.t))
                                   : std::string(outcome_words(s.detail.outcome)),
                         !s.tri_hit && s.detail.outcome == kTriOutOfRange
                             ? fmt::format(" (t {}, closest so far {})", float_both(s.detail.t), float_both(s.tmax))
                             : ""));
        break;
      case ExplainStep::Kind::Backtrack:
        line(fmt::format("{}backtrack {} level(s) to {} {} key {}, found by {}", n, s.distance,
                         is_leaf(s.ref) ? "leaf" : "node", is_leaf(s.ref) ? leaf_index(s.ref) : uint32_t(s.ref), s.key,
                         source_name(s.source)));
        break;
      case ExplainStep::Kind::TMaskCull:
        line(fmt::format("{}tmask discards postponed levels (trail bits {:#x})", n, s.bits));
        break;
      case ExplainStep::Kind::RestartFetch:
        line(fmt::format("{}  restart descent reads node {}", n, s.ref));
        break;
      case ExplainStep::Kind::ParentStep:
        line(fmt::format("{}  parent link to node {}", n, s.ref));
        break;
    }
  }

  for (const EmbreePath& p : e.paths) {
    line("");
    line(fmt::format("{} (prim {}) is triangle {} in leaf {} (key {}, level {}); the path from the root, "
                     "each box tested against the whole ray:",
                     e.path_prim == e.embree.prim ? "Embree's triangle" : "the triangle asked for", e.path_prim, p.tri, leaf_index(p.leaf), p.leaf_key, p.nodes.size()));
    for (std::size_t k = 0; k < p.nodes.size(); ++k) {
      const PathNode& pn = p.nodes[k];
      const std::string mark = static_cast<int>(k) == p.part_at ? ">>> " : "    ";
      std::string ours = pn.resumed_below ? fmt::format("ours: resumed in the leaf of key {} below it", e.start_key)
                                          : std::string("ours: never fetched");
      if (pn.ours_step >= 0) {
        const ExplainStep& s = e.steps[pn.ours_step];
        ours = fmt::format("ours (step {}): {} [{:.9g}, {:.9g}]", pn.ours_step + 1, s.hit[pn.child] ? "hit" : "miss",
                           s.tnear[pn.child], s.tfar[pn.child]);
      }
      line(fmt::format("{}level {:2} node {} key {} child {} box {}: {} [{}, {}]; {}", mark, pn.level, pn.node, pn.key,
                       pn.child, box_words(pn.box), pn.hit ? "hit" : "miss", float_both(pn.tnear),
                       float_both(pn.tfar), ours));
    }
    const std::string mark = p.part_at == static_cast<int>(p.nodes.size()) ? ">>> " : "    ";
    line(fmt::format("{}leaf {}: {}; triangle {}: {}", mark, leaf_index(p.leaf),
                     p.leaf_step < 0 ? "ours never entered it" : fmt::format("ours entered it in step {}", p.leaf_step + 1),
                     p.tri,
                     p.tri_step < 0 ? "not tested by ours"
                                    : fmt::format("ours tested it in step {}: {}", p.tri_step + 1,
                                                  e.steps[p.tri_step].tri_hit ? "hit" : "miss")));
    line(fmt::format("where the two part: {}", p.part_why));
  }

  for (const TriExplain& x : e.tris) {
    line("");
    line(fmt::format("triangle test of prim {} ({}):", x.prim,
                     x.prim == e.ours.prim ? "ours" : (x.prim == e.embree.prim ? "Embree's" : "the one asked for")));
    for (int c = 0; c < 3; ++c) line(fmt::format("  v{} {}", c, vec_both(x.v[c])));
    const TriTestDetail& f = x.f;
    line("  float, the core's watertight test (vertices moved to the ray origin and sheared so the ray runs along +z):");
    line(fmt::format("    A ({}, {})  B ({}, {})  C ({}, {})", float_both(f.ax), float_both(f.ay), float_both(f.bx),
                     float_both(f.by), float_both(f.cx), float_both(f.cy)));
    line(fmt::format("    U {}  V {}  W {}", float_both(f.u0), float_both(f.v0), float_both(f.w0)));
    line(fmt::format("    error bound of U, V, W: {}", float_both(f.bound)));
    if (f.exact_edges) {
      std::string which;
      static const char* names[] = {"U", "V", "W"};
      for (int k = 0; k < 3; ++k)
        if (f.exact_edges & (1u << k)) which += fmt::format(" {} {:+d}", names[k], f.exact_sign[k]);
      line(fmt::format("    within the bound, decided by the exact predicate:{}; used: U {}  V {}  W {}", which,
                       float_both(f.u), float_both(f.v), float_both(f.w)));
    }
    if (f.outcome != kTriOutsideEdge)
      line(fmt::format("    det {}  t = num / den = {} / {} = {}{}", float_both(f.det), float_both(f.num),
                       float_both(f.den), float_both(f.t), f.t_in_double ? " (recomputed in double)" : ""));
    line(fmt::format("    -> {}", outcome_words(f.outcome)));
    line("  double, from the same float inputs: edge functions d . ((q - o) x (r - o)) of the edges BC, CA, AB");
    line(fmt::format("    {:.17g}  {:.17g}  {:.17g};  plane t {:.17g}", x.e_bc, x.e_ca, x.e_ab, x.t_double));
    line(fmt::format("    -> {}", x.hit_double ? "hit (one sign)" : "miss"));
    line(fmt::format("  exact (the float inputs taken exactly): edge signs {:+d} {:+d} {:+d}, t {:.17g}", x.exact_edge[0],
                     x.exact_edge[1], x.exact_edge[2], x.exact_t));
    line(fmt::format("    -> {}", x.exact_hit ? "hit" : "miss"));
  }
  return o;
}

nlohmann::json explanation_json(const Explanation& e) {
  using nlohmann::json;
  auto fj = [](float f) { return json{{"value", f}, {"hex", hex(f)}}; };
  auto vj = [&](Vec3 v) { return json::array({fj(v.x), fj(v.y), fj(v.z)}); };
  json j;
  j["ray_index"] = e.index;
  j["ray_type"] = ray_type_name(e.type);
  j["config"] = e.config.name();
  j["ray"] = {{"origin", vj(e.ray.org)}, {"direction", vj(e.ray.dir)}, {"tmin", fj(e.ray.tmin)}, {"tmax", fj(e.ray.tmax)}};
  j["ours"] = {{"prim", e.ours.hit() ? json(e.ours.prim) : json(nullptr)}, {"t", fj(e.ours.t)}, {"status", e.ours.status}};
  j["embree"] = {{"prim", e.embree.prim == kNoHit ? json(nullptr) : json(e.embree.prim)},
                 {"t", fj(e.embree.t)},
                 {"occluded", e.embree.occluded}};
  static const char* kinds[] = {"agree", "mismatch", "embree_wrong", "tie"};
  j["verdict"] = {{"kind", kinds[static_cast<int>(e.verdict.kind)]}, {"why", e.verdict.why}};
  json steps = json::array();
  for (const ExplainStep& s : e.steps) {
    json x;
    switch (s.kind) {
      case ExplainStep::Kind::Node:
        x = {{"kind", "node"}, {"node", s.ref}, {"key", s.key}, {"tmax", s.tmax}, {"descend", s.descend},
             {"postponed", s.postponed},
             {"children", json::array({{{"hit", s.hit[0]}, {"near", s.tnear[0]}, {"far", s.tfar[0]}},
                                       {{"hit", s.hit[1]}, {"near", s.tnear[1]}, {"far", s.tfar[1]}}})}};
        break;
      case ExplainStep::Kind::Leaf:
        x = {{"kind", "leaf"}, {"leaf", leaf_index(s.ref)}, {"key", s.key}, {"first", s.first}, {"count", s.count}};
        break;
      case ExplainStep::Kind::Tri:
        x = {{"kind", "triangle"}, {"triangle", s.tri}, {"prim", s.prim}, {"hit", s.tri_hit}, {"t", s.detail.t}, {"tmax", s.tmax},
             {"outcome", outcome_words(s.detail.outcome)}};
        break;
      case ExplainStep::Kind::Backtrack:
        x = {{"kind", "backtrack"}, {"distance", s.distance}, {"source", source_name(s.source)}, {"target", s.ref},
             {"key", s.key}};
        break;
      case ExplainStep::Kind::TMaskCull: x = {{"kind", "tmask_cull"}, {"bits", s.bits}}; break;
      case ExplainStep::Kind::RestartFetch: x = {{"kind", "restart_fetch"}, {"node", s.ref}}; break;
      case ExplainStep::Kind::ParentStep: x = {{"kind", "parent_step"}, {"node", s.ref}}; break;
    }
    steps.push_back(x);
  }
  j["steps"] = steps;
  json paths = json::array();
  for (const EmbreePath& p : e.paths) {
    json nodes = json::array();
    for (const PathNode& pn : p.nodes)
      nodes.push_back({{"node", pn.node}, {"key", pn.key}, {"level", pn.level}, {"child", pn.child},
                       {"hit", pn.hit}, {"near", pn.tnear}, {"far", pn.tfar},
                       {"ours_step", pn.ours_step < 0 ? json(nullptr) : json(pn.ours_step + 1)}});
    paths.push_back({{"triangle", p.tri}, {"leaf", leaf_index(p.leaf)}, {"leaf_key", p.leaf_key}, {"nodes", nodes},
                     {"leaf_step", p.leaf_step < 0 ? json(nullptr) : json(p.leaf_step + 1)},
                     {"triangle_step", p.tri_step < 0 ? json(nullptr) : json(p.tri_step + 1)},
                     {"part_at_level", p.part_at < 0 ? json(nullptr) : json(p.part_at)},
                     {"part_why", p.part_why}});
  }
  j["path_prim"] = e.path_prim == kNoHit ? json(nullptr) : json(e.path_prim);
  j["paths"] = paths;
  json tris = json::array();
  for (const TriExplain& x : e.tris) {
    const TriTestDetail& f = x.f;
    tris.push_back({{"prim", x.prim},
                    {"vertices", json::array({vj(x.v[0]), vj(x.v[1]), vj(x.v[2])})},
                    {"float", {{"sheared", json::array({fj(f.ax), fj(f.ay), fj(f.bx), fj(f.by), fj(f.cx), fj(f.cy)})},
                               {"uvw", json::array({fj(f.u0), fj(f.v0), fj(f.w0)})},
                               {"bound", fj(f.bound)},
                               {"exact_edges", f.exact_edges},
                               {"exact_signs", json::array({f.exact_sign[0], f.exact_sign[1], f.exact_sign[2]})},
                               {"uvw_used", json::array({fj(f.u), fj(f.v), fj(f.w)})},
                               {"t", fj(f.t)},
                               {"outcome", outcome_words(f.outcome)}}},
                    {"double", {{"edge_functions", json::array({x.e_bc, x.e_ca, x.e_ab})},
                                {"t", x.t_double},
                                {"hit", x.hit_double}}},
                    {"exact", {{"edge_signs", json::array({x.exact_edge[0], x.exact_edge[1], x.exact_edge[2]})},
                               {"t", x.exact_t},
                               {"hit", x.exact_hit}}}});
  }
  j["triangles"] = tris;
  return j;
}

}  // namespace ts
