// Benchmark: the same rays traced by each method of the golden model and by
// Embree (rtcIntersect1 / rtcOccluded1), on one core and on all cores: rays
// per second and the ratio to Embree.
// Usage: bench_traversal [--json] [--width W --height H] [--threads LIST] [SCENE...]
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <thread>

#include "bvh/bvh.h"
#include "golden/golden.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "scene/scene.h"

using namespace ts;

namespace {

template <class F>
double timed_parallel(std::size_t n, unsigned threads, F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  const std::size_t per = (n + threads - 1) / threads;
  for (unsigned t = 0; t < threads; ++t) {
    const std::size_t b = t * per, e = std::min(n, b + per);
    if (b < e) pool.emplace_back([&, b, e]() { f(b, e); });
  }
  for (auto& th : pool) th.join();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false;
  RayOptions ro;
  ro.width = 1024;
  ro.height = 768;
  std::vector<unsigned> thread_counts = {1, std::max(1u, std::thread::hardware_concurrency())};
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json")) json = true;
    else if (!std::strcmp(argv[i], "--width") && i + 1 < argc) ro.width = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--height") && i + 1 < argc) ro.height = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) thread_counts = {unsigned(std::atoi(argv[++i]))};
    else if (!std::strcmp(argv[i], "--help")) {
      std::puts("bench_traversal [--json] [--width W --height H] [--threads N] [SCENE...]");
      return 0;
    } else scenes.push_back(argv[i]);
  }
  if (scenes.empty()) {
    for (const char* f : {"conference.glb", "dragon.glb"}) {
      const std::string p = std::string(TRAILSIM_SHARED_SCENES) + "/" + f;
      if (std::filesystem::exists(p)) scenes.push_back(p);
    }
    scenes.push_back("default");
  }
  const std::vector<MethodConfig> cfgs = {
      {Method::Stack, 0},
      {Method::Restart, 0},
      {Method::Parent, 0},
      {Method::Hash, 0},
      {Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed},
      {Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed | kBlockTMask},
  };
  if (!json) std::cout << fmt::format("{:<16} {:<8} {:>3} {:<36} {:>9} {:>10} {:>8}\n", "scene", "rays", "thr", "method",
                                      "rays", "Mrays/s", "/Embree");
  for (const std::string& spec : scenes) {
    const Scene s = load_scene(spec);
    const Bvh bvh = build_bvh(s, BuildOptions{});
    const PerfectHash h = build_bvh_hash(bvh, HashOptions{});
    const HashView hv = h.view();
    const SceneView v = scene_view(bvh, &hv);
    EmbreeReference ref(s);
    const std::string short_name = std::filesystem::path(spec).filename().string();
    for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
      const RayBatch batch = make_rays(type, s, bvh, v, ro);
      const std::size_t n = batch.rays.size();
      const bool shadow = type == RayType::Shadow;
      for (unsigned threads : thread_counts) {
        std::vector<RefHit> sink(n);
        // Best of two runs each, to keep one slow start out of the ratio.
        double te = 1e30;
        for (int rep = 0; rep < 2; ++rep)
          te = std::min(te, timed_parallel(n, threads, [&](std::size_t b, std::size_t e) {
                 for (std::size_t i = b; i < e; ++i)
                   sink[i] = shadow ? ref.occluded(batch.rays[i]) : ref.intersect(batch.rays[i]);
               }));
        const double embree_rps = double(n) / te;
        auto emit = [&](const std::string& method, double rps) {
          if (json)
            std::cout << nlohmann::json{{"scene", short_name}, {"ray_type", ray_type_name(type)}, {"threads", threads},
                                        {"method", method},    {"rays", n},                       {"rays_per_second", rps},
                                        {"ratio_to_embree", rps / embree_rps}}
                             .dump()
                      << "\n";
          else
            std::cout << fmt::format("{:<16} {:<8} {:>3} {:<36} {:>9} {:>10.3f} {:>8.3f}\n", short_name,
                                     ray_type_name(type), threads, method, n, rps / 1e6, rps / embree_rps);
        };
        emit("embree", embree_rps);
        for (const MethodConfig& cfg : cfgs) {
          std::vector<uint32_t> prims(n);
          double t = 1e30;
          for (int rep = 0; rep < 2; ++rep)
            t = std::min(t, timed_parallel(n, threads, [&](std::size_t b, std::size_t e) {
                  NullHooks none;
                  for (std::size_t i = b; i < e; ++i) prims[i] = trace_one(v, batch, i, cfg, none).prim;
                }));
          emit(cfg.name(), double(n) / t);
        }
      }
    }
  }
  return 0;
}
