#include "golden/golden.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <array>
#include <chrono>
#include <cmath>
#include <thread>

#include "core/error.h"

namespace ts {

struct EmbreeReference::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
};

EmbreeReference::EmbreeReference(const Scene& s) : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw UserError("Embree could not create a device");
  impl_->scene = rtcNewScene(impl_->device);
  // Robust mode: Embree's watertight intersection, so both sides are watertight.
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const std::size_t n = s.triangle_count();
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), 3 * n));
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), n));
  for (std::size_t i = 0; i < 3 * n; ++i) {
    v[3 * i] = s.positions[i].x;
    v[3 * i + 1] = s.positions[i].y;
    v[3 * i + 2] = s.positions[i].z;
    idx[i] = static_cast<unsigned>(i);
  }
  rtcCommitGeometry(g);
  rtcAttachGeometry(impl_->scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(impl_->scene);
}

EmbreeReference::~EmbreeReference() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

namespace {
void fill_ray(RTCRay& er, const Ray& r) {
  er.org_x = r.org.x;
  er.org_y = r.org.y;
  er.org_z = r.org.z;
  er.dir_x = r.dir.x;
  er.dir_y = r.dir.y;
  er.dir_z = r.dir.z;
  er.tnear = r.tmin;
  er.tfar = r.tmax;
  er.time = 0;
  er.mask = 0xffffffffu;
  er.id = 0;
  er.flags = 0;
}

template <class F>
void parallel_for(std::size_t n, unsigned threads, F&& f) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  if (threads == 1 || n < 1024) {
    f(std::size_t(0), n, 0u);
    return;
  }
  std::vector<std::thread> pool;
  const std::size_t per = (n + threads - 1) / threads;
  for (unsigned t = 0; t < threads; ++t) {
    const std::size_t b = t * per, e = std::min(n, b + per);
    if (b >= e) break;
    pool.emplace_back([&, b, e, t]() { f(b, e, t); });
  }
  for (auto& th : pool) th.join();
}
}  // namespace

RefHit EmbreeReference::intersect(const Ray& r) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  fill_ray(rh.ray, r);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  RefHit out;
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    out.prim = rh.hit.primID;
    out.t = rh.ray.tfar;
  }
  return out;
}

RefHit EmbreeReference::occluded(const Ray& r) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay er;
  fill_ray(er, r);
  rtcOccluded1(impl_->scene, &ctx, &er);
  RefHit out;
  out.occluded = er.tfar == -INFINITY;
  return out;
}

std::vector<RefHit> EmbreeReference::trace(const RayBatch& batch, unsigned threads) const {
  std::vector<RefHit> out(batch.rays.size());
  const bool shadow = batch.type == RayType::Shadow;
  parallel_for(batch.rays.size(), threads, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i) out[i] = shadow ? occluded(batch.rays[i]) : intersect(batch.rays[i]);
  });
  return out;
}

std::string MethodConfig::name() const {
  if (method != Method::Hash) return method_name(method);
  return fmt::format("hash[{}]", blocks_name(blocks));
}

std::vector<MethodConfig> all_method_configs() {
  std::vector<MethodConfig> v = {{Method::Stack, 0}, {Method::Restart, 0}, {Method::Parent, 0}};
  for (uint32_t b = 0; b <= kAllBlocks; ++b) v.push_back({Method::Hash, b});
  return v;
}

nlohmann::json CheckResult::to_json() const {
  nlohmann::json j;
  j["method"] = method_name(config.method);
  j["blocks"] = blocks_name(config.blocks);
  j["config"] = config.name();
  if (!refused.empty()) {
    j["refused"] = refused;
    return j;
  }
  j["rays"] = rays;
  j["mismatches"] = mismatches;
  j["mismatch_examples"] = examples;
  j["embree_missed_confirmed_hits"] = reference_misses;
  j["embree_missed_examples"] = reference_examples;
  j["equal_t_ties_other_surface"] = equal_t_ties;
  j["equal_t_tie_examples"] = tie_examples;
  j["stats"] = counts.to_json();
  j["stats"]["state_bits_per_ray"] = bits.to_json();
  j["seconds"] = seconds;
  j["rays_per_second"] = seconds > 0 ? double(rays) / seconds : 0.0;
  return j;
}

namespace {

bool t_close(float a, float b) { return std::fabs(a - b) <= kCheckTolerance * std::max(1.0f, std::fabs(b)); }

// A tie: Embree reports another triangle at the same distance (a ray through
// a shared edge or vertex, which either side may claim). Accepted when our hit
// point lies on Embree's triangle, within 1e-4 of that triangle's longest
// edge (distance computed in double).
bool on_triangle(const Scene& scene, uint32_t prim, const Ray& r, float t, double rel = 1e-4) {
  auto d3 = [](Vec3 v) { return std::array<double, 3>{v.x, v.y, v.z}; };
  const auto a = d3(scene.vertex(prim, 0)), b = d3(scene.vertex(prim, 1)), c = d3(scene.vertex(prim, 2));
  std::array<double, 3> p;
  for (int i = 0; i < 3; ++i) p[i] = double(r.org[i]) + double(t) * double(r.dir[i]);
  auto sub = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
    return std::array<double, 3>{x[0] - y[0], x[1] - y[1], x[2] - y[2]};
  };
  auto dotd = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
  };
  // Closest point on triangle (Ericson, Real-Time Collision Detection 5.1.5).
  const auto ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dotd(ab, ap), d2 = dotd(ac, ap);
  std::array<double, 3> q;
  auto lerp = [](const std::array<double, 3>& o, const std::array<double, 3>& e, double s) {
    return std::array<double, 3>{o[0] + s * e[0], o[1] + s * e[1], o[2] + s * e[2]};
  };
  const auto bp = sub(p, b), cp = sub(p, c);
  const double d3v = dotd(ab, bp), d4 = dotd(ac, bp), d5 = dotd(ab, cp), d6 = dotd(ac, cp);
  const double va = d3v * d6 - d5 * d4, vb = d5 * d2 - d1 * d6, vc = d1 * d4 - d3v * d2;
  if (d1 <= 0 && d2 <= 0) q = a;
  else if (d3v >= 0 && d4 <= d3v) q = b;
  else if (d6 >= 0 && d5 <= d6) q = c;
  else if (vc <= 0 && d1 >= 0 && d3v <= 0) q = lerp(a, ab, d1 / (d1 - d3v));
  else if (vb <= 0 && d2 >= 0 && d6 <= 0) q = lerp(a, ac, d2 / (d2 - d6));
  else if (va <= 0 && (d4 - d3v) >= 0 && (d5 - d6) >= 0) q = lerp(b, sub(c, b), (d4 - d3v) / ((d4 - d3v) + (d5 - d6)));
  else {
    const double den = 1.0 / (va + vb + vc);
    q = lerp(lerp(a, ab, vb * den), ac, vc * den);
  }
  const auto dq = sub(p, q);
  const double dist = std::sqrt(dotd(dq, dq));
  const double edge = std::sqrt(std::max({dotd(ab, ab), dotd(ac, ac), dotd(sub(c, b), sub(c, b))}));
  return dist <= rel * edge;
}

// The ray against triangle `prim` in double precision (Moller-Trumbore):
// true when it hits with barycentrics inside by at least -1e-9 and t >= 0;
// *t_out gets that t. For telling two surfaces at one distance apart from a
// wrong hit, where a float t is too coarse to place the point on a tiny
// triangle seen at a grazing angle.
bool hits_in_double(const Scene& scene, uint32_t prim, const Ray& r, double* t_out) {
  auto d3 = [](Vec3 v) { return std::array<double, 3>{v.x, v.y, v.z}; };
  const auto a = d3(scene.vertex(prim, 0)), b = d3(scene.vertex(prim, 1)), c = d3(scene.vertex(prim, 2));
  const std::array<double, 3> o{r.org[0], r.org[1], r.org[2]}, d{r.dir[0], r.dir[1], r.dir[2]};
  auto sub = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
    return std::array<double, 3>{x[0] - y[0], x[1] - y[1], x[2] - y[2]};
  };
  auto cross = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
    return std::array<double, 3>{x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]};
  };
  auto dotd = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
  };
  const auto e1 = sub(b, a), e2 = sub(c, a), p = cross(d, e2);
  const double det = dotd(e1, p);
  if (det == 0) return false;
  const auto s = sub(o, a);
  const double u = dotd(s, p) / det;
  const auto q = cross(s, e1);
  const double v = dotd(d, q) / det, t = dotd(e2, q) / det;
  const double eps = -1e-9;
  if (u < eps || v < eps || 1 - u - v < eps || t < 0) return false;
  *t_out = t;
  return true;
}

}  // namespace

RayVerdict judge_ray(const Scene& scene, const Ray& ray, bool shadow, const Hit& h, const RefHit& rf) {
  RayVerdict out;
  std::string why;
  if (h.status != kStatusOk) {
    why = fmt::format("traversal status {}", h.status);
  } else if (shadow) {
    if (h.hit() != rf.occluded) why = fmt::format("occluded {} but Embree says {}", h.hit(), rf.occluded);
  } else if (h.hit() != (rf.prim != kNoHit)) {
    why = h.hit() ? fmt::format("hit prim {} t {} but Embree misses", h.prim, h.t)
                  : fmt::format("miss but Embree hits prim {} t {}", rf.prim, rf.t);
  } else if (h.hit()) {
    if (!t_close(h.t, rf.t))
      why = fmt::format("t {} (prim {}) but Embree t {} (prim {})", h.t, h.prim, rf.t, rf.prim);
    else if (h.prim != rf.prim && !on_triangle(scene, rf.prim, ray, h.t)) {
      double t_ours = 0, t_embree = 0;
      if (hits_in_double(scene, h.prim, ray, &t_ours) && hits_in_double(scene, rf.prim, ray, &t_embree) &&
          // Ours not farther than Embree's (a few float ulps): a closer
          // surface we skipped would be a traversal bug, never a tie.
          t_ours <= t_embree + 1e-6 * std::max(1.0, std::fabs(t_embree)) &&
          std::fabs(t_ours - t_embree) <= kCheckTolerance * std::max(1.0, std::fabs(t_embree)) &&
          std::fabs(t_ours - double(h.t)) <= kCheckTolerance * std::max(1.0, t_ours)) {
        out.kind = VerdictKind::Tie;
        out.why = fmt::format("prim {} (t {}) and Embree's prim {} (t {}): in double both are hit, at t {:.9g} and {:.9g}",
                              h.prim, h.t, rf.prim, rf.t, t_ours, t_embree);
        return out;
      }
      why = fmt::format("prim {} but Embree prim {} (t {})", h.prim, rf.prim, rf.t);
    }
  }
  if (why.empty()) return out;
  // A closer hit than Embree's (or one where Embree has none) that exact
  // arithmetic confirms: the hit point lies on our triangle, in double,
  // within 1e-6 of its longest edge. Embree let the ray through at an
  // edge; counted apart, with the ray, never silently.
  // Likewise when Embree names a triangle the ray misses in double
  // while ours is hit in double at our t (Embree's test let an edge of
  // the neighbour through).
  // Only for a finished traversal: a status error is ours, whatever
  // Embree did.
  const bool judge = !shadow && h.hit() && h.status == kStatusOk;
  double t_d = 0, t_ref = 0;
  const bool ours_in_double = judge && hits_in_double(scene, h.prim, ray, &t_d) &&
                              std::fabs(t_d - double(h.t)) <= kCheckTolerance * std::max(1.0, t_d);
  const bool embree_not_hit = ours_in_double && rf.prim != kNoHit && !hits_in_double(scene, rf.prim, ray, &t_ref);
  if (judge && (((rf.prim == kNoHit || h.t < rf.t) && on_triangle(scene, h.prim, ray, h.t, 1e-6)) ||
                (ours_in_double && embree_not_hit && t_close(h.t, rf.t)))) {
    out.kind = VerdictKind::EmbreeWrong;
    out.why = ours_in_double && embree_not_hit
                  ? fmt::format("{} (in double the ray misses Embree's triangle and hits ours at t {:.9g})", why, t_d)
                  : fmt::format("{} (exact arithmetic confirms ours)", why);
    return out;
  }
  out.kind = VerdictKind::Mismatch;
  out.why = why;
  return out;
}

CheckResult run_check(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayBatch& batch,
                      const std::vector<RefHit>& ref, const MethodConfig& cfg, unsigned threads) {
  CheckResult res;
  res.config = cfg;
  res.refused = method_refusal(cfg.method, bvh.depth, view.hash.t != nullptr);
  if (!res.refused.empty()) return res;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  struct Part {
    CountingHooks hooks;
    uint64_t mismatches = 0, reference_misses = 0, ties = 0;
    std::vector<std::string> examples, reference_examples, tie_examples;
    std::vector<uint64_t> example_rays;
  };
  std::vector<Part> parts(threads);
  const auto t0 = std::chrono::steady_clock::now();
  const bool shadow = batch.type == RayType::Shadow;
  parallel_for(batch.rays.size(), threads, [&](std::size_t b, std::size_t e, unsigned t) {
    Part& part = parts[t];
    for (std::size_t i = b; i < e; ++i) {
      const Hit h = trace_one(view, batch, i, cfg, part.hooks);
      part.hooks.end_ray();
      const RayVerdict v = judge_ray(scene, batch.rays[i], shadow, h, ref[i]);
      switch (v.kind) {
        case VerdictKind::Agree: break;
        case VerdictKind::Tie:
          ++part.ties;
          if (part.tie_examples.size() < 5) part.tie_examples.push_back(fmt::format("ray {}: {}", i, v.why));
          break;
        case VerdictKind::EmbreeWrong:
          ++part.reference_misses;
          if (part.reference_examples.size() < 5) part.reference_examples.push_back(fmt::format("ray {}: {}", i, v.why));
          break;
        case VerdictKind::Mismatch:
          ++part.mismatches;
          if (part.examples.size() < 5) {
            part.examples.push_back(fmt::format("ray {}: {}", i, v.why));
            part.example_rays.push_back(i);
          }
          break;
      }
    }
  });
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (Part& part : parts) {
    res.counts.add(part.hooks.c);
    res.mismatches += part.mismatches;
    res.reference_misses += part.reference_misses;
    res.equal_t_ties += part.ties;
    for (auto& e : part.tie_examples)
      if (res.tie_examples.size() < 5) res.tie_examples.push_back(e);
    for (auto& e : part.reference_examples)
      if (res.reference_examples.size() < 5) res.reference_examples.push_back(e);
    for (std::size_t k = 0; k < part.examples.size(); ++k)
      if (res.examples.size() < 5) {
        res.examples.push_back(part.examples[k]);
        res.example_rays.push_back(part.example_rays[k]);
      }
  }
  res.rays = batch.rays.size();
  const uint32_t addr = address_bits(bvh.nodes.size(), bvh.leaves.size());
  res.bits = state_bits(cfg.method, cfg.blocks, bvh.depth, addr, static_cast<uint32_t>(res.counts.max_stack));
  return res;
}

}  // namespace ts
