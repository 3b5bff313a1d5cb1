// The golden traversal model: every method against Embree, same leaves in the
// same order, and hand-derived lookup counts on a small tree.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "golden/golden.h"
#include "rays/rays.h"
#include "test_util.h"

using namespace ts;

namespace {

// A complete tree of `levels` levels along the x axis: leaf i spans
// x in [i, i+0.5], y and z in [-1, 1]; its one triangle lies at y < -0.5 so a
// ray at y = z = 0.9 along +x hits every box and no triangle. Near child is
// always the left one, so leaves are visited 0, 1, 2, ... in order.
Bvh line_tree(int levels) {
  Bvh b;
  b.options.max_leaf_size = 1;
  const int leaves = 1 << levels;
  b.source_triangles = leaves;
  for (int i = 0; i < leaves; ++i) {
    Tri t{};
    t.v0 = {float(i), -1.0f, -1.0f};
    t.v1 = {float(i) + 0.5f, -1.0f, -1.0f};
    t.v2 = {float(i), -0.6f, 1.0f};
    t.prim = static_cast<uint32_t>(i);
    b.tris.push_back(t);
    b.leaves.push_back({static_cast<uint32_t>(i), 1});
  }
  // Build bottom-up: level arrays of refs and boxes.
  std::vector<NodeRef> refs;
  std::vector<Aabb> boxes;
  for (int i = 0; i < leaves; ++i) {
    refs.push_back(leaf_ref(static_cast<uint32_t>(i)));
    boxes.push_back(Aabb{{float(i), -1, -1}, {float(i) + 0.5f, 1, 1}});
  }
  while (refs.size() > 1) {
    std::vector<NodeRef> up;
    std::vector<Aabb> upb;
    for (std::size_t i = 0; i < refs.size(); i += 2) {
      Node n{};
      n.set_child_box(0, boxes[i]);
      n.set_child_box(1, boxes[i + 1]);
      n.child[0] = refs[i];
      n.child[1] = refs[i + 1];
      up.push_back(static_cast<NodeRef>(b.nodes.size()));
      b.nodes.push_back(n);
      Aabb u = boxes[i];
      u.grow(boxes[i + 1]);
      upb.push_back(u);
    }
    refs = up;
    boxes = upb;
  }
  b.root = refs[0];
  finish_layout(b);
  return b;
}

SceneView view_of(const Bvh& b, const PerfectHash& h) {
  const HashView hv = h.view();
  return scene_view(b, &hv);
}

TraversalCounts run_one(const SceneView& v, Method m, uint32_t blocks, const Ray& r) {
  CountingHooks hooks;
  TraversalParams p;
  p.method = m;
  p.blocks = blocks;
  const Hit h = traverse(v, r, p, hooks);
  EXPECT_FALSE(h.hit());
  EXPECT_EQ(h.status, kStatusOk);
  hooks.end_ray();
  return hooks.c;
}

TEST(HandTree, BacktrackCountsDerivedByHand) {
  const Bvh b = line_tree(3);
  ASSERT_EQ(validate_bvh(b), "");
  const PerfectHash h = build_bvh_hash(b, HashOptions{});
  const SceneView v = view_of(b, h);
  const Ray r{{-1.0f, 0.9f, 0.9f}, 0.0f, {1.0f, 0.0f, 0.0f}, INFINITY};
  // All 8 leaves are visited in order. After leaf i (i = 0..6) the ray
  // backtracks by ctz(i+1) levels: 0,1,0,2,0,1,0. Four to a sibling, two to
  // an uncle, one to a grand uncle; 7 node fetches (all inner nodes), 8 leaves.
  const TraversalCounts none = run_one(v, Method::Hash, 0, r);
  EXPECT_EQ(none.node_fetches, 7u);
  EXPECT_EQ(none.leaves, 8u);
  EXPECT_EQ(none.backtracks[0], 4u);
  EXPECT_EQ(none.backtracks[1], 2u);
  EXPECT_EQ(none.backtracks[2], 1u);
  EXPECT_EQ(none.by_source[int(Source::Hash)], 7u);
  // Postponed register: serves every step to a sibling (4).
  const TraversalCounts post = run_one(v, Method::Hash, kBlockPostponed, r);
  EXPECT_EQ(post.by_source[int(Source::Postponed)], 4u);
  EXPECT_EQ(post.by_source[int(Source::Hash)], 3u);
  // Uncle link: after leaves 1 and 5 the target is the uncle of the leaf,
  // held in the padding of its parent (the last fetched node): 2 lookups saved.
  const TraversalCounts unc = run_one(v, Method::Hash, kBlockPostponed | kBlockUncle, r);
  EXPECT_EQ(unc.by_source[int(Source::Postponed)], 4u);
  EXPECT_EQ(unc.by_source[int(Source::Uncle)], 2u);
  EXPECT_EQ(unc.by_source[int(Source::Hash)], 1u);
  // Grand uncle: after leaf 3, two levels up: the last hash lookup goes.
  const TraversalCounts all = run_one(v, Method::Hash, kBlockPostponed | kBlockUncle | kBlockGrandUncle, r);
  EXPECT_EQ(all.by_source[int(Source::GrandUncle)], 1u);
  EXPECT_EQ(all.by_source[int(Source::Hash)], 0u);
  // Without the register, the uncle link does not serve distance 0 from a
  // leaf: the 4 sibling steps stay hash lookups.
  const TraversalCounts ug = run_one(v, Method::Hash, kBlockUncle | kBlockGrandUncle, r);
  EXPECT_EQ(ug.by_source[int(Source::Uncle)], 2u);
  EXPECT_EQ(ug.by_source[int(Source::GrandUncle)], 1u);
  EXPECT_EQ(ug.by_source[int(Source::Hash)], 4u);
  // Each block's saving is exactly the hash lookups it removed.
  for (const auto* c : {&post, &unc, &all, &ug}) {
    const uint64_t served = c->by_source[int(Source::Postponed)] + c->by_source[int(Source::Uncle)] +
                            c->by_source[int(Source::GrandUncle)];
    EXPECT_EQ(none.by_source[int(Source::Hash)] - c->by_source[int(Source::Hash)], served);
  }
  // Restart: a backtrack to level L fetches L nodes from the root. Targets
  // are at levels 3,2,3,1,3,2,3: 17 nodes.
  const TraversalCounts rs = run_one(v, Method::Restart, 0, r);
  EXPECT_EQ(rs.restart_nodes, 17u);
  // Parent: a backtrack by n climbs n+1 links: 1+2+1+3+1+2+1 = 11.
  const TraversalCounts pa = run_one(v, Method::Parent, 0, r);
  EXPECT_EQ(pa.parent_steps, 11u);
  // Stack: 7 pushes (one per inner node, both children hit), at most 3 deep.
  const TraversalCounts st = run_one(v, Method::Stack, 0, r);
  EXPECT_EQ(st.by_source[int(Source::Stack)], 7u);
  EXPECT_EQ(st.max_stack, 3u);
}

TEST(HandTree, BacktrackFromAnInnerNodeWithNoChildHit) {
  // Make the ray miss both children of the node of key 3 (right half): move
  // the ray's y so it passes above leaves 4..7 only if their boxes are lower.
  Bvh b = line_tree(2);  // leaves 0..3, inner keys 1, 2, 3
  // Shrink the boxes of leaves 2 and 3 (children of key 3) below the ray.
  const NodeRef k3 = b.nodes[b.root].child[1];
  Node& n3 = b.nodes[k3];
  for (int c = 0; c < 2; ++c) {
    Aabb box = n3.child_box(c);
    box.hi.y = 0.5f;
    n3.set_child_box(c, box);
  }
  finish_layout(b);
  const PerfectHash h = build_bvh_hash(b, HashOptions{});
  const SceneView v = view_of(b, h);
  const Ray r{{-1.0f, 0.9f, 0.9f}, 0.0f, {1.0f, 0.0f, 0.0f}, INFINITY};
  // Leaves 0, 1 visited; backtrack 0 (to leaf 1), backtrack 1 to key 3;
  // node 3 fetched, no child hit, trail empty: done. 3 fetches, 2 leaves.
  const TraversalCounts c = run_one(v, Method::Hash, kBlockPostponed | kBlockUncle | kBlockGrandUncle, r);
  EXPECT_EQ(c.node_fetches, 3u);
  EXPECT_EQ(c.leaves, 2u);
  EXPECT_EQ(c.by_source[int(Source::Postponed)], 1u);
  EXPECT_EQ(c.by_source[int(Source::Uncle)], 1u);
  EXPECT_EQ(c.by_source[int(Source::Hash)], 0u);
}

// Leaf sequences of stack, restart, parent and hash (without tmask) agree ray
// by ray: they differ only in how they find their way back.
void expect_same_leaf_order(const std::string& spec, RayType type) {
  const auto& b = test::built(spec);
  const SceneView v = b.view();
  RayOptions o;
  o.width = 96;
  o.height = 72;
  const RayBatch batch = make_rays(type, b.scene, b.bvh, v, o);
  ASSERT_GT(batch.rays.size(), 100u);
  const std::vector<MethodConfig> cfgs = {{Method::Stack, 0},
                                          {Method::Restart, 0},
                                          {Method::Parent, 0},
                                          {Method::Hash, 0},
                                          {Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed}};
  for (std::size_t i = 0; i < batch.rays.size(); ++i) {
    std::vector<NodeRef> ref_order;
    for (std::size_t c = 0; c < cfgs.size(); ++c) {
      CountingHooks hooks;
      std::vector<NodeRef> order;
      hooks.leaf_order = &order;
      trace_one(v, batch, i, cfgs[c], hooks);
      if (c == 0)
        ref_order = order;
      else
        ASSERT_EQ(order, ref_order) << spec << " ray " << i << " " << cfgs[c].name();
    }
  }
}

TEST(LeafOrder, SameForAllMethodsOnRealScenes) {
  TS_REQUIRE_SHARED_SCENES();
  for (const char* s : {"bunny.glb", "conference.glb"})
    for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse})
      expect_same_leaf_order(test::shared_scene(s), t);
}

TEST(LeafOrder, SameForAllMethodsOnTheDefaultScene) {
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) expect_same_leaf_order("default", t);
}

// Zero mismatches against Embree, for every method and block combination.
void expect_matches_embree(const std::string& spec, uint32_t w, uint32_t h, const char* camera = nullptr) {
  const auto& b = test::built(spec);
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    RayOptions o;
    o.width = w;
    o.height = h;
    if (camera) o.camera = parse_camera(camera);
    const RayBatch batch = make_rays(t, b.scene, b.bvh, v, o);
    const auto expect = ref.trace(batch, 0);
    for (const MethodConfig& cfg : all_method_configs()) {
      const CheckResult r = run_check(b.scene, b.bvh, v, batch, expect, cfg, 0);
      ASSERT_EQ(r.refused, "");
      EXPECT_EQ(r.mismatches, 0u) << spec << " " << ray_type_name(t) << " " << cfg.name() << ": "
                                  << (r.examples.empty() ? "" : r.examples[0]);
      EXPECT_EQ(r.rays, batch.rays.size());
    }
  }
}

class EmbreeCheck : public ::testing::TestWithParam<std::string> {};

TEST_P(EmbreeCheck, ZeroMismatchesEveryMethodAndBlock) {
  TS_REQUIRE_SHARED_SCENE(GetParam());
  // The default run uses 64x48 primary rays per scene; the labelled long run
  // (test_traversal_long) uses at least 64k rays of each type.
  expect_matches_embree(test::shared_scene(GetParam()), 64, 48);
}

INSTANTIATE_TEST_SUITE_P(All, EmbreeCheck, ::testing::ValuesIn(test::shared_scene_files()), [](const auto& info) {
  std::string n = info.param;
  for (char& c : n)
    if (c == '.') c = '_';
  return n;
});

TEST(EmbreeCheckInside, ConferenceFromInsideTheRoom) {
  TS_REQUIRE_SHARED_SCENES();
  // Big floor and wall triangles seen from close by: the case where float t
  // loses precision (sim/core/ray.h recomputes it in double).
  expect_matches_embree(test::shared_scene("conference.glb"), 96, 72, "0,300,0,1000,200,300,0,1,0,60");
}

TEST(EmbreeCheckProcedural, ZeroMismatchesEveryMethodAndBlock) {
  for (const char* s : {"default", "hairball", "grid", "tetra", "plates", "plates:dup=1,overlap=1"})
    expect_matches_embree(s, 64, 48);
}

// Exactly duplicated plates and partly overlapping coplanar ones: Embree and
// we pick different triangles at one point, and the check must count those
// as exact ties, apart from mismatches and with examples in its JSON.
TEST(EmbreeCheckProcedural, CoincidentFacesAreTiesNotMismatches) {
  const auto& b = test::built("plates:dup=1,overlap=1");
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  RayOptions o;
  o.width = 96;
  o.height = 72;
  const RayBatch batch = make_rays(RayType::Primary, b.scene, b.bvh, v, o);
  const auto expect = ref.trace(batch, 0);
  for (const MethodConfig& cfg : {MethodConfig{Method::Stack, 0}, MethodConfig{Method::Hash, kAllBlocks}}) {
    const CheckResult r = run_check(b.scene, b.bvh, v, batch, expect, cfg, 0);
    EXPECT_EQ(r.mismatches, 0u) << cfg.name() << ": " << (r.examples.empty() ? "" : r.examples[0]);
    EXPECT_GT(r.equal_t_ties, 0u) << cfg.name();
    ASSERT_FALSE(r.tie_examples.empty());
    const nlohmann::json j = r.to_json();
    EXPECT_EQ(j.at("equal_t_ties_other_surface").get<uint64_t>(), r.equal_t_ties);
    EXPECT_EQ(j.at("mismatches").get<uint64_t>(), 0u);
    EXPECT_FALSE(j.at("equal_t_tie_examples").empty());
  }
}

// Dragon's primary ray 431864 at 1024x768: Embree names prim 417071 at
// t 0.3026315, a triangle the ray misses in exact arithmetic; ours (422941)
// is hit exactly at that t. The check must count it as Embree's error, say
// why, and not as a mismatch; and with our answer replaced by a triangle the
// ray hits exactly but farther, it must be a mismatch (the rule may not hide
// a closer surface we skipped).
TEST(EmbreeCheckConfirmed, EmbreeTriangleMissedExactlyIsEmbreesError) {
  TS_REQUIRE_SHARED_SCENES();
  const auto& b = test::built(test::shared_scene("dragon.glb"));
  const SceneView v = b.view();
  RayOptions o;
  o.width = 1024;
  o.height = 768;
  const RayBatch all = make_rays(RayType::Primary, b.scene, b.bvh, v, o);
  ASSERT_GT(all.rays.size(), 431864u);
  RayBatch one;
  one.type = RayType::Primary;
  one.rays = {all.rays[431864]};
  one.pixel = {all.pixel[431864]};
  one.width = 1;
  one.height = 1;
  one.spp = 1;
  EmbreeReference ref(b.scene);
  std::vector<RefHit> expect = ref.trace(one, 0);
  ASSERT_EQ(expect.size(), 1u);
  const MethodConfig hash{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed};
  const CheckResult r = run_check(b.scene, b.bvh, v, one, expect, hash, 1);
  if (r.reference_misses == 0 && r.mismatches == 0)
    GTEST_SKIP() << "skipped: Embree now agrees on this ray (prim " << expect[0].prim
                 << "), so the rule is not exercised";
  EXPECT_EQ(r.mismatches, 0u) << (r.examples.empty() ? "" : r.examples[0]);
  ASSERT_EQ(r.reference_misses, 1u);
  EXPECT_NE(r.reference_examples.at(0).find("is missed in exact arithmetic"), std::string::npos)
      << r.reference_examples.at(0);
  // Ours replaced by a farther triangle on the same ray: never excused.
  NullHooks none;
  const Hit ours = trace_one(v, one, 0, hash, none);
  const Ray& ray = one.rays[0];
  const RayPre pre = precompute(ray);
  Hit farther;
  for (const Tri& t : b.bvh.tris) {
    float tt, uu, vv;
    if (t.prim != ours.prim && tri_test(pre, ray, t, INFINITY, &tt, &uu, &vv) && tt > ours.t * 1.001f) {
      farther.prim = t.prim;
      farther.t = tt;
      break;
    }
  }
  ASSERT_NE(farther.prim, kNoHit) << "the ray crosses the dragon: there is a farther triangle";
  const RayVerdict w = judge_ray(b.scene, ray, false, farther, expect[0]);
  EXPECT_EQ(w.kind, VerdictKind::Mismatch) << w.why;
}

TEST(Rays, DeterministicAndSecondaryCountsAddUp) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  RayOptions o;
  o.width = 64;
  o.height = 48;
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch x = make_rays(t, b.scene, b.bvh, v, o);
    const RayBatch y = make_rays(t, b.scene, b.bvh, v, o);
    ASSERT_EQ(x.rays.size(), y.rays.size());
    EXPECT_EQ(0, std::memcmp(x.rays.data(), y.rays.data(), x.rays.size() * sizeof(Ray)));
    if (t != RayType::Primary) {
      EXPECT_EQ(x.rays.size() + x.not_generated, 64u * 48u);
    }
  }
  o.seed = 2;
  const RayBatch d1 = make_rays(RayType::Diffuse, b.scene, b.bvh, v, o);
  o.seed = 3;
  const RayBatch d2 = make_rays(RayType::Diffuse, b.scene, b.bvh, v, o);
  EXPECT_NE(0, std::memcmp(d1.rays.data(), d2.rays.data(), std::min(d1.rays.size(), d2.rays.size()) * sizeof(Ray)));
}

// The check of rays made a window at a time gives what the check of the
// batch made whole gives, for any window and number of threads: counts,
// state bits, and the first examples, named by their place in the batch.
// Embree here traces the scene less every 23rd triangle (moved far away), so
// the rays that hit those differ, a few in each window, and the examples
// come from several windows.
TEST(Check, StreamedEqualsTheCheckOfTheBatchMadeWhole) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  Scene thinned = b.scene;
  for (std::size_t t = 0; t < thinned.triangle_count(); t += 23)
    for (int k = 0; k < 3; ++k) thinned.positions[3 * t + k] = thinned.positions[3 * t + k] + Vec3{1e6f, 1e6f, 1e6f};
  EmbreeReference ref(thinned);
  RayOptions o;
  o.width = 40;
  o.height = 30;
  o.spp = 2;
  o.seed = 9;
  const std::vector<MethodConfig> cfgs = {{Method::Stack, 0}, {Method::Parent, 0}, {Method::Hash, kAllBlocks}};
  auto same = [](const CheckResult& x, const CheckResult& y) {
    EXPECT_EQ(x.refused, y.refused);
    EXPECT_EQ(x.rays, y.rays);
    EXPECT_EQ(x.mismatches, y.mismatches);
    EXPECT_EQ(x.reference_misses, y.reference_misses);
    EXPECT_EQ(x.equal_t_ties, y.equal_t_ties);
    EXPECT_EQ(x.examples, y.examples);
    EXPECT_EQ(x.reference_examples, y.reference_examples);
    EXPECT_EQ(x.tie_examples, y.tie_examples);
    EXPECT_EQ(x.counts.to_json(), y.counts.to_json());
    EXPECT_EQ(x.bits.to_json(), y.bits.to_json());
  };
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    SCOPED_TRACE(ray_type_name(t));
    const RayBatch batch = make_rays(t, b.scene, b.bvh, v, o);
    const std::vector<RefHit> expect = ref.trace(batch, 2);
    std::vector<CheckResult> whole;
    for (const MethodConfig& cfg : cfgs) whole.push_back(run_check(b.scene, b.bvh, v, batch, expect, cfg, 2));
    // Our hits on triangles Embree lacks count as mismatches or, where ours is
    // closer and exact arithmetic confirms it, as Embree's misses: either way
    // more than the five examples kept.
    ASSERT_GT(whole[0].mismatches + whole[0].reference_misses, 5u) << "the thinned reference must disagree more";
    const RayGenerator gen(t, b.scene, b.bvh, v, o);
    for (uint64_t window : {uint64_t(1), uint64_t(7), uint64_t(1000), uint64_t(1) << 20})
      for (unsigned threads : {1u, 3u}) {
        SCOPED_TRACE(fmt::format("window {} threads {}", window, threads));
        const StreamedCheck s = run_check_streamed(b.scene, b.bvh, v, gen, ref, cfgs, threads, window);
        EXPECT_EQ(s.rays, batch.rays.size());
        EXPECT_EQ(s.not_generated, batch.not_generated);
        ASSERT_EQ(s.results.size(), cfgs.size());
        for (std::size_t c = 0; c < cfgs.size(); ++c) {
          SCOPED_TRACE(cfgs[c].name());
          same(s.results[c], whole[c]);
        }
      }
  }
}

// The batch made range by range, with any cuts, is the batch made whole: the
// same rays bit for bit, pixels, resume points and triangles left, and the
// same not-generated count; count() agrees on any number of threads.
TEST(Rays, GeneratorRangesMakeTheBatchMadeWhole) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  RayOptions o;
  o.width = 40;
  o.height = 30;
  o.spp = 3;
  o.seed = 5;
  o.light_radius = 0.05f * length(b.scene.bounds.extent());
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    SCOPED_TRACE(ray_type_name(t));
    const RayBatch whole = make_rays(t, b.scene, b.bvh, v, o);
    const RayGenerator gen(t, b.scene, b.bvh, v, o);
    ASSERT_EQ(gen.primary_count(), 40u * 30u * 3u);
    if (t != RayType::Primary) {
      // Misses shift every later ray's place: the case a range must get right.
      ASSERT_GT(whole.not_generated, 0u) << "the default scene's camera sees no background";
    }
    for (unsigned threads : {1u, 3u}) {
      const RayGenerator::Count c = gen.count(threads);
      EXPECT_EQ(c.rays, whole.rays.size());
      EXPECT_EQ(c.not_generated, whole.not_generated);
    }
    for (uint64_t cut : {uint64_t(1), uint64_t(7), uint64_t(1000), gen.primary_count()}) {
      SCOPED_TRACE(cut);
      RayBatch parts = gen.empty_batch();
      for (uint64_t i = 0; i < gen.primary_count(); i += cut)
        gen.append(i, std::min(gen.primary_count(), i + cut), parts);
      EXPECT_EQ(parts.type, whole.type);
      EXPECT_EQ(parts.not_generated, whole.not_generated);
      ASSERT_EQ(parts.rays.size(), whole.rays.size());
      EXPECT_EQ(0, std::memcmp(parts.rays.data(), whole.rays.data(), whole.rays.size() * sizeof(Ray)));
      EXPECT_EQ(parts.pixel, whole.pixel);
      EXPECT_EQ(parts.origin_prim, whole.origin_prim);
      ASSERT_EQ(parts.resume.size(), whole.resume.size());
      for (std::size_t i = 0; i < whole.resume.size(); ++i) {
        const ResumePoint &x = parts.resume[i], &y = whole.resume[i];
        ASSERT_TRUE(x.node == y.node && x.key == y.key && x.trail == y.trail && x.next_tri == y.next_tri &&
                    x.valid == y.valid)
            << "resume point of ray " << i;
      }
    }
  }
}

TEST(Resume, PauseAndResumeWithTheSameRayFindsEveryHit) {
  // An any-hit ray paused at each hit and resumed with the old trail (same
  // origin and direction: transparency) must enumerate exactly the triangles
  // the ray crosses, each once.
  const auto& b = test::built("hairball");
  const SceneView v = b.view();
  RayOptions o;
  o.width = 16;
  o.height = 12;
  const RayBatch batch = primary_rays(b.scene, o);
  for (const Ray& r : batch.rays) {
    std::vector<uint32_t> brute;
    const RayPre pre = precompute(r);
    for (const Tri& t : b.bvh.tris) {
      float tt, u, vv;
      if (tri_test(pre, r, t, INFINITY, &tt, &u, &vv)) brute.push_back(t.prim);
    }
    std::vector<uint32_t> found;
    TraversalParams p;
    p.method = Method::Hash;
    p.blocks = kAllBlocks;
    p.any_hit = true;
    ResumePoint at;
    NullHooks none;
    Hit h = traverse(v, r, p, none, nullptr, &at);
    while (h.hit()) {
      found.push_back(h.prim);
      ASSERT_TRUE(at.valid);
      // Continue with the same ray from where it paused.
      h = traverse(v, r, p, none, &at, &at);
      ASSERT_LT(found.size(), brute.size() + 1);
    }
    std::sort(brute.begin(), brute.end());
    std::sort(found.begin(), found.end());
    EXPECT_EQ(found, brute);
  }
}

TEST(Refusal, DepthBeyondTheRegisters) {
  EXPECT_EQ(method_refusal(Method::Stack, 64, true), "");
  EXPECT_THAT(method_refusal(Method::Stack, 65, true), ::testing::HasSubstr("stack"));
  EXPECT_EQ(method_refusal(Method::Hash, 63, true), "");
  EXPECT_THAT(method_refusal(Method::Hash, 64, true), ::testing::HasSubstr("65-bit key"));
  EXPECT_THAT(method_refusal(Method::Parent, 65, true), ::testing::HasSubstr("65-bit trail"));
  EXPECT_EQ(method_refusal(Method::Parent, 64, true), "");
}

}  // namespace
