// Exact arithmetic: the check's big-integer predicates (golden/exact.h), the
// core's expansion predicate (core/exact.h) against them, the triangle
// test's inside decision against the exact one, and the check's verdicts on
// ties, coincident faces and wrong answers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "core/exact.h"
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

// The core's expansion predicate against the big-integer one, on inputs
// where float and double get the sign wrong: edges through or next to the
// ray, at every scale.
TEST(OrientRay, CoreExpansionsAgreeWithBigIntegers) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uni(-1.0f, 1.0f);
  int zeros = 0, nonzero = 0;
  for (int i = 0; i < 20000; ++i) {
    const float s = std::ldexp(1.0f, int(rng() % 200) - 100);
    const Vec3 o{uni(rng) * s, uni(rng) * s, uni(rng) * s};
    Vec3 d{uni(rng), uni(rng), uni(rng)};
    // p on the ray (as nearly as floats allow), q on it or a few ulps off.
    const float t1 = std::fabs(uni(rng)) * s * 8, t2 = std::fabs(uni(rng)) * s * 8;
    Vec3 p = o + d * t1, q = o + d * t2;
    if (i % 3 == 0) q.x = std::nextafter(q.x, INFINITY);
    if (i % 5 == 0) {  // exactly collinear: p = o + d, q = o + 2d with exact float sums
      d = {0.5f, 0.25f, -0.125f};
      p = o + d;
      q = p + d;
    }
    const int want = exact::orient_ray(o, d, p, q);
    ASSERT_EQ(orient_ray_sign(o, d, p, q), want) << i;
    ASSERT_EQ(orient_ray_sign(o, d, q, p), -want) << i;
    (want == 0 ? zeros : nonzero)++;
  }
  EXPECT_GT(zeros, 100);
  EXPECT_GT(nonzero, 100);
  // Extremes: the largest and the smallest floats.
  const float M = std::numeric_limits<float>::max(), m = std::numeric_limits<float>::denorm_min();
  const Vec3 pts[] = {{M, -M, M}, {m, m, -m}, {M, m, 0}, {-M, 0, m}, {1, 2, 3}, {0, 0, 0}};
  for (const Vec3& a : pts)
    for (const Vec3& b : pts)
      for (const Vec3& c : pts)
        for (const Vec3& e : pts) ASSERT_EQ(orient_ray_sign(a, b, c, e), exact::orient_ray(a, b, c, e));
}

// 2CylinderEngine.glb, primary ray 12735 at 160x120: it passes 2e-4 inside the
// rim of triangle 39632 (an edge with no neighbour sharing its vertices),
// 1344 units from the camera. The float edge function W came out -2.9e-4:
// the ray went through to a plate 10 units behind. The floats below are that
// ray and that triangle, bit for bit.
TEST(TriTest, EngineRimRayHitsTheTriangleItExactlyHits) {
  Ray r;
  r.org = {0x1.f6fe64p+9f, 0x1.7f2896p+9f, 0x1.dcac3cp+9f};
  r.dir = {-0x1.27a5fcp-1f, -0x1.069b56p-1f, -0x1.453a8cp-1f};
  r.tmin = 0;
  r.tmax = INFINITY;
  Tri t{};
  t.v0 = {0x1.cb8522p+7f, 0x1.2f0f3ap+6f, 0x1.94638ap+6f};
  t.v1 = {0x1.cb8522p+7f, 0x1.430da4p+6f, 0x1.75dceep+6f};
  t.v2 = {0x1.bffffep+7f, 0x1.2f101ap+6f, 0x1.94627cp+6f};
  const exact::RayTriangle x = exact::ray_triangle(r, t.v0, t.v1, t.v2);
  ASSERT_TRUE(x.hit);
  const RayPre pre = precompute(r);
  float tt, u, v;
  TriTestDetail d;
  ASSERT_TRUE(tri_test(pre, r, t, INFINITY, &tt, &u, &v, &d));
  EXPECT_NEAR(tt, 1344.2605f, 1e-3f);
  EXPECT_LT(d.w0, 0.0f) << "the float edge function alone has the wrong sign";
  EXPECT_EQ(d.exact_edges, 4u) << "W, and only W, is decided exactly";
}

// The inside decision of the core's test is the exact one, for rays aimed at
// edges and vertices from near and far.
TEST(TriTest, InsideDecisionIsExact) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uni(-1.0f, 1.0f);
  int hits = 0, misses = 0, fallbacks = 0;
  for (int i = 0; i < 30000; ++i) {
    const float far = std::ldexp(1.0f, int(rng() % 24));
    Tri t{};
    t.v0 = {uni(rng), uni(rng), uni(rng)};
    t.v1 = {uni(rng), uni(rng), uni(rng)};
    t.v2 = i % 7 == 0 ? t.v1 : Vec3{uni(rng), uni(rng), uni(rng)};  // some zero-area triangles
    // A point on an edge (or a vertex), nudged by a few ulps.
    const float f = std::fabs(uni(rng));
    Vec3 aim = i % 4 == 0 ? t.v0 : t.v0 + (t.v1 - t.v0) * f;
    aim.y = std::nextafter(aim.y, uni(rng) > 0 ? INFINITY : -INFINITY);
    Ray r;
    r.org = Vec3{uni(rng), uni(rng), uni(rng)} * far + Vec3{0, 0, far};
    r.dir = normalize(aim - r.org);
    r.tmin = 0;
    r.tmax = INFINITY;
    const RayPre pre = precompute(r);
    float tt, u, v;
    TriTestDetail d;
    const bool ours = tri_test(pre, r, t, INFINITY, &tt, &u, &v, &d);
    const exact::RayTriangle x = exact::ray_triangle(r, t.v0, t.v1, t.v2);
    // The float t decides the range; the inside decision must be exact.
    if (d.outcome == kTriOutsideEdge || d.outcome == kTriEdgeOnPlane)
      ASSERT_FALSE(x.inside && !x.parallel) << i;
    else
      ASSERT_TRUE(x.inside) << i;
    fallbacks += d.exact_edges != 0;
    (ours ? hits : misses)++;
  }
  EXPECT_GT(hits, 1000);
  EXPECT_GT(misses, 1000);
  EXPECT_GT(fallbacks, 1000);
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
