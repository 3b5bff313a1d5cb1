// judge_ray: who is right when our answer and Embree's differ, decided in
// exact arithmetic (golden/exact.h) on the float inputs, never with a
// tolerance. The rules:
//   - the same triangle at a close t (kCheckTolerance) agrees;
//   - ours must be a triangle the ray hits exactly, at a t in [tmin, tmax);
//     a triangle the ray misses exactly is always a mismatch;
//   - another triangle that the ray also hits exactly, at exactly the same
//     distance (both hold the hit point: a shared edge, a duplicated or
//     coincident face), is a tie; so is one whose exact distance differs
//     from ours by less than the error bound of float t for the two (a ray
//     grazing a thin tube's silhouette meets front and back within an ulp),
//     provided our own float t does not put it first (else our traversal
//     skipped a hit it computed as closer: a mismatch);
//   - Embree is wrong when its triangle is missed exactly, or hit exactly
//     but farther than ours, or when it misses while ours is hit; and only
//     after a search of every triangle of the scene finds none that the ray
//     hits exactly closer than ours (any-hit rays: none in [tmin, tmax) when
//     we report none). Otherwise the ray is a mismatch.
// A tie needs no search: Embree's independent traversal found the same
// distance, which is what an agreement rests on too.
#include <fmt/format.h>

#include <cmath>

#include "core/ray.h"
#include "golden/exact.h"
#include "golden/golden.h"

namespace ts {

namespace {

bool t_close(float a, float b) { return std::fabs(a - b) <= kCheckTolerance * std::max(1.0f, std::fabs(b)); }

exact::RayTriangle exact_hit(const Scene& scene, uint32_t prim, const Ray& r) {
  return exact::ray_triangle(r, scene.vertex(prim, 0), scene.vertex(prim, 1), scene.vertex(prim, 2));
}

// An upper bound on the error of the core's float t for triangle `prim`
// (core/ray.h tri_test: t = fl(n . A) / fl(n . dir), n = fl(e1 x e2) from the
// rounded edges, A = fl(v0 - org)), by forward error analysis with
// u = 2^-24: |n_i - n*_i| <= 4u N_i with N = (|e1y e2z| + |e1z e2y|, ...);
// with M_i = N_i + |n_i|, |num - num*| <= 4u sum M_i |A_i| and
// |den - den*| <= 4u sum M_i |dir_i|; |t - t*| <= u |t| + (|num - num*| +
// |t| |den - den*|) / |den|. Doubled for second-order terms (the core's
// double path, when it takes it, is far more precise). Infinite when the
// ray is parallel to the plane.
double float_t_error(const Scene& scene, uint32_t prim, const Ray& r, double t) {
  const Vec3 a = scene.vertex(prim, 0), b = scene.vertex(prim, 1), c = scene.vertex(prim, 2);
  const double e1[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
  const double e2[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
  const double A[3] = {double(a.x) - r.org.x, double(a.y) - r.org.y, double(a.z) - r.org.z};
  const double d[3] = {r.dir.x, r.dir.y, r.dir.z};
  double num_err = 0, den_err = 0, den = 0;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const double n = e1[j] * e2[k] - e1[k] * e2[j];
    const double M = std::fabs(e1[j] * e2[k]) + std::fabs(e1[k] * e2[j]) + std::fabs(n);
    num_err += M * std::fabs(A[i]);
    den_err += M * std::fabs(d[i]);
    den += n * d[i];
  }
  if (den == 0) return INFINITY;
  const double u = 0x1p-24;
  return 2.0 * (u * std::fabs(t) + 4.0 * u * (num_err + std::fabs(t) * den_err) / std::fabs(den));
}

// The core's own float t for triangle `prim` (INFINITY when its test misses).
float core_t(const Scene& scene, uint32_t prim, const Ray& r) {
  Tri tri{};
  tri.v0 = scene.vertex(prim, 0);
  tri.v1 = scene.vertex(prim, 1);
  tri.v2 = scene.vertex(prim, 2);
  tri.prim = prim;
  float t, u, v;
  return tri_test(precompute(r), r, tri, INFINITY, &t, &u, &v) ? t : INFINITY;
}

// Whether two exactly hit triangles' exact distances lie closer together
// than float t can tell apart (their error bounds summed).
bool within_float_t(const Scene& scene, uint32_t p, const exact::RayTriangle& x, uint32_t q,
                    const exact::RayTriangle& y, const Ray& r) {
  return std::fabs(x.t_approx - y.t_approx) <=
         float_t_error(scene, p, r, x.t_approx) + float_t_error(scene, q, r, y.t_approx);
}

// Whether the ray may meet box [lo, hi] at a t in [t0, t1]: a slab test in
// double, widened by far more than its rounding, so that it never rejects a
// box the exact ray meets in that range. A filter for the search below.
bool may_meet(const Ray& r, Vec3 lo, Vec3 hi, double t0, double t1) {
  for (int a = 0; a < 3; ++a) {
    const double o = r.org[a], d = r.dir[a];
    if (d == 0.0) {
      if (o < lo[a] || o > hi[a]) return false;
      continue;
    }
    double n = (double(lo[a]) - o) / d, f = (double(hi[a]) - o) / d;
    if (n > f) std::swap(n, f);
    n -= 1e-9 * std::fabs(n) + 1e-300;
    f += 1e-9 * std::fabs(f) + 1e-300;
    t0 = std::max(t0, n);
    t1 = std::min(t1, f);
    if (t0 > t1) return false;
  }
  return true;
}

// Every triangle of the scene: the first one the ray hits exactly at a t
// below `than` (any t in [tmin, tmax) when `than` is null), skipping `skip`
// (ours) and, with `than`, any closer by less than float t resolves whose
// core float t is not below ours (`than_t`). kNoHit when there is none.
uint32_t find_closer(const Scene& scene, const Ray& r, const exact::RayTriangle* than, float than_t, uint32_t skip) {
  const double upper =
      than ? std::max(double(than_t), than->t_approx) * (1.0 + 1e-6) + 1e-30 : double(r.tmax);
  for (std::size_t i = 0; i < scene.triangle_count(); ++i) {
    if (i == skip) continue;
    const Vec3 a = scene.vertex(i, 0), b = scene.vertex(i, 1), c = scene.vertex(i, 2);
    if (!may_meet(r, vmin(vmin(a, b), c), vmax(vmax(a, b), c), r.tmin, upper)) continue;
    const exact::RayTriangle x = exact::ray_triangle(r, a, b, c);
    if (!x.hit) continue;
    if (!than) return static_cast<uint32_t>(i);
    if (exact::compare_t(x, *than) >= 0) continue;
    if (within_float_t(scene, static_cast<uint32_t>(i), x, skip, *than, r) &&
        core_t(scene, static_cast<uint32_t>(i), r) >= than_t)
      continue;
    return static_cast<uint32_t>(i);
  }
  return kNoHit;
}

std::string edges_words(const exact::RayTriangle& x) {
  return fmt::format("edge signs {:+d} {:+d} {:+d}", x.edge[0], x.edge[1], x.edge[2]);
}

std::string miss_words(const exact::RayTriangle& x) {
  if (!x.inside) return fmt::format("the line misses it ({})", edges_words(x));
  if (x.parallel) return "the ray is parallel to its plane";
  return fmt::format("its plane is met at t {:.9g}, outside [tmin, tmax)", x.t_approx);
}

}  // namespace

RayVerdict judge_ray(const Scene& scene, const Ray& ray, bool any_hit, const Hit& h, const RefHit& rf) {
  RayVerdict v;
  auto mismatch = [&](std::string why) {
    v.kind = VerdictKind::Mismatch;
    v.why = std::move(why);
    return v;
  };
  auto embree_wrong = [&](std::string why) {
    v.kind = VerdictKind::EmbreeWrong;
    v.why = std::move(why);
    return v;
  };
  if (h.status != kStatusOk) return mismatch(fmt::format("traversal status {}", h.status));

  if (any_hit) {
    if (h.hit() == rf.occluded) return v;
    if (h.hit()) {
      const exact::RayTriangle x = exact_hit(scene, h.prim, ray);
      if (!x.hit)
        return mismatch(fmt::format("occluded by prim {} (t {}), but in exact arithmetic the ray misses it: {}",
                                    h.prim, h.t, miss_words(x)));
      return embree_wrong(fmt::format("Embree says not occluded, but the ray hits prim {} exactly at t {:.9g} ({})",
                                      h.prim, x.t_approx, edges_words(x)));
    }
    const uint32_t z = find_closer(scene, ray, nullptr, 0, kNoHit);
    if (z != kNoHit)
      return mismatch(fmt::format("not occluded, but Embree says occluded and the ray hits prim {} exactly at t {:.9g}",
                                  z, exact_hit(scene, z, ray).t_approx));
    return embree_wrong("Embree says occluded, but in exact arithmetic the ray hits no triangle in [tmin, tmax)");
  }

  if (!h.hit() && rf.prim == kNoHit) return v;
  if (h.hit() && h.prim == rf.prim) {
    if (t_close(h.t, rf.t)) return v;
    // One triangle, two distances: the exact one says whose is off.
    const exact::RayTriangle x = exact_hit(scene, h.prim, ray);
    const double err = float_t_error(scene, h.prim, ray, x.t_approx);
    if (x.hit && std::fabs(h.t - x.t_approx) <= err && std::fabs(rf.t - x.t_approx) > err)
      return embree_wrong(fmt::format("prim {} at t {}; Embree's t {} is off: exactly t {:.9g}", h.prim, h.t, rf.t,
                                      x.t_approx));
    return mismatch(fmt::format("t {} (prim {}) but Embree t {} (prim {}); exactly t {:.9g}", h.t, h.prim, rf.t,
                                rf.prim, x.t_approx));
  }
  if (!h.hit()) {
    const exact::RayTriangle y = exact_hit(scene, rf.prim, ray);
    if (y.hit)
      return mismatch(fmt::format("miss but Embree hits prim {} t {}, which the ray hits exactly (t {:.9g}, {})",
                                  rf.prim, rf.t, y.t_approx, edges_words(y)));
    const uint32_t z = find_closer(scene, ray, nullptr, 0, kNoHit);
    if (z != kNoHit)
      return mismatch(fmt::format("miss but the ray hits prim {} exactly at t {:.9g}", z, exact_hit(scene, z, ray).t_approx));
    return embree_wrong(fmt::format("miss; Embree hits prim {} t {}, but in exact arithmetic {}, and no triangle is hit",
                                    rf.prim, rf.t, miss_words(y)));
  }
  // Ours is a hit, on another triangle than Embree's (or Embree misses).
  const exact::RayTriangle x = exact_hit(scene, h.prim, ray);
  if (!x.hit)
    return mismatch(fmt::format("prim {} t {}, but in exact arithmetic {}{}", h.prim, h.t, miss_words(x),
                                rf.prim == kNoHit ? std::string("; Embree misses")
                                                  : fmt::format("; Embree prim {} (t {})", rf.prim, rf.t)));
  std::string embree_case;
  if (rf.prim == kNoHit) {
    embree_case = "Embree misses";
  } else {
    const exact::RayTriangle y = exact_hit(scene, rf.prim, ray);
    if (y.hit) {
      const int c = exact::compare_t(x, y);
      if (c == 0) {
        v.kind = VerdictKind::Tie;
        v.why = fmt::format(
            "prim {} (t {}) and Embree's prim {} (t {}): the ray hits both exactly at the same point, t {:.9g}", h.prim,
            h.t, rf.prim, rf.t, x.t_approx);
        return v;
      }
      if (within_float_t(scene, h.prim, x, rf.prim, y, ray)) {
        const float ty = core_t(scene, rf.prim, ray);
        if (ty < h.t)
          return mismatch(fmt::format("prim {} t {}, but our own float t of Embree's prim {} is smaller ({})", h.prim,
                                      h.t, rf.prim, ty));
        v.kind = VerdictKind::Tie;
        v.why = fmt::format(
            "prim {} (t {}) and Embree's prim {} (t {}): the ray hits both exactly, at t {:.9g} and {:.9g}, closer "
            "together than float t can tell (bound {:.3g}); our float t for Embree's is {}",
            h.prim, h.t, rf.prim, rf.t, x.t_approx, y.t_approx,
            float_t_error(scene, h.prim, ray, x.t_approx) + float_t_error(scene, rf.prim, ray, y.t_approx), ty);
        return v;
      }
      if (c > 0)
        return mismatch(fmt::format("prim {} t {}, but Embree's prim {} (t {}) is hit exactly closer (t {:.9g} < {:.9g})",
                                    h.prim, h.t, rf.prim, rf.t, y.t_approx, x.t_approx));
      embree_case = fmt::format("Embree's prim {} (t {}) is hit exactly, but farther (t {:.9g} > {:.9g})", rf.prim, rf.t,
                                y.t_approx, x.t_approx);
    } else {
      embree_case = fmt::format("Embree's prim {} (t {}) is missed in exact arithmetic: {}", rf.prim, rf.t, miss_words(y));
    }
  }
  const uint32_t z = find_closer(scene, ray, &x, h.t, h.prim);
  if (z != kNoHit)
    return mismatch(fmt::format("prim {} t {}, but prim {} is hit exactly closer (t {:.9g}); {}", h.prim, h.t, z,
                                exact_hit(scene, z, ray).t_approx, embree_case));
  return embree_wrong(fmt::format("prim {} t {} is hit exactly ({}) and no triangle closer; {}", h.prim, h.t,
                                  edges_words(x), embree_case));
}

}  // namespace ts
