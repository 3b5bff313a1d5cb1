// The keyed BVH and its minimal perfect hash map (issue: scenes to a keyed BVH).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numeric>

#include "core/error.h"
#include "test_util.h"

using namespace ts;
using ::testing::HasSubstr;

namespace {

class SharedScenes : public ::testing::TestWithParam<std::string> {};

TEST_P(SharedScenes, BvhInvariantsHold) {
  TS_REQUIRE_SHARED_SCENE(GetParam());
  const auto& b = test::built(test::shared_scene(GetParam()));
  EXPECT_EQ(validate_bvh(b.bvh), "");
  EXPECT_EQ(b.bvh.leaves.size(), b.bvh.nodes.size() + 1);  // a full binary tree
  EXPECT_GT(b.bvh.depth, 10u);
  EXPECT_TRUE(b.bvh.keys_valid);
}

TEST_P(SharedScenes, HashMapsEveryKeyToItsNode) {
  TS_REQUIRE_SHARED_SCENE(GetParam());
  const auto& b = test::built(test::shared_scene(GetParam()));
  ASSERT_TRUE(b.hash.verified);
  EXPECT_EQ(b.hash.t.size(), b.bvh.node_count());  // minimal: |T| = keys
  // Independent check: every node's key finds that node through D then T.
  const HashView v = b.hash.view();
  for (std::size_t i = 0; i < b.bvh.nodes.size(); ++i) {
    uint32_t di, ti;
    ASSERT_EQ(hash_lookup(v, b.bvh.node_keys[i], &di, &ti), static_cast<NodeRef>(i));
  }
  for (std::size_t i = 0; i < b.bvh.leaves.size(); ++i) {
    uint32_t di, ti;
    ASSERT_EQ(hash_lookup(v, b.bvh.leaf_keys[i], &di, &ti), leaf_ref(static_cast<uint32_t>(i)));
  }
  EXPECT_LE(b.hash.d_over_t(), 0.3);
}

INSTANTIATE_TEST_SUITE_P(All, SharedScenes, ::testing::ValuesIn(test::shared_scene_files()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '.') c = '_';
                           return n;
                         });

TEST(Bvh, DeterministicAcrossBuildsAndThreadCounts) {
  TS_REQUIRE_SHARED_SCENES();
  const Scene s = load_scene(test::shared_scene("bunny.glb"));
  BuildOptions o;
  const uint64_t a = fingerprint(build_bvh(s, o));
  const uint64_t b = fingerprint(build_bvh(s, o));
  o.threads = 1;
  const uint64_t c = fingerprint(build_bvh(s, o));
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
}

TEST(Bvh, QualitiesAndLeafSizes) {
  TS_REQUIRE_SHARED_SCENES();
  const Scene s = load_scene(test::shared_scene("bunny.glb"));
  for (BuildQuality q : {BuildQuality::Low, BuildQuality::Medium, BuildQuality::High}) {
    for (uint32_t leaf : {1u, 4u, 8u}) {
      BuildOptions o;
      o.quality = q;
      o.max_leaf_size = leaf;
      const Bvh b = build_bvh(s, o);
      EXPECT_EQ(validate_bvh(b), "") << quality_name(q) << " leaf " << leaf;
      if (q == BuildQuality::High) EXPECT_GE(b.tris.size(), s.triangle_count());
    }
  }
}

TEST(Bvh, BadOptionsRefused) {
  Scene s;
  s.name = "one";
  s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  BuildOptions o;
  o.max_leaf_size = 9;
  EXPECT_THROW(build_bvh(s, o), UserError);
  o.max_leaf_size = 4;
  o.max_depth = 0;
  EXPECT_THROW(build_bvh(s, o), UserError);
  Scene empty;
  empty.name = "empty";
  try {
    build_bvh(empty, BuildOptions{});
    FAIL() << "no error for an empty scene";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no triangles"));
  }
}

TEST(Bvh, SingleTriangleIsARootLeaf) {
  Scene s;
  s.name = "one";
  s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const Bvh b = build_bvh(s, BuildOptions{});
  EXPECT_TRUE(is_leaf(b.root));
  EXPECT_EQ(b.depth, 0u);
  EXPECT_EQ(validate_bvh(b), "");
  const PerfectHash h = build_bvh_hash(b, HashOptions{});
  EXPECT_TRUE(h.verified);
}

// Keys of a complete binary tree with 2^levels leaves: 1 .. 2^(levels+1)-1,
// the densest key set a BVH can have.
std::vector<uint64_t> complete_keys(int levels) {
  std::vector<uint64_t> k((2ull << levels) - 1);
  std::iota(k.begin(), k.end(), 1ull);
  return k;
}

TEST(Hash, CompleteBalancedTreeUpTo2To20Leaves) {
  for (int levels : {4, 10, 16, 20}) {
    const auto keys = complete_keys(levels);
    std::vector<NodeRef> vals(keys.size());
    std::iota(vals.begin(), vals.end(), 0);
    const PerfectHash h = build_perfect_hash(keys, vals, HashOptions{});
    EXPECT_TRUE(h.verified);
    EXPECT_EQ(verify_perfect_hash(h, keys, vals), "");
    EXPECT_LE(h.d_over_t(), 0.3) << levels;
  }
}

TEST(Hash, PlainSchemeGrowsDUntilItFits) {
  const auto keys = complete_keys(12);
  std::vector<NodeRef> vals(keys.size());
  std::iota(vals.begin(), vals.end(), 0);
  HashOptions o;
  o.scheme = HashScheme::Plain;
  o.max_attempts = 200;
  const PerfectHash h = build_perfect_hash(keys, vals, o);
  EXPECT_TRUE(h.verified);
  EXPECT_EQ(verify_perfect_hash(h, keys, vals), "");
  // |D| must stay coprime with |T| (DESIGN.md) and grew from 0.25 |T|.
  EXPECT_EQ(std::gcd(h.d.size(), h.t.size()), 1u);
  EXPECT_EQ(h.attempts, h.log.size() + 1);
}

TEST(Hash, PlainSchemeTakesDCoprimeWithT) {
  // |T| = 6; a starting |D| of 3 shares a factor with 6 and is moved to 5.
  const std::vector<uint64_t> keys = {1, 2, 3, 4, 5, 8};
  const std::vector<NodeRef> vals = {0, 1, 2, 3, 4, 5};
  HashOptions o;
  o.scheme = HashScheme::Plain;
  o.d_ratio = 0.5;
  const PerfectHash h = build_perfect_hash(keys, vals, o);
  EXPECT_TRUE(h.verified);
  EXPECT_EQ(h.d.size(), 5u);
}

TEST(Hash, GivesUpWithAReasonAfterMaxAttempts) {
  const std::vector<uint64_t> keys = {1, 7, 13};  // all equal mod 6 ... and mod |T| = 3: 1,1,1
  const std::vector<NodeRef> vals = {0, 1, 2};
  HashOptions o;
  o.scheme = HashScheme::Plain;
  o.d_ratio = 0.34;  // |D| = 1: one bucket holds keys with equal k mod |T|
  o.max_attempts = 1;
  try {
    build_perfect_hash(keys, vals, o);
    FAIL() << "expected a failure";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("equal k mod |T|"));
  }
}

TEST(Hash, DeepTreeIsRefusedWithTheKeyWidth) {
  Bvh b;
  b.keys_valid = false;
  b.depth = 70;
  try {
    build_bvh_hash(b, HashOptions{});
    FAIL() << "expected a refusal";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("71-bit keys"));
  }
}

}  // namespace
