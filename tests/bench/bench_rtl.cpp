// bench_rtl: host speed of the cycle-level unit model, in simulated node
// visits per host second on one core (target: at least 5 million), counted in
// the simulating thread's CPU seconds so a loaded machine does not skew it. Builds a
// scene (the built-in procedural one unless given), records primary rays with
// the traversal core into memory for each method, and replays each through
// the cycle model with the default configuration. Not a test: it prints a
// table, and one JSON object with --json.
//
//   bench_rtl [SCENE] [--rays-width W] [--rays-height H] [--repeat R] [--only METHOD] [--json]
//             [--stats-out FILE]
//
// --stats-out writes every method's full model statistics, less the host
// timings, to FILE: two runs of the same model must write the same file.
//
// Each method's rays are replayed R times (default 3); the fastest run counts,
// so the number is the model's speed, not the machine's noise.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include "bvh/bvh.h"
#include "core/error.h"
#include "golden/stats.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/model.h"
#include "rtl_model/source/record.h"
#include "scene/scene.h"
#include "cli/common.h"

namespace {

[[noreturn]] void usage(const char* why, int code) {
  if (code) std::fprintf(stderr, "bench_rtl: error: %s\n", why);
  std::fprintf(code ? stderr : stdout,
               "usage: bench_rtl [SCENE] [--rays-width W] [--rays-height H] [--repeat R] [--only METHOD] [--json]\n"
               "                 [--stats-out FILE]\n"
               "  METHOD: stack, restart, parent, hash (uncle, grand_uncle, postponed) or hash-none\n"
               "  --stats-out FILE: every method's full statistics, less host timings, as JSON\n");
  std::exit(code);
}

// The host's processor and its clock, as the kernel names them: the speed
// is that core's.
std::string host_cpu() {
  std::ifstream f("/proc/cpuinfo");
  std::string model = "unknown", mhz;
  auto field = [](const std::string& line) {
    const auto c = line.find(':');
    const auto b = c == std::string::npos ? std::string::npos : line.find_first_not_of(" \t", c + 1);
    return b == std::string::npos ? std::string() : line.substr(b);
  };
  for (std::string line; std::getline(f, line) && line.find_first_not_of(" \t") != std::string::npos;) {
    if (line.rfind("model name", 0) == 0) model = field(line);
    if (line.rfind("cpu MHz", 0) == 0) mhz = field(line);
  }
  return mhz.empty() ? model : fmt::format("{} at {} MHz", model, mhz);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ts;
  std::string scene_spec = "default";
  uint32_t width = 256, height = 192;
  bool json = false;
  int repeat = 3;
  std::string stats_out;
  std::string only;  // stack, restart, parent, hash (default blocks) or hash-none; empty: all
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) usage(fmt::format("{} needs a value", argv[i]).c_str(), 2);
    return argv[++i];
  };
  auto number = [&](int& i, unsigned long lo, unsigned long hi) -> unsigned long {
    const std::string flag = argv[i], v = value(i);
    char* end = nullptr;
    const unsigned long n = std::strtoul(v.c_str(), &end, 10);
    if (v.empty() || *end || n < lo || n > hi)
      usage(fmt::format("{} wants a whole number from {} to {}, got '{}'", flag, lo, hi, v).c_str(), 2);
    return n;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--rays-width") {
      width = static_cast<uint32_t>(number(i, 1, 16384));
    } else if (a == "--rays-height") {
      height = static_cast<uint32_t>(number(i, 1, 16384));
    } else if (a == "--only") {
      only = value(i);
      if (only != "stack" && only != "restart" && only != "parent" && only != "hash" && only != "hash-none")
        usage(fmt::format("--only {}: no such method", only).c_str(), 2);
    } else if (a == "--stats-out") {
      stats_out = value(i);
    } else if (a == "--repeat") {
      repeat = static_cast<int>(number(i, 1, 1000));
    } else if (a == "-h" || a == "--help") {
      usage("", 0);
    } else if (!a.empty() && a[0] == '-') {
      usage(fmt::format("unknown option {}", a).c_str(), 2);
    } else {
      scene_spec = a;
    }
  }
  const std::string cpu = host_cpu();
  try {
    const Scene scene = load_scene(scene_spec);
    BuildOptions bo;
    const Bvh bvh = build_bvh(scene, bo);
    const PerfectHash hash = build_bvh_hash(bvh, HashOptions{});
    const HashView hv = hash.view();
    const SceneView view = scene_view(bvh, &hv);
    RayOptions ro;
    ro.width = width;
    ro.height = height;
    const RayBatch batch = make_rays(RayType::Primary, scene, bvh, view, ro);
    if (!json)
      std::printf("scene %s: %zu triangles, depth %u; %zu primary rays; host %s\n", scene_spec.c_str(),
                  scene.triangle_count(), bvh.depth, batch.rays.size(), cpu.c_str());

    struct Case {
      Method m;
      uint32_t blocks;
    };
    const Case cases[] = {{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed},
                          {Method::Hash, 0},
                          {Method::Stack, 0},
                          {Method::Restart, 0},
                          {Method::Parent, 0}};
    nlohmann::json out = nlohmann::json::array();
    nlohmann::json all_stats = nlohmann::json::object();
    double worst = 1e300;
    if (!json)
      std::printf("%-36s %10s %12s %10s %8s %14s %14s\n", "method", "visits", "cycles", "cyc/ray", "cpu s", "visits/s",
                  "cycles/s");
    for (const Case& c : cases) {
      const std::string key = c.m == Method::Hash ? (c.blocks ? "hash" : "hash-none") : method_name(c.m);
      if (!only.empty() && only != key) continue;
      TraversalParams prm;
      prm.method = c.m;
      prm.blocks = c.blocks;
      rtl::MemoryRaySource src;
      record_rays(view, batch.rays, prm, src);
      const TraceHeader h = rtl::header_for(view, prm, "primary", hash.d_entry_bits, hash.t_entry_bits);
      nlohmann::json r;
      for (int k = 0; k < repeat; ++k) {
        src.rewind();
        auto model = rtl::make_model("cycle");
        nlohmann::json rk = model->run(src, h, rtl::Config());
        if (k == 0 || rk["sim_cpu_seconds"].get<double>() < r["sim_cpu_seconds"].get<double>()) r = std::move(rk);
      }
      const std::string name = c.m == Method::Hash ? fmt::format("hash[{}]", blocks_name(c.blocks)) : method_name(c.m);
      const double vps = r["node_visits_per_second"].get<double>();
      // Simulated cycles per CPU second: the model's speed per cycle, which
      // differs less between methods than its speed per visit (restart and
      // parent need more cycles per visit).
      const double cps = r["cycles"].get<double>() / std::max(r["sim_cpu_seconds"].get<double>(), 1e-9);
      if (!stats_out.empty()) {
        nlohmann::json sr = r;
        for (const char* k : {"sim_seconds", "sim_cpu_seconds", "node_visits_per_second"}) sr.erase(k);
        all_stats[name] = std::move(sr);
      }
      worst = std::min(worst, vps);
      out.push_back({{"method", name},
                     {"node_visits", r["traversal"]["node_visits"]},
                     {"cycles", r["cycles"]},
                     {"cycles_per_ray", r["cycles_per_ray"]},
                     {"sim_seconds", r["sim_seconds"]},
                     {"sim_cpu_seconds", r["sim_cpu_seconds"]},
                     {"node_visits_per_second", vps},
                     {"cycles_per_second", cps},
                     {"cycles_operated", r["host"]["cycles_operated"]}});
      if (!json)
        std::printf("%-36s %10llu %12llu %10.1f %8.3f %14.0f %14.0f\n", name.c_str(),
                    static_cast<unsigned long long>(r["traversal"]["node_visits"].get<uint64_t>()),
                    static_cast<unsigned long long>(r["cycles"].get<uint64_t>()), r["cycles_per_ray"].get<double>(),
                    r["sim_cpu_seconds"].get<double>(), vps, cps);
    }
    if (!stats_out.empty()) {
      write_file_atomic(stats_out, all_stats.dump(1) + "\n");
    }
    if (json) {
      std::cout << nlohmann::json{{"scene", scene_spec}, {"rays", batch.rays.size()}, {"host_cpu", cpu}, {"results", out},
                                  {"min_node_visits_per_second", worst}, {"target", 5e6}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("slowest: %.2f M node visits/s (target 5 M)\n", worst / 1e6);
    }
  } catch (const UserError& e) {
    std::fprintf(stderr, "bench_rtl: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
