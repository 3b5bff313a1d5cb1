// trailsim check SCENE: every ray of a batch through a method, against Embree.
#include <fmt/format.h>

#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "golden/golden.h"

namespace ts {

void register_check(CLI::App& app) {
  struct Args {
    BuildArgs build;
    RayArgs rays;
    std::string method = "hash";
    std::string blocks = "uncle,grand_uncle,postponed";
    unsigned threads = 0;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("check",
                                 "Trace a ray batch with a traversal method and compare every result with Embree's "
                                 "rtcIntersect1 / rtcOccluded1; exit 1 on any mismatch");
  add_build_options(cmd, a->build);
  add_ray_options(cmd, a->rays);
  cmd->add_option("--method", a->method, "stack, restart, parent, hash, or all (every method and block combination)")
      ->check(CLI::IsMember({"stack", "restart", "parent", "hash", "all"}))
      ->capture_default_str();
  cmd->add_option("--blocks", a->blocks,
                  "building blocks of the hash method: comma list of uncle, grand_uncle, postponed, tmask, resume; "
                  "or all, none")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "host threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->callback([a]() {
    finish_ray_options(a->rays);
    const RayType type = parse_ray_type(a->rays.type);
    std::vector<MethodConfig> configs;
    if (a->method == "all") {
      configs = all_method_configs();
    } else {
      configs.push_back({parse_method(a->method), parse_blocks(a->blocks)});
      if (configs[0].method != Method::Hash) configs[0].blocks = 0;
    }
    Prepared p = prepare(a->build, true);
    const SceneView view = p.view();
    // Rays made a window at a time, each window traced by Embree and every
    // config: memory does not grow with the batch.
    const RayGenerator gen(type, p.scene, p.bvh, view, a->rays.opt);
    EmbreeReference ref(p.scene);
    const StreamedCheck checked = run_check_streamed(p.scene, p.bvh, view, gen, ref, configs, a->threads);
    progress_line(fmt::format("{} {} rays ({} not generated: primary miss)", checked.rays, ray_type_name(type),
                              checked.not_generated));
    uint64_t total_mismatch = 0;
    nlohmann::json results = nlohmann::json::array();
    for (const CheckResult& r : checked.results) {
      const MethodConfig& cfg = r.config;
      total_mismatch += r.mismatches;
      results.push_back(r.to_json());
      if (!a->json) {
        if (!r.refused.empty())
          std::cout << fmt::format("{:<40} refused: {}\n", cfg.name(), r.refused);
        else
          std::cout << fmt::format("{:<40} {} rays, {} mismatches, {:.1f} nodes/ray, {:.2f} Mrays/s\n", cfg.name(),
                                   r.rays, r.mismatches, double(r.counts.nodes_visited()) / double(std::max<uint64_t>(1, r.rays)),
                                   r.seconds > 0 ? r.rays / r.seconds / 1e6 : 0.0);
        for (const auto& e : r.examples) std::cout << "    " << e << "\n";
      }
    }
    if (a->json) {
      nlohmann::json j;
      j["scene"] = describe(p)["scene"];
      j["bvh"] = describe(p)["bvh"];
      j["ray_type"] = ray_type_name(type);
      j["rays"] = checked.rays;
      j["not_generated"] = checked.not_generated;
      j["mismatches"] = total_mismatch;
      j["tolerance"] = kCheckTolerance;
      if (results.size() == 1) {
        // One method: its result at the top level, as the keys ask.
        for (auto& [k, v] : results[0].items()) j[k] = v;
      } else {
        j["method"] = "all";
        j["results"] = results;
      }
      std::cout << j.dump(2) << "\n";
    }
    if (total_mismatch) throw CLI::RuntimeError(1);
  });
}

}  // namespace ts
