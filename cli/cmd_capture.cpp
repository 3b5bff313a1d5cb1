// trailsim capture SCENE -o FILE: record the events of every ray of a batch
// into a trace file (traces/FORMAT.md), on the host or (cuda/) on a GPU.
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "golden/golden.h"
#include "golden/stats.h"
#include "traces/capture.h"
#ifdef TRAILSIM_HAVE_CUDA
#include "cuda/cuda_capture.h"
#endif

namespace ts {

#ifdef TRAILSIM_HAVE_CUDA
/// The GPU capture's plug, defined in cuda/cuda_capture.cpp (the CLI is
/// compiled with TRAILSIM_HAVE_CUDA exactly when cuda/ is linked in).
/// Contract: returns true when a GPU capture can run now; otherwise false and,
/// when `why` is not null, the reason in words (no device, driver too old, ...).
/// The capture itself is capture_cuda (cuda/cuda_capture.h), capture_host's
/// twin.
bool cuda_capture_available(std::string* why);
#endif

namespace {

/// Refuses --device cuda where it cannot run, before any scene is loaded.
void require_cuda() {
#ifndef TRAILSIM_HAVE_CUDA
  throw UserError("this trailsim was built without CUDA; use --device cpu");
#else
  std::string why;
  if (!cuda_capture_available(&why))
    throw UserError(fmt::format("no GPU capture possible: {}; use --device cpu", why.empty() ? "no CUDA device" : why));
#endif
}

/// The GPU capture of the batch made whole: the kernels read every ray of it
/// from device memory (cuda/cuda_capture.h).
CaptureResult capture_whole_batch(const std::string& device, const Prepared& p, const SceneView& view, RayType type,
                                  const RayOptions& rays, const std::string& scene, const MethodConfig& cfg,
                                  const std::string& path, const CaptureOptions& opt) {
  TS_ASSERT(device == "cuda", "the host capture makes its rays block by block");
  const auto t_rays = std::chrono::steady_clock::now();
  const RayBatch batch = make_rays(type, p.scene, p.bvh, view, rays);
  progress_line(fmt::format("{} {} rays ({} not generated: primary miss) in {:.2f} s", batch.rays.size(),
                            ray_type_name(type), batch.not_generated,
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_rays).count()));
  TraceHeader header = make_trace_header(scene, p.bvh, p.hash ? &*p.hash : nullptr, cfg, batch);
  header.trailsim_version = TRAILSIM_VERSION;
#ifdef TRAILSIM_HAVE_CUDA
  return capture_cuda(view, batch, header, path, opt, 0);
#else
  (void)path;
  (void)opt;
  TS_PANIC("require_cuda refuses --device cuda without CUDA");
#endif
}

/// The host capture: rays made block by block on the workers, after one
/// pass that counts them for the header (secondary rays: every primary ray
/// traced once more), so memory does not grow with the batch.
CaptureResult capture_streamed(const Prepared& p, const SceneView& view, RayType type, const RayOptions& rays,
                               const std::string& scene, const MethodConfig& cfg, const std::string& path,
                               const CaptureOptions& opt) {
  const RayGenerator gen(type, p.scene, p.bvh, view, rays);
  const auto t_count = std::chrono::steady_clock::now();
  const RayGenerator::Count count = gen.count(opt.threads);
  progress_line(fmt::format("{} {} rays ({} not generated: primary miss){}", count.rays, ray_type_name(type),
                            count.not_generated,
                            type == RayType::Primary
                                ? std::string()
                                : fmt::format(", counted in {:.2f} s",
                                              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_count)
                                                  .count())));
  TraceHeader header = make_trace_header(scene, p.bvh, p.hash ? &*p.hash : nullptr, cfg, gen, count);
  header.trailsim_version = TRAILSIM_VERSION;
  return capture_host(view, gen, header, path, opt);
}

std::string mb(uint64_t bytes) { return fmt::format("{:.2f} MB", double(bytes) / 1e6); }

}  // namespace

void register_capture(CLI::App& app) {
  struct Args {
    BuildArgs build;
    RayArgs rays;
    std::string method = "hash";
    std::string blocks = "uncle,grand_uncle,postponed";
    std::string device = "cpu";
    std::string out;
    uint32_t chunk_rays = 1024;
    uint32_t max_events = 1u << 22;
    unsigned threads = 0;
    int level = 3;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("capture",
                                 "Trace a ray batch with one method and record every event of every ray into a trace "
                                 "file (versioned, zstd-compressed, checksummed; see traces/FORMAT.md)");
  add_build_options(cmd, a->build);
  add_ray_options(cmd, a->rays);
  cmd->add_option("--method", a->method, "traversal method: stack, restart, parent or hash")
      ->check(CLI::IsMember({"stack", "restart", "parent", "hash"}))
      ->capture_default_str();
  cmd->add_option("--blocks", a->blocks,
                  "building blocks of the hash method: comma list of uncle, grand_uncle, postponed, tmask, resume; "
                  "or all, none")
      ->capture_default_str();
  cmd->add_option("--device", a->device, "where to trace: cpu (the host build of the traversal core) or cuda")
      ->check(CLI::IsMember({"cpu", "cuda"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", a->out, "trace file to write (replaced atomically when the capture succeeds)")
      ->required();
  cmd->add_option("--chunk-rays", a->chunk_rays, "rays per compressed chunk (the unit of seeking)")
      ->check(CLI::Range(1u, 1u << 24))
      ->capture_default_str();
  cmd->add_option("--max-events-per-ray", a->max_events,
                  "refuse a ray that needs more events than this (the GPU capture's buffer per ray)")
      ->check(CLI::Range(1u, 1u << 26))
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "host threads for traversal and compression (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--zstd-level", a->level, "zstd compression level")->check(CLI::Range(1, 19))->capture_default_str();
  cmd->add_flag("--json", a->json, "print the summary as one JSON object");
  cmd->callback([a]() {
    namespace fs = std::filesystem;
    finish_ray_options(a->rays);
    const RayType type = parse_ray_type(a->rays.type);
    MethodConfig cfg{parse_method(a->method), parse_blocks(a->blocks)};
    if (cfg.method != Method::Hash) cfg.blocks = 0;
    if (a->device == "cuda") require_cuda();
    // Fail on an impossible output path before minutes of preparation.
    const fs::path target(a->out);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw UserError(fmt::format("{}: cannot write the trace: folder {} does not exist", a->out, dir.string()));
    if (fs::is_directory(target, ec)) throw UserError(fmt::format("{}: is a folder, not a trace file", a->out));

    Prepared p = prepare(a->build, true);
    const std::string refusal = method_refusal(cfg.method, p.bvh.depth, p.hash.has_value());
    if (!refusal.empty())
      throw UserError(fmt::format("method {} cannot run on this tree: {}{}", cfg.name(), refusal,
                                  p.hash_error.empty() || cfg.method != Method::Hash ? "" : " (" + p.hash_error + ")"));
    const SceneView view = p.view();
    CaptureOptions opt;
    opt.config = cfg;
    opt.chunk_rays = a->chunk_rays;
    opt.max_events_per_ray = a->max_events;
    opt.threads = a->threads;
    opt.zstd_level = a->level;
    opt.progress = [](uint64_t done, uint64_t total) {
      progress_line(fmt::format("capture: {} / {} rays ({:.0f}%)", done, total, 100.0 * double(done) / double(total)));
    };
    const CaptureResult r =
        a->device == "cpu" ? capture_streamed(p, view, type, a->rays.opt, a->build.scene, cfg, a->out, opt)
                           : capture_whole_batch(a->device, p, view, type, a->rays.opt, a->build.scene, cfg, a->out, opt);
    const double per_ray = r.rays ? double(r.file_bytes) / double(r.rays) : 0.0;
    const double ev_ray = r.rays ? double(r.events) / double(r.rays) : 0.0;
    if (a->json) {
      nlohmann::json j = {{"path", a->out},
                          {"rays", r.rays},
                          {"events", r.events},
                          {"file_bytes", r.file_bytes},
                          {"bytes_per_ray", per_ray},
                          {"events_per_ray", ev_ray},
                          {"max_events_per_ray", r.max_events_per_ray},
                          {"seconds", r.seconds},
                          {"rays_per_second", r.seconds > 0 ? double(r.rays) / r.seconds : 0.0},
                          {"header", TraceReader(a->out).header().to_json()}};  // as written (cuda fills device fields)
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << fmt::format("{}: {} rays, {} events, {} bytes ({}), {:.1f} bytes/ray, {:.1f} events/ray, {:.2f} s "
                               "({:.0f} rays/s)\n",
                               a->out, r.rays, r.events, r.file_bytes, mb(r.file_bytes), per_ray, ev_ray, r.seconds,
                               r.seconds > 0 ? double(r.rays) / r.seconds : 0.0);
    }
  });
}

}  // namespace ts
