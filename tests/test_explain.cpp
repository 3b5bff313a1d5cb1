// The ray explainer (check --ray N --explain): its steps are the core's hook
// calls, its path leads to the leaf holding the triangle, and it says where
// our traversal left a triangle behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>

#include "cli/common.h"
#include "golden/explain.h"
#include "golden/stats.h"
#include "rays/rays.h"
#include "test_util.h"

using namespace ts;
using ::testing::HasSubstr;

namespace {

std::vector<MethodConfig> some_configs() {
  return {{Method::Stack, 0}, {Method::Restart, 0}, {Method::Parent, 0}, {Method::Hash, 0}, {Method::Hash, kAllBlocks}};
}

TEST(Explain, StepsAreTheHookCallsOfTheTraversal) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  RayOptions o;
  o.width = 32;
  o.height = 24;
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = make_rays(type, b.scene, b.bvh, v, o);
    for (const MethodConfig& cfg : some_configs()) {
      for (std::size_t i = 0; i < batch.rays.size(); i += 37) {
        const Explanation e = explain_ray(b.scene, b.bvh, v, batch, i, cfg, ref);
        CountingHooks c;
        const Hit h = trace_one(v, batch, i, cfg, c);
        EXPECT_EQ(e.ours.prim, h.prim);
        EXPECT_EQ(e.ours.t, h.t);
        uint64_t nodes = 0, leaves = 0, tris = 0;
        for (const ExplainStep& s : e.steps) {
          nodes += s.kind == ExplainStep::Kind::Node;
          leaves += s.kind == ExplainStep::Kind::Leaf;
          tris += s.kind == ExplainStep::Kind::Tri;
          if (s.kind == ExplainStep::Kind::Node) {
            for (int k = 0; k < 2; ++k) EXPECT_EQ(s.hit[k], s.tnear[k] <= s.tfar[k]) << "step of node " << s.ref;
          }
        }
        EXPECT_EQ(nodes, c.c.node_fetches) << cfg.name() << " ray " << i;
        EXPECT_EQ(leaves, c.c.leaves) << cfg.name() << " ray " << i;
        EXPECT_EQ(tris, c.c.tri_tests) << cfg.name() << " ray " << i;
        EXPECT_EQ(e.verdict.kind, VerdictKind::Agree) << e.verdict.why;
        // Where ours and Embree agree on a triangle, its path does not part.
        if (type != RayType::Shadow && h.hit() && e.embree.prim == h.prim) {
          ASSERT_FALSE(e.paths.empty());
          EXPECT_EQ(e.paths[0].part_at, -2) << e.paths[0].part_why;
        }
      }
    }
  }
}

TEST(Explain, PathRunsFromTheRootToTheLeafHoldingTheTriangle) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  RayOptions o;
  o.width = 16;
  o.height = 12;
  const RayBatch batch = primary_rays(b.scene, o);
  int checked = 0;
  for (std::size_t i = 0; i < batch.rays.size(); i += 5) {
    const Explanation e = explain_ray(b.scene, b.bvh, v, batch, i, {Method::Hash, kAllBlocks}, ref);
    if (e.embree.prim == kNoHit) continue;
    for (const EmbreePath& p : e.paths) {
      ASSERT_FALSE(p.nodes.empty());
      EXPECT_EQ(p.nodes.front().node, b.bvh.root);
      for (std::size_t k = 0; k + 1 < p.nodes.size(); ++k)
        EXPECT_EQ(b.bvh.nodes[p.nodes[k].node].child[p.nodes[k].child], p.nodes[k + 1].node);
      EXPECT_EQ(b.bvh.nodes[p.nodes.back().node].child[p.nodes.back().child], p.leaf);
      EXPECT_EQ(b.bvh.tris[p.tri].prim, e.embree.prim);
      const Leaf& lf = b.bvh.leaves[leaf_index(p.leaf)];
      EXPECT_GE(p.tri, lf.first);
      EXPECT_LT(p.tri, lf.first + lf.count);
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

// A triangle the ray also crosses, farther than its hit: the traversal leaves
// it behind where a box starts beyond the closest hit found so far, or where
// its test finds t beyond it. The explainer must point there.
TEST(Explain, SaysWhereTheTraversalLeftAFartherTriangleBehind) {
  const auto& b = test::built("default");
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  RayOptions o;
  o.width = 16;
  o.height = 12;
  const RayBatch batch = primary_rays(b.scene, o);
  int checked = 0;
  for (std::size_t i = 0; i < batch.rays.size() && checked < 8; i += 3) {
    const RayPre pre = precompute(batch.rays[i]);
    NullHooks none;
    const Hit h = trace_one(v, batch, i, {Method::Stack, 0}, none);
    if (!h.hit()) continue;
    uint32_t farther = kNoHit;
    for (const Tri& t : b.bvh.tris) {
      float tt, u, w;
      if (t.prim != h.prim && tri_test(pre, batch.rays[i], t, INFINITY, &tt, &u, &w) && tt > h.t * 1.01f) farther = t.prim;
    }
    if (farther == kNoHit) continue;
    const Explanation e = explain_ray(b.scene, b.bvh, v, batch, i, {Method::Stack, 0}, ref, farther);
    ASSERT_FALSE(e.paths.empty());
    const EmbreePath& p = e.paths[0];
    ASSERT_GE(p.part_at, 0) << p.part_why;
    if (p.part_at < static_cast<int>(p.nodes.size())) {
      const PathNode& pn = p.nodes[p.part_at];
      EXPECT_TRUE(pn.hit) << "the whole ray meets every box on the path";
      if (pn.ours_step >= 0) {
        EXPECT_THAT(p.part_why, HasSubstr("clamped to the closest hit so far"));
        EXPECT_FALSE(e.steps[pn.ours_step].hit[pn.child]);
      }
    } else {
      // At the leaf: tested after the closer hit (t out of range), or hit
      // first and then replaced by the closer one, or never entered.
      EXPECT_THAT(p.part_why, ::testing::AnyOf(HasSubstr("t outside [tmin, tmax)"), HasSubstr("was taken as closer"),
                                               HasSubstr("never entered")));
    }
    EXPECT_THAT(explanation_text(e), HasSubstr(">>> "));
    ++checked;
  }
  EXPECT_GT(checked, 3);
}

TEST(Explain, CommandNamesEveryOptionThatChangesTheRay) {
  BuildArgs b;
  b.scene = "../my scenes/engine.glb";
  b.bvh.max_leaf_size = 2;
  RayArgs r;
  r.type = "diffuse";
  r.opt.width = 160;
  r.opt.height = 120;
  r.opt.seed = 7;
  r.camera = "0,0,5,0,0,0,0,1,0,40";
  EXPECT_EQ(check_explain_command(b, r, {Method::Hash, kBlockUncle | kBlockTMask}, 12735),
            "trailsim check '../my scenes/engine.glb' --leaf-size 2 --rays diffuse --width 160 --height 120 --seed 7 "
            "--camera 0,0,5,0,0,0,0,1,0,40 --method hash --blocks uncle,tmask --ray 12735 --explain");
  EXPECT_EQ(check_explain_command(BuildArgs{}, RayArgs{}, {Method::Stack, 0}, 3),
            "trailsim check default --rays primary --width 256 --height 192 --method stack --ray 3 --explain");
}

std::pair<int, std::string> run(const std::string& args) {
  const std::string cmd = std::string(TRAILSIM_BINARY) + " " + args + " 2>&1";
  std::string out;
  FILE* f = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  while (f && fgets(buf.data(), buf.size(), f)) out += buf.data();
  const int rc = f ? pclose(f) : -1;
  return {WEXITSTATUS(rc), out};
}

TEST(Explain, CommandLine) {
  auto [rc, out] = run("check default --width 8 --height 6 --method stack --ray 20 --explain");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_THAT(out, HasSubstr("ray 20 (primary ray), method stack"));
  EXPECT_THAT(out, HasSubstr("our traversal,"));
  EXPECT_THAT(out, HasSubstr("verdict: agree"));
  std::tie(rc, out) = run("check default --width 8 --height 6 --explain");
  EXPECT_EQ(rc, 2);
  EXPECT_THAT(out, HasSubstr("--explain needs --ray N"));
  std::tie(rc, out) = run("check default --width 8 --height 6 --ray 48");
  EXPECT_EQ(rc, 2);
  EXPECT_THAT(out, HasSubstr("--ray 48: the batch has 48 rays (0 to 47)"));
  std::tie(rc, out) = run("check default --width 8 --height 6 --method all --ray 3");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_THAT(out, HasSubstr("hash[uncle,grand_uncle,postponed,tmask,resume] ray 3: agree"));
}

}  // namespace
