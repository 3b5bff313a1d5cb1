#pragma once
// Rays, hits and the two intersection tests of the traversal core: a robust
// slab test (Ize 2013: far distances scaled by 1 + 2 gamma(3); zero direction
// components handled by a safe reciprocal, as Embree does) and the watertight
// ray-triangle test of Woop, Benthin and Wald (2013), whose inside decision
// is made exact by an error bound and an exact fallback (core/exact.h).
#include <cfloat>
#include <cmath>
#include <cstdint>

#include "core/exact.h"
#include "core/layout.h"
#include "core/platform.h"
#include "core/vec.h"

namespace ts {

struct Ray {
  Vec3 org;
  float tmin;
  Vec3 dir;
  float tmax;
};
static_assert(sizeof(Ray) == 32);

/// Result of a traversal. prim is kNoHit for a miss.
inline constexpr uint32_t kNoHit = 0xffffffffu;
struct Hit {
  float t = INFINITY;
  float u = 0, v = 0;
  uint32_t prim = kNoHit;
  NodeRef leaf = kNoRef;  ///< leaf the hit was found in (start of a resumed ray)
  uint32_t status = 0;    ///< 0 ok; see TraversalStatus
  uint64_t leaf_key = 0;  ///< key of that leaf (0 from the stack method with hooks that track no keys)
  TS_HD bool hit() const { return prim != kNoHit; }
};

/// Per-ray constants of both tests, computed once per ray.
struct RayPre {
  Vec3 org, inv;
  float tmin, tmax;
  // Watertight triangle test: axis permutation and shear.
  int kx, ky, kz;
  float sx, sy, sz;
};

TS_HD TS_INLINE float safe_rcp(float d) {
  const float m = 1e-18f;
  return 1.0f / (fabsf(d) < m ? (d < 0.0f ? -m : m) : d);
}

TS_HD TS_INLINE RayPre precompute(const Ray& r) {
  RayPre p;
  p.org = r.org;
  p.inv = {safe_rcp(r.dir.x), safe_rcp(r.dir.y), safe_rcp(r.dir.z)};
  p.tmin = r.tmin;
  p.tmax = r.tmax;
  const float ax = fabsf(r.dir.x), ay = fabsf(r.dir.y), az = fabsf(r.dir.z);
  p.kz = (ax > ay) ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  p.kx = p.kz == 2 ? 0 : p.kz + 1;
  p.ky = p.kx == 2 ? 0 : p.kx + 1;
  if (r.dir[p.kz] < 0.0f) {  // keep winding: swap kx and ky
    const int t = p.kx;
    p.kx = p.ky;
    p.ky = t;
  }
  p.sx = r.dir[p.kx] / r.dir[p.kz];
  p.sy = r.dir[p.ky] / r.dir[p.kz];
  p.sz = 1.0f / r.dir[p.kz];
  return p;
}

// fminf/fmaxf are library calls on the host unless NaN semantics are given
// up; no NaN reaches the slab test (rays are checked at the door, the safe
// reciprocal never makes inf * 0), so plain compares give the same values.
#if defined(__CUDA_ARCH__)
TS_HD TS_INLINE float min_f(float a, float b) { return fminf(a, b); }
TS_HD TS_INLINE float max_f(float a, float b) { return fmaxf(a, b); }
#else
TS_HD TS_INLINE float min_f(float a, float b) { return a < b ? a : b; }
TS_HD TS_INLINE float max_f(float a, float b) { return a > b ? a : b; }
#endif

/// 1 + 2 gamma(3), gamma(n) = n eps / (1 - n eps) with eps = 2^-24.
inline constexpr float kFarScale = 1.0f + 2.0f * (3.0f * 5.9604645e-8f) / (1.0f - 3.0f * 5.9604645e-8f);

/// Slab test of one box against [tmin, tmax]; returns hit and its entry and
/// exit distances (conservative: never misses a box the exact ray touches).
TS_HD TS_INLINE bool box_test(const RayPre& p, const Aabb& b, float tmax, float* tnear, float* tfar) {
  const float tx0 = (b.lo.x - p.org.x) * p.inv.x, tx1 = (b.hi.x - p.org.x) * p.inv.x;
  const float ty0 = (b.lo.y - p.org.y) * p.inv.y, ty1 = (b.hi.y - p.org.y) * p.inv.y;
  const float tz0 = (b.lo.z - p.org.z) * p.inv.z, tz1 = (b.hi.z - p.org.z) * p.inv.z;
  const float n = max_f(max_f(min_f(tx0, tx1), min_f(ty0, ty1)), max_f(min_f(tz0, tz1), p.tmin));
  const float f = min_f(min_f(max_f(tx0, tx1), max_f(ty0, ty1)), max_f(tz0, tz1)) * kFarScale;
  *tnear = n;
  *tfar = min_f(f, tmax);
  return n <= *tfar;
}

/// Why a triangle test ended as it did (TriTestDetail::outcome).
enum TriOutcome : uint8_t {
  kTriHit = 0,
  kTriOutsideEdge = 1,  ///< the edge functions U, V, W have mixed signs
  kTriEdgeOnPlane = 2,  ///< U + V + W == 0: the ray lies in the triangle's plane, or a zero-area triangle
  kTriParallel = 3,     ///< the ray is parallel to the plane (n . dir == 0 in double)
  kTriOutOfRange = 4,   ///< t outside [tmin, tmax)
};

/// What one triangle test computed, step by step, for the ray explainer.
/// tri_test fills it when given one; the traversal passes none, and the
/// stores compile away.
struct TriTestDetail {
  float ax, ay, bx, by, cx, cy;  ///< vertices in the ray's sheared frame (origin moved to 0, ray along +z)
  float u0, v0, w0;              ///< edge functions U, V, W as first computed in float
  float bound;                   ///< the error bound of U, V and W: a sign no larger is not certain
  uint8_t exact_edges;           ///< bit 0, 1, 2: U, V, W decided by the exact predicate
  int8_t exact_sign[3];          ///< those exact signs (0 where not asked)
  float u, v, w;                 ///< the edge functions the inside decision used
  float det;                     ///< U + V + W (the barycentrics are V / det and W / det)
  float num, den;                ///< t = num / den = (n . (v0 - org)) / (n . dir), n = (v1 - v0) x (v2 - v0)
  bool t_in_double;              ///< t recomputed in double (the terms of num cancel, or den is 0 in float)
  float t;                       ///< the distance, when the test got that far (else NaN)
  TriOutcome outcome;
};

/// 2^-24, the unit roundoff of float.
inline constexpr float kFloatUnit = 5.9604645e-8f;

/// Watertight ray-triangle test with an exact inside decision. On a hit with
/// tmin <= t < tmax writes t, u, v. `ray` is the ray `p` was made from (the
/// exact fallback takes its origin and direction as given); `detail`, when
/// given, receives every intermediate value (TriTestDetail).
///
/// Woop, Benthin and Wald move the vertices to the ray origin and shear them
/// so that the ray runs along +z; the edge functions U, V, W are then 2D cross
/// products, and the ray meets the triangle when no two of them have opposite
/// signs. In float the move and the shear round: a vertex 1000 units away
/// gets sheared coordinates off by about 1e-4, and U, V, W by that times the
/// triangle's size. Neighbours that share an edge's vertex bits see the same
/// rounding and stay watertight, but an edge that no neighbour shares (a
/// plate's rim, a T-junction, a crack in CAD data) let rays through that
/// exactly hit the triangle (2CylinderEngine.glb: W = -2.9e-4 where exactly
/// it is +3.5e-4, and the ray went on to a plate 10 units behind). So each of
/// U, V, W gets a rigorous bound on its float error (below), and a sign the
/// bound cannot guarantee is decided by orient_ray_sign, exact for float
/// inputs. The decision is then the exact one: the line of the float ray
/// meets the closed float triangle. It stays watertight: an edge's sign is
/// the exact one whichever way it was found, and exactly opposite for the two
/// triangles that share it.
///
/// The bound, with u = 2^-24. A sheared coordinate such as
/// Ax = fl(A[kx] - fl(sx * A[kz])), A = fl(v0 - org), sx = fl(dir[kx] / dir[kz]),
/// is off by at most 5.0001 u (|A[kx]| + |sx A[kz]|) (three roundings in the
/// product, one in the move, one in the difference); e = 8 u m + FLT_MIN
/// covers every coordinate, m the largest |A[k]| + |s A[kz]| over the three
/// vertices, FLT_MIN the results that underflow. With S the largest
/// |sheared coordinate|, |U - U*| <= |Cx - Cx*| |By| + |Cx*| |By - By*| + (the
/// same for Cy Bx) + 2u (|Cx By| + |Cy Bx|) <= e (4 S + 2 e) + 4.02 u S^2; the
/// bound takes 8 u for 4.02 u (margin for its own rounding) and adds FLT_MIN
/// for products that underflow. A NaN or infinite U (overflow) is never
/// taken as certain.
TS_HD TS_INLINE bool tri_test(const RayPre& p, const Ray& ray, const Tri& tri, float tmax, float* t_out,
                              float* u_out, float* v_out, TriTestDetail* detail = nullptr) {
  const Vec3 A = tri.v0 - p.org, B = tri.v1 - p.org, C = tri.v2 - p.org;
  const float qax = p.sx * A[p.kz], qay = p.sy * A[p.kz];
  const float qbx = p.sx * B[p.kz], qby = p.sy * B[p.kz];
  const float qcx = p.sx * C[p.kz], qcy = p.sy * C[p.kz];
  const float Ax = A[p.kx] - qax, Ay = A[p.ky] - qay;
  const float Bx = B[p.kx] - qbx, By = B[p.ky] - qby;
  const float Cx = C[p.kx] - qcx, Cy = C[p.ky] - qcy;
  float U = Cx * By - Cy * Bx;
  float V = Ax * Cy - Ay * Cx;
  float W = Bx * Ay - By * Ax;
  const float m = max_f(max_f(max_f(fabsf(A[p.kx]) + fabsf(qax), fabsf(A[p.ky]) + fabsf(qay)),
                              max_f(fabsf(B[p.kx]) + fabsf(qbx), fabsf(B[p.ky]) + fabsf(qby))),
                        max_f(fabsf(C[p.kx]) + fabsf(qcx), fabsf(C[p.ky]) + fabsf(qcy)));
  const float S = max_f(max_f(max_f(fabsf(Ax), fabsf(Ay)), max_f(fabsf(Bx), fabsf(By))), max_f(fabsf(Cx), fabsf(Cy)));
  const float e = 8.0f * kFloatUnit * m + FLT_MIN;
  const float bound = e * (4.0f * S + 2.0f * e) + 8.0f * kFloatUnit * S * S + FLT_MIN;
  if (detail) {
    *detail = TriTestDetail{Ax,  Ay, Bx, By,        Cx, Cy,   U,    V,    W,     bound, 0,
                            {0, 0, 0}, U, V, W, 0.0f, 0.0f, 0.0f, false, NAN, kTriHit};
  }
  const bool su = !(fabsf(U) > bound), sv = !(fabsf(V) > bound), sw = !(fabsf(W) > bound);
  if (su || sv || sw) {
    // Certain signs first: two opposite ones decide a miss at no cost.
    const bool pos = (!su && U > 0.0f) || (!sv && V > 0.0f) || (!sw && W > 0.0f);
    const bool neg = (!su && U < 0.0f) || (!sv && V < 0.0f) || (!sw && W < 0.0f);
    if (!(pos && neg)) {
      // U, V, W have the sign of -d . ((q - o) x (r - o)) for the edges
      // (v1, v2), (v2, v0), (v0, v1) (the shear has determinant 1; the axis
      // swap for dir[kz] < 0 and the division by dir[kz] cancel). An
      // uncertain one takes the exact sign; its float value stays where the
      // sign agrees (else the smallest normal float of that sign, or 0), for
      // the barycentrics.
      auto settle = [&](float& X, Vec3 q, Vec3 r, int k) {
        const int s = -orient_ray_sign(ray.org, ray.dir, q, r);
        if (detail) {
          detail->exact_edges = static_cast<uint8_t>(detail->exact_edges | (1u << k));
          detail->exact_sign[k] = static_cast<int8_t>(s);
        }
        if (s == 0)
          X = 0.0f;
        else if (!(s > 0 ? X > 0.0f : X < 0.0f))
          X = s > 0 ? FLT_MIN : -FLT_MIN;
      };
      if (su) settle(U, tri.v1, tri.v2, 0);
      if (sv) settle(V, tri.v2, tri.v0, 1);
      if (sw) settle(W, tri.v0, tri.v1, 2);
    }
    if (detail) {
      detail->u = U;
      detail->v = V;
      detail->w = W;
    }
  }
  if ((U < 0.0f || V < 0.0f || W < 0.0f) && (U > 0.0f || V > 0.0f || W > 0.0f)) {
    if (detail) detail->outcome = kTriOutsideEdge;
    return false;
  }
  const float det = U + V + W;
  if (detail) detail->det = det;
  if (det == 0.0f) {
    if (detail) detail->outcome = kTriEdgeOnPlane;
    return false;
  }
  const float inv_det = 1.0f / det;
  const Vec3 n = cross(tri.v1 - tri.v0, tri.v2 - tri.v0);
  const float num = dot(n, A), den = dot(n, ray.dir);
  float t = num / den;
  if (detail) {
    detail->num = num;
    detail->den = den;
  }
  // num sums terms of one sign when the whole triangle lies ahead of the
  // origin. When it straddles the origin's plane (a big floor triangle seen
  // from close by, a secondary ray leaving it), the terms cancel and a hit
  // just behind the origin can come out positive; den can round to 0 for a
  // ray grazing the plane. In those cases t is recomputed in double; the
  // inside test above is unchanged, so watertightness holds, and host and
  // device take the same branch.
  const float n_sum = fabsf(n.x * A.x) + fabsf(n.y * A.y) + fabsf(n.z * A.z);
  if (fabsf(num) < 0.5f * n_sum || den == 0.0f) {
    const double e1x = double(tri.v1.x) - tri.v0.x, e1y = double(tri.v1.y) - tri.v0.y, e1z = double(tri.v1.z) - tri.v0.z;
    const double e2x = double(tri.v2.x) - tri.v0.x, e2y = double(tri.v2.y) - tri.v0.y, e2z = double(tri.v2.z) - tri.v0.z;
    const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    const double ox = double(tri.v0.x) - ray.org.x, oy = double(tri.v0.y) - ray.org.y, oz = double(tri.v0.z) - ray.org.z;
    const double dd = nx * ray.dir.x + ny * ray.dir.y + nz * ray.dir.z;
    if (detail) detail->t_in_double = true;
    if (dd == 0.0) {
      if (detail) detail->outcome = kTriParallel;
      return false;
    }
    t = static_cast<float>((nx * ox + ny * oy + nz * oz) / dd);
  }
  if (detail) detail->t = t;
  if (!(t >= p.tmin && t < tmax)) {
    if (detail) detail->outcome = kTriOutOfRange;
    return false;
  }
  *t_out = t;
  *u_out = V * inv_det;
  *v_out = W * inv_det;
  return true;
}

}  // namespace ts
