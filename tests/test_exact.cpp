// Exact arithmetic: the check's big-integer predicates (golden/exact.h) and
// the check's verdicts on ties, coincident faces and wrong answers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "core/ray.h"
#include "golden/exact.h"
#include "golden/golden.h"
#include "scene/scene.h"

using namespace ts;
using ::testing::HasSubstr;

namespace {

float bits_to_float(uint32_t b) {
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}

TEST(BigInt, AgreesWith128BitIntegers) {
  std::mt19937_64 rng(17);
  for (int i = 0; i < 20000; ++i) {
    const int64_t a = static_cast<int64_t>(rng()) >> (rng() % 40), b = static_cast<int64_t>(rng()) >> (rng() % 40);
    const __int128 p = __int128(a) * b, s = __int128(a) + b, d = __int128(a) - b;
    const exact::BigInt A(a), B(b);
    auto sign = [](__int128 x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); };
    ASSERT_EQ((A * B).sign(), sign(p));
    ASSERT_EQ((A + B).sign(), sign(s));
    ASSERT_EQ((A - B).sign(), sign(d));
    // (a*b) - (a*b) == 0 and (a*b + 1) - a*b == 1, through shifts too.
    ASSERT_EQ((A * B - B * A).sign(), 0);
    const uint32_t k = rng() % 300;
    ASSERT_EQ((A.shifted_left(k) * B - (A * B).shifted_left(k)).sign(), 0);
    ASSERT_EQ(((A * B) + exact::BigInt(1) - A * B).sign(), 1);
    ASSERT_DOUBLE_EQ((A * B).to_double(), double(p));
  }
}

TEST(Dyadic, FloatsAreExactAndSumsLoseNothing) {
  // 2^100 + 2^-140 - 2^100 is 2^-140: 240 bits apart, still exact.
  const exact::Dyadic big = exact::from_float(std::ldexp(1.0f, 100)), tiny = exact::from_float(std::ldexp(1.0f, -140));
  EXPECT_EQ((big + tiny - big).sign(), 1);
  EXPECT_EQ(((big + tiny - big) - tiny).sign(), 0);
  for (uint32_t b : {0x00000001u, 0x007fffffu, 0x00800000u, 0x3f800000u, 0x7f7fffffu, 0xbf800001u}) {
    const float f = bits_to_float(b);
    EXPECT_EQ(exact::from_float(f).to_double(), double(f)) << std::hexfloat << f;
  }
  EXPECT_EQ(exact::from_float(-0.0f).sign(), 0);
}

// Scenes of a few triangles for the verdicts.
Scene scene_of(std::vector<Vec3> v) {
  Scene s;
  s.name = "test";
  s.positions = std::move(v);
  finalize_scene(s);
  return s;
}

Hit hit_of(uint32_t prim, float t) {
  Hit h;
  h.prim = prim;
  h.t = t;
  return h;
}

RefHit ref_of(uint32_t prim, float t) {
  RefHit r;
  r.prim = prim;
  r.t = t;
  return r;
}

const Ray kDown{{0.25f, 0.25f, 5.0f}, 0.0f, {0.0f, 0.0f, -1.0f}, INFINITY};

TEST(Judge, DuplicateAndCoplanarTrianglesAreTies) {
  // 0 and 1: the same floats; 2: coplanar, overlapping 0 partly.
  const Scene s = scene_of({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                            {0.2f, 0.1f, 0}, {1.2f, 0.1f, 0}, {0.2f, 1.1f, 0}});
  for (uint32_t other : {1u, 2u}) {
    const RayVerdict v = judge_ray(s, kDown, false, hit_of(0, 5.0f), ref_of(other, 5.0f));
    EXPECT_EQ(v.kind, VerdictKind::Tie) << v.why;
    EXPECT_THAT(v.why, HasSubstr("hits both exactly at the same point"));
  }
}

TEST(Judge, NearbyPlanesAreATieOnlyBelowFloatResolution) {
  // Prims 0 and 1 at z = 1 and z = 1 + 2^-14: t 4 and 4 - 2^-14 for the ray
  // down from z = 5, within the check's tolerance but far above float t's
  // resolution: the closer one is the only right answer.
  const float z1 = 1.0f + 0x1p-14f;
  const Scene s = scene_of({{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {0, 0, z1}, {1, 0, z1}, {0, 1, z1}});
  const RayVerdict wrong = judge_ray(s, kDown, false, hit_of(0, 4.0f), ref_of(1, 4.0f - 0x1p-14f));
  EXPECT_EQ(wrong.kind, VerdictKind::Mismatch) << wrong.why;
  EXPECT_THAT(wrong.why, HasSubstr("is hit exactly closer"));
  const RayVerdict right = judge_ray(s, kDown, false, hit_of(1, 4.0f - 0x1p-14f), ref_of(0, 4.0f));
  EXPECT_EQ(right.kind, VerdictKind::EmbreeWrong) << right.why;
  // One ulp apart (z = 1 and its next float): no float t tells them apart,
  // so either is right while our float t does not put the other first...
  const float z2 = std::nextafter(1.0f, 2.0f);
  const Scene u = scene_of({{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {0, 0, z2}, {1, 0, z2}, {0, 1, z2}});
  Tri closer{};
  closer.v0 = u.vertex(1, 0);
  closer.v1 = u.vertex(1, 1);
  closer.v2 = u.vertex(1, 2);
  float t_closer, bu, bv;
  ASSERT_TRUE(tri_test(precompute(kDown), kDown, closer, INFINITY, &t_closer, &bu, &bv));
  const RayVerdict tie = judge_ray(u, kDown, false, hit_of(0, t_closer), ref_of(1, t_closer));
  EXPECT_EQ(tie.kind, VerdictKind::Tie) << tie.why;
  EXPECT_THAT(tie.why, HasSubstr("closer together than float t can tell"));
  // ...unless our answer's t is above our own float t of the other one: then
  // the traversal skipped a hit it computed as closer.
  const RayVerdict skipped =
      judge_ray(u, kDown, false, hit_of(0, std::nextafter(t_closer, 5.0f)), ref_of(1, t_closer));
  EXPECT_EQ(skipped.kind, VerdictKind::Mismatch) << skipped.why;
}

TEST(Judge, WrongAnswersAreNeverExcused) {
  // 0 at z = 0 under the ray, 1 at z = 1 under the ray (closer), 2 off to the side.
  const Scene s = scene_of({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1},
                            {5, 5, 2}, {6, 5, 2}, {5, 6, 2}});
  // Ours names a triangle the ray misses: a mismatch, whatever Embree says.
  for (const RefHit& rf : {ref_of(1, 4.0f), ref_of(kNoHit, INFINITY), ref_of(0, 5.0f)}) {
    const RayVerdict v = judge_ray(s, kDown, false, hit_of(2, 3.0f), rf);
    EXPECT_EQ(v.kind, VerdictKind::Mismatch) << v.why;
  }
  // Ours takes the farther of two hit triangles: a mismatch, even when
  // Embree is wrong too (misses, or names a triangle the ray misses).
  for (const RefHit& rf : {ref_of(1, 4.0f), ref_of(kNoHit, INFINITY), ref_of(2, 3.0f)}) {
    const RayVerdict v = judge_ray(s, kDown, false, hit_of(0, 5.0f), rf);
    EXPECT_EQ(v.kind, VerdictKind::Mismatch) << v.why;
  }
  // Ours misses: a mismatch whether Embree saw the triangle or not.
  EXPECT_EQ(judge_ray(s, kDown, false, Hit{}, ref_of(1, 4.0f)).kind, VerdictKind::Mismatch);
  EXPECT_EQ(judge_ray(s, kDown, false, Hit{}, ref_of(2, 3.0f)).kind, VerdictKind::Mismatch);
  // Ours right, Embree wrong in each way: counted apart.
  EXPECT_EQ(judge_ray(s, kDown, false, hit_of(1, 4.0f), ref_of(0, 5.0f)).kind, VerdictKind::EmbreeWrong);
  EXPECT_EQ(judge_ray(s, kDown, false, hit_of(1, 4.0f), ref_of(2, 3.0f)).kind, VerdictKind::EmbreeWrong);
  EXPECT_EQ(judge_ray(s, kDown, false, hit_of(1, 4.0f), ref_of(kNoHit, INFINITY)).kind, VerdictKind::EmbreeWrong);
  EXPECT_EQ(judge_ray(s, kDown, false, hit_of(1, 4.0f), ref_of(1, 4.0f)).kind, VerdictKind::Agree);
  // Any-hit rays.
  Ray shadow = kDown;
  shadow.tmax = 4.5f;  // reaches prim 1 (t 4) but not prim 0 (t 5)
  RefHit occ, free;
  occ.occluded = true;
  EXPECT_EQ(judge_ray(s, shadow, true, Hit{}, occ).kind, VerdictKind::Mismatch);
  EXPECT_EQ(judge_ray(s, shadow, true, hit_of(1, 4.0f), free).kind, VerdictKind::EmbreeWrong);
  EXPECT_EQ(judge_ray(s, shadow, true, hit_of(0, 5.0f), free).kind, VerdictKind::Mismatch);  // beyond tmax
  shadow.tmax = 3.5f;  // nothing in reach
  EXPECT_EQ(judge_ray(s, shadow, true, Hit{}, occ).kind, VerdictKind::EmbreeWrong);
}

}  // namespace
