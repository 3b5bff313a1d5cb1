// The unit model's functional check: the slot registers follow the events
// exactly as the traversal core does, a tampered event stream stops the run
// naming the ray, and the watchdog turns a wedged unit into an error naming it.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "bvh/bvh.h"
#include "golden/stats.h"
#include "hash/mphf.h"
#include "scene/scene.h"
#include "test_rtl_util.h"

namespace ts::rtl::test {
namespace {

std::string run_error(Workload& w, const nlohmann::json& overrides = nlohmann::json::object()) {
  try {
    run_cycle(w, cfg(overrides));
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

std::unique_ptr<Workload> three_rays(Method m, uint32_t blocks) {
  uint32_t x = 0;
  static const Toy t = build(complete(3, false, &x));
  return record(t, m, blocks, {x_ray(), x_ray(), x_ray()});
}

Event* find_event(Workload& w, std::size_t ray, EventKind k, int nth = 0) {
  for (Event& e : w.source.events_of(ray))
    if (e.kind == static_cast<uint8_t>(k) && nth-- == 0) return &e;
  return nullptr;
}

TEST(RtlCheck, UntamperedStreamsPass) {
  for (Method m : {Method::Stack, Method::Restart, Method::Parent, Method::Hash}) {
    auto w = three_rays(m, kAllBlocks & ~kBlockResume);
    EXPECT_EQ(run_error(*w), "") << method_name(m);
  }
}

TEST(RtlCheck, ABacktrackWithAWrongDistanceIsCaughtWithTheRay) {
  auto w = three_rays(Method::Hash, 0);
  Event* b = find_event(*w, 1, EventKind::Backtrack, 1);
  ASSERT_NE(b, nullptr);
  b->a += 1;
  const std::string e = run_error(*w);
  EXPECT_NE(e.find("trace check failed: ray 1 (slot 1)"), std::string::npos) << e;
  EXPECT_NE(e.find("distance"), std::string::npos) << e;
  EXPECT_NE(e.find("ctz(trail)"), std::string::npos) << e;
}

TEST(RtlCheck, ABacktrackWithAWrongKeyOrSourceIsCaught) {
  auto w = three_rays(Method::Hash, kBlockPostponed | kBlockUncle | kBlockGrandUncle);
  Event* b = find_event(*w, 2, EventKind::Backtrack);
  ASSERT_NE(b, nullptr);
  b->u64 ^= 2;
  std::string e = run_error(*w);
  EXPECT_NE(e.find("ray 2"), std::string::npos) << e;
  EXPECT_NE(e.find("key"), std::string::npos) << e;

  // The first backtrack is to the sibling, held in the postponed-node register.
  w = three_rays(Method::Hash, kBlockPostponed | kBlockUncle | kBlockGrandUncle);
  b = find_event(*w, 0, EventKind::Backtrack);
  ASSERT_EQ(b->b, static_cast<uint16_t>(Source::Postponed));
  b->b = static_cast<uint16_t>(Source::Uncle);
  e = run_error(*w);
  EXPECT_NE(e.find("ray 0"), std::string::npos) << e;
  EXPECT_NE(e.find("via uncle, but the unit finds it via postponed"), std::string::npos) << e;
}

TEST(RtlCheck, ADescendThatIsNotFollowedByItsChildIsCaught) {
  auto w = three_rays(Method::Restart, 0);
  // Make the node fetched after the first Descend a different one.
  auto ev = w->source.events_of(1);
  for (std::size_t i = 0; i + 1 < ev.size(); ++i)
    if (ev[i].kind == static_cast<uint8_t>(EventKind::Descend) &&
        ev[i + 1].kind == static_cast<uint8_t>(EventKind::NodeFetch)) {
      ev[i + 1].ref += 1;
      break;
    }
  const std::string e = run_error(*w);
  EXPECT_NE(e.find("ray 1"), std::string::npos) << e;
  EXPECT_NE(e.find("but the trace fetches"), std::string::npos) << e;
}

TEST(RtlCheck, AResultThatDisagreesWithTheRayRecordIsCaught) {
  const Toy t = build(inner(leaf({tri_at(1, 0, true, 7)}), leaf({tri_at(2, 0, true, 8)})));
  auto w = record(t, Method::Hash, kAllBlocks & ~kBlockResume, {x_ray(), x_ray()});
  ASSERT_EQ(w->source.record(1).prim, 7u);
  w->source.record(1).prim = 8;
  std::string e = run_error(*w);
  EXPECT_NE(e.find("ray 1"), std::string::npos) << e;
  EXPECT_NE(e.find("the ray record has primitive 8"), std::string::npos) << e;
  w->source.record(1).prim = kNoHit;
  e = run_error(*w);
  EXPECT_NE(e.find("but the ray record says the ray missed"), std::string::npos) << e;
}

TEST(RtlCheck, TruncatedAndOutOfRangeStreamsAreCaught) {
  auto w = three_rays(Method::Parent, 0);
  Event* p = find_event(*w, 0, EventKind::ParentStep);
  ASSERT_NE(p, nullptr);
  p->ref = 0;  // the climb must start at the node just left
  std::string e = run_error(*w);
  EXPECT_NE(e.find("the climb goes on from"), std::string::npos) << e;

  w = three_rays(Method::Hash, 0);
  Event* h = find_event(*w, 0, EventKind::HashRead);
  h->ref = 1 << 20;
  e = run_error(*w);
  EXPECT_NE(e.find("|D|"), std::string::npos) << e;
}

TEST(RtlCheck, TheWatchdogNamesAWedgedUnit) {
  auto w = three_rays(Method::Hash, 0);
  for (int ff : {1, 0}) {
    const std::string e = run_error(*w, {{"memory", {{"latency", 1000000000000ull}}},
                                         {"watchdog", {{"cycles", 1000}}},
                                         {"sim", {{"fast_forward", ff}}}});
    SCOPED_TRACE(ff);
    EXPECT_NE(e.find("watchdog: no unit made progress for 1000 cycles"), std::string::npos) << e;
    EXPECT_NE(e.find("stuck unit: memory:"), std::string::npos) << e;
    EXPECT_NE(e.find("nodes at 0x0 for slot 0"), std::string::npos) << e;
    EXPECT_NE(e.find("ray 0 (slot 0)"), std::string::npos) << e;
    EXPECT_NE(e.find("node_fetch:"), std::string::npos) << e;
  }
}

// A scene of random triangles built by Embree, rays in random directions:
// the model's counts must equal the golden CountingHooks for every method.
struct RandomScene {
  Scene scene;
  Bvh bvh;
  PerfectHash hash;
  SceneView view;
  std::vector<Ray> rays;
};

const RandomScene& random_scene() {
  static const RandomScene* s = [] {
    auto* r = new RandomScene;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int i = 0; i < 3000; ++i) {
      const Vec3 c{u(rng), u(rng), u(rng)};
      for (int k = 0; k < 3; ++k) {
        const Vec3 p{c.x + 0.05f * (u(rng) - 0.5f), c.y + 0.05f * (u(rng) - 0.5f), c.z + 0.05f * (u(rng) - 0.5f)};
        r->scene.positions.push_back(p);
        r->scene.bounds.grow(p);
      }
    }
    r->scene.name = "random";
    r->scene.source = "procedural";
    r->bvh = build_bvh(r->scene, BuildOptions{});
    r->hash = build_bvh_hash(r->bvh, HashOptions{});
    r->view.nodes = r->bvh.nodes.data();
    r->view.leaves = r->bvh.leaves.data();
    r->view.tris = r->bvh.tris.data();
    r->view.node_parent = r->bvh.node_parent.data();
    r->view.leaf_parent = r->bvh.leaf_parent.data();
    r->view.node_count = static_cast<uint32_t>(r->bvh.nodes.size());
    r->view.leaf_count = static_cast<uint32_t>(r->bvh.leaves.size());
    r->view.tri_count = static_cast<uint32_t>(r->bvh.tris.size());
    r->view.root = r->bvh.root;
    r->view.depth = r->bvh.depth;
    r->view.hash = r->hash.view();
    for (int i = 0; i < 300; ++i) {
      Ray ray;
      ray.org = {u(rng) * 3 - 1, u(rng) * 3 - 1, -1.0f};
      const Vec3 to{u(rng), u(rng), u(rng)};
      ray.dir = normalize(to - ray.org);
      ray.tmin = 0;
      ray.tmax = 1e30f;
      r->rays.push_back(ray);
    }
    return r;
  }();
  return *s;
}

TraversalCounts golden_counts(const RandomScene& s, const TraversalParams& prm, std::span<const Ray> rays,
                              std::span<const ResumePoint> resume = {}) {
  CountingHooks h;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const ResumePoint* start = i < resume.size() ? &resume[i] : nullptr;
    traverse(s.view, rays[i], prm, h, start);
    h.end_ray();
  }
  return h.c;
}

void expect_same_counts(const nlohmann::json& r, const TraversalCounts& g) {
  EXPECT_EQ(r["rays"].get<uint64_t>(), g.rays);
  EXPECT_EQ(r["traversal"]["node_fetches"].get<uint64_t>(), g.node_fetches);
  EXPECT_EQ(r["traversal"]["leaves"].get<uint64_t>(), g.leaves);
  EXPECT_EQ(r["traversal"]["tri_tests"].get<uint64_t>(), g.tri_tests);
  EXPECT_EQ(r["backtracks"]["0"].get<uint64_t>(), g.backtracks[0]);
  EXPECT_EQ(r["backtracks"]["1"].get<uint64_t>(), g.backtracks[1]);
  EXPECT_EQ(r["backtracks"]["2"].get<uint64_t>(), g.backtracks[2]);
  EXPECT_EQ(r["backtracks"]["3+"].get<uint64_t>(), g.backtracks[3]);
  EXPECT_EQ(r["lookups"]["hash"].get<uint64_t>(), g.by_source[int(Source::Hash)]);
  EXPECT_EQ(r["lookups"]["postponed"].get<uint64_t>(), g.by_source[int(Source::Postponed)]);
  EXPECT_EQ(r["lookups"]["uncle"].get<uint64_t>(), g.by_source[int(Source::Uncle)]);
  EXPECT_EQ(r["lookups"]["grand_uncle"].get<uint64_t>(), g.by_source[int(Source::GrandUncle)]);
  EXPECT_EQ(r["lookups"]["restart_nodes"].get<uint64_t>(), g.restart_nodes);
  EXPECT_EQ(r["lookups"]["parent_steps"].get<uint64_t>(), g.parent_steps);
  EXPECT_EQ(r["lookups"]["stack_pops"].get<uint64_t>(), g.by_source[int(Source::Stack)]);
  EXPECT_EQ(r["traversal"]["tmask_culled_levels"].get<uint64_t>(), g.tmask_culled);
  EXPECT_EQ(r["traversal"]["stack"]["max_entries"].get<uint64_t>(), g.max_stack);
}

TEST(RtlCheck, EveryMethodOnAnEmbreeTreeAgreesWithTheGoldenCounts) {
  const RandomScene& s = random_scene();
  ASSERT_GT(s.bvh.depth, 8u);
  struct Case {
    Method m;
    uint32_t blocks;
    const char* type;
  };
  const uint32_t nores = kAllBlocks & ~kBlockResume;
  const Case cases[] = {{Method::Stack, 0, "primary"},           {Method::Restart, 0, "primary"},
                        {Method::Parent, 0, "primary"},          {Method::Hash, 0, "primary"},
                        {Method::Hash, nores, "primary"},        {Method::Hash, kBlockUncle, "primary"},
                        {Method::Hash, kBlockGrandUncle, "primary"}, {Method::Hash, kBlockTMask | kBlockPostponed, "primary"},
                        {Method::Hash, nores, "shadow"},         {Method::Stack, 0, "shadow"}};
  for (const Case& c : cases) {
    TraversalParams prm;
    prm.method = c.m;
    prm.blocks = c.blocks;
    prm.any_hit = std::string(c.type) == "shadow";
    Workload w;
    record_rays(s.view, s.rays, prm, w.source);
    w.header = header_for(s.view, prm, c.type, s.hash.d_entry_bits, s.hash.t_entry_bits);
    SCOPED_TRACE(std::string(method_name(c.m)) + "[" + blocks_name(c.blocks) + "] " + c.type);
    const nlohmann::json r = run_cycle(w, cfg({{"unit", {{"ray_slots", 16}}}}));
    expect_same_counts(r, golden_counts(s, prm, s.rays));
    EXPECT_GT(r["traversal"]["rays_hit"].get<uint64_t>(), 0u);
    EXPECT_EQ(r["memory"]["nodes"]["requests"].get<uint64_t>(),
              r["traversal"]["node_fetches"].get<uint64_t>() + r["lookups"]["restart_nodes"].get<uint64_t>() +
                  r["lookups"]["parent_climbs"].get<uint64_t>());
    EXPECT_EQ(r["memory"]["triangles"]["requests"].get<uint64_t>(), r["traversal"]["tri_tests"].get<uint64_t>());
  }
}

TEST(RtlCheck, SkippingMatchesTickingOnAnEmbreeTree) {
  // The cycle-exactness of fast-forwarding on a real tree, for a roomy and a
  // cramped unit (tiny queues and caches, few misses in flight).
  const RandomScene& s = random_scene();
  const nlohmann::json cramped = {{"unit", {{"ray_slots", 7}}},
                                  {"cache", {{"nodes", {{"size_kib", 2}, {"ways", 2}}}, {"triangles", {{"size_kib", 1}}},
                                             {"hash", {{"size_kib", 0}}}, {"stack", {{"size_kib", 1}}}}},
                                  {"stack", {{"onchip_entries", 3}}},
                                  {"fetch", {{"queue_entries", 2}, {"outstanding", 3}}},
                                  {"tri", {{"fetch_outstanding", 2}, {"issue_interval", 2}}},
                                  {"dispatcher", {{"return_entries", 2}}},
                                  {"memory", {{"max_outstanding", 3}, {"bytes_per_cycle", 16}}}};
  const nlohmann::json slow = {{"unit", {{"ray_slots", 5}}},
                               {"hash", {{"placement", "sram"}, {"issue_interval", 3}, {"queue_entries", 1}}},
                               {"box", {{"issue_interval", 2}, {"latency", 3}}},
                               {"backtrack", {{"latency", 5}, {"queue_entries", 1}}},
                               {"leaf", {{"queue_entries", 1}}},
                               {"tri", {{"latency", 1}, {"queue_entries", 1}, {"fetch_queue_entries", 1}}},
                               {"dispatcher", {{"width", 1}, {"rays_per_cycle", 2}}},
                               {"memory", {{"latency", 3}, {"bytes_per_cycle", 1}}}};
  // Pipelines that empty before they may issue again: work arrives while a
  // unit holds nothing and cannot take it yet, which its next event must
  // still include (its state changes then; Queue::arrival_after).
  const nlohmann::json gappy = {{"box", {{"latency", 1}, {"issue_interval", 5}}},
                                {"tri", {{"latency", 1}, {"issue_interval", 5}}},
                                {"hash", {{"latency", 1}, {"issue_interval", 20}}},
                                {"backtrack", {{"latency", 1}}}};
  for (Method m : {Method::Hash, Method::Stack, Method::Parent, Method::Restart}) {
    TraversalParams prm;
    prm.method = m;
    prm.blocks = kBlockUncle | kBlockPostponed;
    Workload w;
    record_rays(s.view, std::span<const Ray>(s.rays).first(120), prm, w.source);
    w.header = header_for(s.view, prm, "primary");
    for (const nlohmann::json& base : {nlohmann::json::object(), cramped, slow, gappy}) {
      nlohmann::json a = base, b = base;
      a["sim"]["fast_forward"] = 1;
      b["sim"]["fast_forward"] = 0;
      nlohmann::json ra = run_cycle(w, cfg(a)), rb = run_cycle(w, cfg(b));
      for (const char* k : {"sim_seconds", "sim_cpu_seconds", "node_visits_per_second", "host", "config"}) {
        ra.erase(k);
        rb.erase(k);
      }
      SCOPED_TRACE(method_name(m));
      EXPECT_EQ(json_diff(ra, rb), "");
    }
  }
}

TEST(RtlCheck, ResumedSecondaryRaysPassTheCheck) {
  const RandomScene& s = random_scene();
  // Primary hits, then one ray per hit from its point, starting in its leaf.
  TraversalParams prim;
  prim.method = Method::Hash;
  prim.blocks = kAllBlocks;
  std::vector<Ray> rays;
  std::vector<ResumePoint> resume;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (const Ray& r : s.rays) {
    NullHooks nh;
    const Hit h = traverse(s.view, r, prim, nh);
    if (!h.hit()) continue;
    Ray q;
    q.org = r.org + r.dir * (h.t * 0.999f);
    q.dir = normalize(Vec3{u(rng), u(rng), u(rng)});
    q.tmin = 1e-4f;
    q.tmax = 1e30f;
    rays.push_back(q);
    resume.push_back(resume_new_ray(h.leaf, h.leaf_key));
  }
  ASSERT_GT(rays.size(), 50u);
  for (const char* type : {"diffuse", "shadow"}) {
    TraversalParams prm = prim;
    prm.any_hit = std::string(type) == "shadow";
    Workload w;
    record_rays(s.view, rays, prm, w.source, resume);
    w.header = header_for(s.view, prm, type);
    SCOPED_TRACE(type);
    const nlohmann::json r = run_cycle(w, cfg({}));
    expect_same_counts(r, golden_counts(s, prm, rays, resume));
  }
}

}  // namespace
}  // namespace ts::rtl::test
