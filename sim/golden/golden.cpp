#include "golden/golden.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <chrono>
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

/// Checks every ray of `batch` (rays first_ray, first_ray + 1, ... of the
/// whole batch, as the examples name them) and adds the counts, the first
/// examples not yet held, the rays and the seconds to `res`.
void check_range(const Scene& scene, const SceneView& view, const RayBatch& batch, const std::vector<RefHit>& ref,
                 const MethodConfig& cfg, unsigned threads, uint64_t first_ray, CheckResult& res) {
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
          if (part.tie_examples.size() < 5) part.tie_examples.push_back(fmt::format("ray {}: {}", first_ray + i, v.why));
          break;
        case VerdictKind::EmbreeWrong:
          ++part.reference_misses;
          if (part.reference_examples.size() < 5) part.reference_examples.push_back(fmt::format("ray {}: {}", first_ray + i, v.why));
          break;
        case VerdictKind::Mismatch:
          ++part.mismatches;
          if (part.examples.size() < 5) {
            part.examples.push_back(fmt::format("ray {}: {}", first_ray + i, v.why));
            part.example_rays.push_back(first_ray + i);
          }
          break;
      }
    }
  });
  res.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
  res.rays += batch.rays.size();
}

/// The per-ray state, from the deepest stack the rays used.
void finish_check(const Bvh& bvh, CheckResult& res) {
  const uint32_t addr = address_bits(bvh.nodes.size(), bvh.leaves.size());
  res.bits = state_bits(res.config.method, res.config.blocks, bvh.depth, addr,
                        static_cast<uint32_t>(res.counts.max_stack));
}

}  // namespace

CheckResult run_check(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayBatch& batch,
                      const std::vector<RefHit>& ref, const MethodConfig& cfg, unsigned threads) {
  CheckResult res;
  res.config = cfg;
  res.refused = method_refusal(cfg.method, bvh.depth, view.hash.t != nullptr);
  if (!res.refused.empty()) return res;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  check_range(scene, view, batch, ref, cfg, threads, 0, res);
  finish_check(bvh, res);
  return res;
}

StreamedCheck run_check_streamed(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayGenerator& gen,
                                 const EmbreeReference& ref, const std::vector<MethodConfig>& cfgs, unsigned threads,
                                 uint64_t window) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  window = std::max<uint64_t>(1, window);
  StreamedCheck out;
  out.results.resize(cfgs.size());
  for (std::size_t c = 0; c < cfgs.size(); ++c) {
    out.results[c].config = cfgs[c];
    out.results[c].refused = method_refusal(cfgs[c].method, bvh.depth, view.hash.t != nullptr);
  }
  // One batch per thread for making a window's rays, joined in order; they
  // and the window's batch keep their capacity from window to window.
  std::vector<RayBatch> parts(threads, gen.empty_batch());
  RayBatch batch = gen.empty_batch();
  const uint64_t n = gen.primary_count();
  for (uint64_t begin = 0; begin < n; begin += window) {
    const uint64_t end = std::min(n, begin + window);
    const uint64_t per = (end - begin + threads - 1) / threads;
    auto make = [&](unsigned t) {
      RayBatch& part = parts[t];
      part.rays.clear();
      part.pixel.clear();
      part.resume.clear();
      part.origin_prim.clear();
      part.not_generated = 0;
      const uint64_t from = std::min(end, begin + t * per), to = std::min(end, from + per);
      gen.append(from, to, part);
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(make, t);
    make(0);
    for (std::thread& th : pool) th.join();
    batch.rays.clear();
    batch.pixel.clear();
    batch.resume.clear();
    batch.origin_prim.clear();
    for (const RayBatch& part : parts) {
      batch.rays.insert(batch.rays.end(), part.rays.begin(), part.rays.end());
      batch.pixel.insert(batch.pixel.end(), part.pixel.begin(), part.pixel.end());
      batch.resume.insert(batch.resume.end(), part.resume.begin(), part.resume.end());
      batch.origin_prim.insert(batch.origin_prim.end(), part.origin_prim.begin(), part.origin_prim.end());
      out.not_generated += part.not_generated;
    }
    const std::vector<RefHit> expect = ref.trace(batch, threads);
    for (CheckResult& r : out.results)
      if (r.refused.empty()) check_range(scene, view, batch, expect, r.config, threads, out.rays, r);
    out.rays += batch.rays.size();
  }
  for (CheckResult& r : out.results)
    if (r.refused.empty()) finish_check(bvh, r);
  return out;
}

}  // namespace ts
