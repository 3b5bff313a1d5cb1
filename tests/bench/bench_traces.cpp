// bench_traces: how big host-captured traces are and how fast they are taken.
// For each scene and each ray type (primary, shadow, diffuse) it captures the
// hash method with uncle, grand_uncle and postponed to a temporary file, on one
// core and on all cores (rays made block by block, as trailsim capture does),
// and prints bytes and events per ray, file size and capture rays/s, as a
// table and as one JSON line per row (prefix "json: ").
//
//   bench_traces [SCENE ...] [--width W] [--height H] [--threads N] [--tmp DIR]
//                [--camera SCENE_NAME=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov] [--auto-camera]
//
// Default scenes: ../shared/scenes/conference.glb and dragon.glb beside the
// source tree, 1024x768. The conference room is seen from inside (its
// automatic camera frames it from outside, where three primary rays in four
// miss); --auto-camera uses the automatic camera for every scene.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "cli/common.h"
#include "core/error.h"
#include "golden/golden.h"
#include "golden/stats.h"
#include "traces/capture.h"
#include "traces/trace.h"

#ifndef TRAILSIM_SOURCE_DIR
#define TRAILSIM_SOURCE_DIR "."
#endif

namespace {

namespace fs = std::filesystem;
using namespace ts;

const char* kConferenceInside = "1500,400,500,-500,100,-800,0,1,0,60";

struct Options {
  std::vector<std::string> scenes;
  uint32_t width = 1024, height = 768;
  unsigned threads = 0;
  std::string tmp;
  std::map<std::string, std::string> cameras;  // file name -> camera
  bool auto_camera = false;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "bench_traces: %s\nusage: bench_traces [SCENE ...] [--width W] [--height H] [--threads N] [--tmp DIR]\n"
               "                    [--camera NAME=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov] [--auto-camera]\n",
               why.c_str());
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  o.cameras["conference.glb"] = kConferenceInside;
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) usage(fmt::format("{} needs a value", argv[i]));
    return argv[++i];
  };
  auto number = [&](int& i) -> uint32_t {
    const std::string flag = argv[i], v = value(i);
    char* end = nullptr;
    const unsigned long n = std::strtoul(v.c_str(), &end, 10);
    if (v.empty() || *end || n > 1u << 16) usage(fmt::format("{} wants a number, got '{}'", flag, v));
    return static_cast<uint32_t>(n);
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--width") o.width = number(i);
    else if (a == "--height") o.height = number(i);
    else if (a == "--threads") o.threads = number(i);
    else if (a == "--tmp") o.tmp = value(i);
    else if (a == "--auto-camera") o.auto_camera = true;
    else if (a == "--camera") {
      const std::string v = value(i);
      const auto eq = v.find('=');
      if (eq == std::string::npos) usage("--camera wants NAME=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov");
      o.cameras[v.substr(0, eq)] = v.substr(eq + 1);
    } else if (a == "-h" || a == "--help") usage("capture benchmark");
    else if (!a.empty() && a[0] == '-') usage(fmt::format("unknown option {}", a));
    else o.scenes.push_back(a);
  }
  if (o.width == 0 || o.height == 0) usage("--width and --height must be at least 1");
  if (o.scenes.empty()) {
    const fs::path dir = fs::path(TRAILSIM_SOURCE_DIR) / ".." / "shared" / "scenes";
    o.scenes = {(dir / "conference.glb").lexically_normal().string(), (dir / "dragon.glb").lexically_normal().string()};
  }
  if (o.threads == 0) o.threads = std::max(1u, std::thread::hardware_concurrency());
  if (o.tmp.empty()) o.tmp = fs::temp_directory_path().string();
  return o;
}

struct Row {
  std::string scene, rays_type, camera;
  uint64_t rays = 0, events = 0, file_bytes = 0, raw_bytes = 0;
  double one_core = 0, all_cores = 0;  // rays/s
  unsigned threads = 0;
  bool identical = false;
};

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::vector<Row> rows;
  try {
    for (const std::string& scene : o.scenes) {
      BuildArgs build;
      build.scene = scene;
      Prepared p = prepare(build, true);
      const SceneView view = p.view();
      const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed};
      const std::string refusal = method_refusal(cfg.method, p.bvh.depth, p.hash.has_value());
      if (!refusal.empty()) throw UserError(fmt::format("{}: {}", scene, refusal));
      RayArgs ra;
      ra.opt.width = o.width;
      ra.opt.height = o.height;
      const std::string name = fs::path(scene).filename().string();
      if (!o.auto_camera && o.cameras.count(name)) ra.camera = o.cameras.at(name);
      finish_ray_options(ra);
      for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
        // As trailsim capture does: the rays counted for the header, then made
        // block by block on the capture's workers (their making is timed with
        // the capture, the count is not).
        const RayGenerator gen(type, p.scene, p.bvh, view, ra.opt);
        const TraceHeader h =
            make_trace_header(scene, p.bvh, p.hash ? &*p.hash : nullptr, cfg, gen, gen.count(o.threads));
        const std::string base = (fs::path(o.tmp) / fmt::format("bench_traces_{}_{}", ::getpid(), ray_type_name(type))).string();
        CaptureOptions opt;
        opt.config = cfg;
        Row row;
        row.scene = name;
        row.rays_type = ray_type_name(type);
        row.camera = ra.camera.empty() ? "auto" : ra.camera;
        row.threads = o.threads;
        opt.threads = 1;
        const CaptureResult one = capture_host(view, gen, h, base + "_1.trace", opt);
        opt.threads = o.threads;
        const CaptureResult all = capture_host(view, gen, h, base + "_n.trace", opt);
        {
          const TraceReader r(base + "_1.trace");
          row.raw_bytes = r.raw_bytes();
        }
        row.identical = slurp(base + "_1.trace") == slurp(base + "_n.trace");
        fs::remove(base + "_1.trace");
        fs::remove(base + "_n.trace");
        row.rays = one.rays;
        row.events = one.events;
        row.file_bytes = one.file_bytes;
        row.one_core = one.seconds > 0 ? double(one.rays) / one.seconds : 0;
        row.all_cores = all.seconds > 0 ? double(all.rays) / all.seconds : 0;
        rows.push_back(row);
        std::fprintf(stderr, "bench_traces: %s %s done\n", name.c_str(), row.rays_type.c_str());
      }
    }
  } catch (const UserError& e) {
    std::fprintf(stderr, "bench_traces: error: %s\n", e.what());
    return 2;
  }

  std::cout << fmt::format("trace capture, hash method (uncle, grand_uncle, postponed), {}x{}, zstd level 3, "
                           "{} threads for 'all cores'\n",
                           o.width, o.height, o.threads);
  std::cout << fmt::format("{:<16} {:<8} {:>9} {:>11} {:>10} {:>9} {:>9} {:>7} {:>12} {:>12} {:>9}\n", "scene", "rays",
                           "count", "events/ray", "bytes/ray", "file MB", "raw MB", "ratio", "1 core r/s",
                           "all cores r/s", "same file");
  for (const Row& r : rows) {
    const double n = r.rays ? double(r.rays) : 1.0;
    std::cout << fmt::format("{:<16} {:<8} {:>9} {:>11.1f} {:>10.1f} {:>9.2f} {:>9.2f} {:>7.1f} {:>12.0f} {:>12.0f} {:>9}\n",
                             r.scene, r.rays_type, r.rays, double(r.events) / n, double(r.file_bytes) / n,
                             double(r.file_bytes) / 1e6, double(r.raw_bytes) / 1e6,
                             r.file_bytes ? double(r.raw_bytes) / double(r.file_bytes) : 0.0, r.one_core, r.all_cores,
                             r.identical ? "yes" : "NO");
  }
  for (const Row& r : rows) {
    const double n = r.rays ? double(r.rays) : 1.0;
    const nlohmann::json j = {{"bench", "traces"},
                              {"scene", r.scene},
                              {"ray_type", r.rays_type},
                              {"camera", r.camera},
                              {"width", o.width},
                              {"height", o.height},
                              {"method", "hash"},
                              {"blocks", "uncle,grand_uncle,postponed"},
                              {"rays", r.rays},
                              {"events", r.events},
                              {"events_per_ray", double(r.events) / n},
                              {"file_bytes", r.file_bytes},
                              {"raw_bytes", r.raw_bytes},
                              {"bytes_per_ray", double(r.file_bytes) / n},
                              {"file_mb", double(r.file_bytes) / 1e6},
                              {"capture_rays_per_s_1_core", r.one_core},
                              {"capture_rays_per_s_all_cores", r.all_cores},
                              {"threads", r.threads},
                              {"same_file_any_threads", r.identical}};
    std::cout << "json: " << j.dump() << "\n";
  }
  bool all_same = true;
  for (const Row& r : rows) all_same = all_same && r.identical;
  return all_same ? 0 : 1;
}
