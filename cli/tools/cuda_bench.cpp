// trailsim_cuda_bench SCENE --method M --ray-types T: on the GPU, for each
// method and ray type (comma lists, or all; the scene's BVH is built once),
// (1) capture the batch with the recording kernel and check every ray against
// the host capture of the same rays, in memory (events, results; SM ids and
// clocks ignored), and (2) time the NullHooks kernel: one untimed warm-up
// launch, then --min-launches timed ones at least; the mean and the best
// launch's rays per second. Prints one JSON object, {"scene", ..., "runs": [...]}
// (cuda/gpu_check.sh collects them). Exit code 0: GPU and host agree;
// 1: they differ; 2: an error (no device, bad scene, ...).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "cli/common.h"
#include "core/error.h"
#include "cuda/compare.h"
#include "cuda/cuda_capture.h"
#include "cuda/host_reference.h"
#include "golden/golden.h"
#include "golden/stats.h"

namespace {

using namespace ts;
using nlohmann::json;

json device_json(const CudaDeviceInfo& d) {
  return {{"name", d.name},
          {"sm_count", d.sm_count},
          {"clock_khz", d.clock_khz},
          {"compute_capability", d.compute_capability},
          {"global_memory_bytes", d.global_memory_bytes},
          {"driver_version", d.driver_version},
          {"runtime_version", d.runtime_version}};
}

/// Host rays per second of the same core with NullHooks, one thread: the
/// batch over and over until `min_s` seconds have passed.
double host_rays_per_second(const SceneView& v, const RayBatch& b, const MethodConfig& cfg, double min_s) {
  using clock = std::chrono::steady_clock;
  if (b.rays.empty()) return 0.0;
  const auto t0 = clock::now();
  uint64_t rays = 0, sink = 0;
  double s = 0;
  for (std::size_t i = 0;; i = (i + 1) % b.rays.size()) {
    NullHooks h;
    sink += trace_one(v, b, i, cfg, h).prim;
    ++rays;
    if ((rays & 255) == 0 && (s = std::chrono::duration<double>(clock::now() - t0).count()) >= min_s) break;
  }
  if (sink == 1) std::fprintf(stderr, " ");  // keeps the traversals from being optimised away
  return double(rays) / s;
}

/// One method on one ray batch: the GPU capture checked against the host
/// capture, ray by ray, then the timing kernel. Returns the run's JSON; `same`
/// is cleared when anything differs.
json run_one(const Prepared& p, const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
             const CudaTimingOptions& topt, unsigned max_report, bool host_timing, bool& same) {
  const cuda::HostCapture host = cuda::host_capture(view, batch, cfg);
  CudaCaptureOptions copt;
  const CudaCaptureResult gpu = cuda_capture(view, batch, cfg, copt);
  uint64_t bad = 0;
  std::vector<std::string> diffs;
  for (std::size_t i = 0; i < batch.rays.size(); ++i) {
    const std::string d = cuda::compare_ray(gpu.records[i], gpu.events_of(i), host.records[i], host.events_of(i));
    if (d.empty()) continue;
    ++bad;
    if (diffs.size() < max_report) diffs.push_back(fmt::format("ray {}: {}", i, d));
  }

  const CudaTiming tm = cuda_time_rays(view, batch, cfg, topt);
  uint64_t timing_bad = 0;
  for (std::size_t i = 0; i < batch.rays.size(); ++i) {
    const RayRecord& r = host.records[i];
    if (tm.hits[i].prim != r.prim || !cuda::same_bits(&tm.hits[i].t, &r.t, sizeof(float))) ++timing_bad;
  }
  same = same && bad == 0 && timing_bad == 0;
  json j = {{"method", method_name(cfg.method)},
            {"config", cfg.name()},
            {"blocks", blocks_name(cfg.blocks)},
            {"ray_type", ray_type_name(batch.type)},
            {"rays", batch.rays.size()},
            {"events", gpu.events.size()},
            {"depth", p.bvh.depth},
            {"capture",
             {{"passes", gpu.stats.passes},
              {"overflowed_rays", gpu.stats.overflowed_rays},
              {"max_events_per_ray", gpu.stats.max_events},
              {"largest_buffer", gpu.stats.largest_buffer},
              {"kernel_ms", gpu.stats.kernel_ms},
              {"seconds", gpu.stats.seconds}}},
            {"equal_to_host", bad == 0},
            {"mismatched_rays", bad},
            {"differences", diffs},
            {"timing",
             {{"launches", tm.launches},
              {"kernel_seconds", tm.kernel_seconds},
              {"rays_per_second", tm.rays_per_second},
              {"best_launch_seconds", tm.best_launch_seconds},
              {"best_rays_per_second", tm.best_rays_per_second},
              {"hits_equal_to_host", timing_bad == 0},
              {"mismatched_hits", timing_bad}}}};
  if (host_timing) j["timing"]["host_rays_per_second_1_thread"] = host_rays_per_second(view, batch, cfg, topt.min_seconds);
  j["device"] = device_json(tm.device);
  return j;
}

/// A comma list, or "all" for every entry of `all`.
std::vector<std::string> expand_list(const std::string& s, const std::vector<std::string>& all) {
  if (s == "all") return all;
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = std::min(s.find(',', a), s.size());
    if (b > a) out.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

int run(BuildArgs& build, RayArgs& ray_args, const std::string& methods, const std::string& blocks,
        const std::string& ray_types, const CudaTimingOptions& topt, unsigned max_report, bool host_timing) {
  finish_ray_options(ray_args);
  const std::vector<std::string> ms = expand_list(methods, {"stack", "restart", "parent", "hash"});
  const std::vector<std::string> rts = expand_list(ray_types, {"primary", "shadow", "diffuse"});
  for (const std::string& m : ms) (void)parse_method(m);  // refused before the device is opened
  for (const std::string& r : rts) (void)parse_ray_type(r);
  (void)parse_blocks(blocks);
  std::string why;
  if (!cuda_device_available(&why)) throw UserError(why);
  Prepared p = prepare(build, true);
  const SceneView view = p.view();
  json runs = json::array();
  bool same = true;
  for (const std::string& rt : rts) {
    const RayBatch batch = make_rays(parse_ray_type(rt), p.scene, p.bvh, view, ray_args.opt);
    for (const std::string& m : ms) {
      MethodConfig cfg{parse_method(m), parse_blocks(blocks)};
      if (cfg.method != Method::Hash) cfg.blocks = 0;
      const std::string refusal = method_refusal(cfg.method, p.bvh.depth, p.hash.has_value());
      if (!refusal.empty()) {
        runs.push_back({{"method", m}, {"ray_type", rt}, {"refused", refusal}});
        continue;
      }
      progress_line(fmt::format("{} {} {}: {} rays", build.scene, rt, cfg.name(), batch.rays.size()));
      runs.push_back(run_one(p, view, batch, cfg, topt, max_report, host_timing, same));
    }
  }
  json j = {{"scene", build.scene},
            {"camera", ray_args.camera.empty() ? "auto" : ray_args.camera},
            {"width", ray_args.opt.width},
            {"height", ray_args.opt.height},
            {"triangles", p.scene.triangle_count()},
            {"depth", p.bvh.depth},
            {"equal_to_host", same},
            {"runs", runs}};
  std::cout << j.dump(2) << "\n";
  return same ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"GPU capture checked against the host capture, and rays per second of the timing kernel"};
  BuildArgs build;
  RayArgs rays;
  std::string methods = "hash", blocks = "uncle,grand_uncle,postponed", ray_types;
  CudaTimingOptions topt;
  unsigned max_report = 5;
  bool no_host_timing = false;
  add_build_options(&app, build);
  add_ray_options(&app, rays);
  app.add_option("--method", methods, "stack, restart, parent or hash, a comma list of them, or all")
      ->capture_default_str();
  app.add_option("--blocks", blocks, "building blocks of the hash method (comma list, all, none)")
      ->capture_default_str();
  app.add_option("--ray-types", ray_types,
                 "ray types to run in one process (comma list or all; the BVH is built once); "
                 "default: the one --rays names");
  app.add_option("--min-seconds", topt.min_seconds, "kernel time to measure at least")->capture_default_str();
  app.add_option("--min-launches", topt.min_launches, "timed launches at least, after one untimed warm-up")
      ->check(CLI::Range(1u, 1000u))
      ->capture_default_str();
  app.add_option("--max-report", max_report, "mismatching rays listed at most")->capture_default_str();
  app.add_flag("--no-host-timing", no_host_timing, "skip the single-thread host rays per second");
  try {
    app.parse(argc, argv);
    return run(build, rays, methods, blocks, ray_types.empty() ? rays.type : ray_types, topt, max_report,
               !no_host_timing);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trailsim_cuda_bench: error: %s\n", e.what());
    return 2;
  }
}
