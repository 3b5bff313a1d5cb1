// trailsim check SCENE: every ray of a batch through a method, against Embree.
#include <fmt/format.h>

#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "golden/explain.h"
#include "golden/golden.h"

namespace ts {

namespace {

struct CheckArgs {
  BuildArgs build;
  RayArgs rays;
  std::string method = "hash";
  std::string blocks = "uncle,grand_uncle,postponed";
  unsigned threads = 0;
  bool json = false;
  int64_t ray = -1;
  bool explain = false;
};

// `--ray N`: that one ray under each config, judged as the whole check
// judges it; with `--explain`, everything about it.
void check_one_ray(const Prepared& p, const SceneView& view, const RayBatch& batch, std::size_t i,
                   const std::vector<MethodConfig>& configs, const EmbreeReference& ref, bool explain, bool json) {
  if (i >= batch.rays.size())
    throw UserError(fmt::format("--ray {}: the batch has {} rays (0 to {})", i, batch.rays.size(),
                                batch.rays.size() == 0 ? 0 : batch.rays.size() - 1));
  nlohmann::json out = nlohmann::json::array();
  uint64_t mismatches = 0;
  const bool shadow = batch.type == RayType::Shadow;
  for (const MethodConfig& cfg : configs) {
    if (explain) {
      const Explanation e = explain_ray(p.scene, p.bvh, view, batch, i, cfg, ref);
      mismatches += e.verdict.kind == VerdictKind::Mismatch;
      if (json)
        out.push_back(explanation_json(e));
      else
        std::cout << explanation_text(e) << (configs.size() > 1 ? "\n" : "");
      continue;
    }
    const std::string refused = method_refusal(cfg.method, p.bvh.depth, view.hash.t != nullptr);
    if (!refused.empty()) {
      if (!json) std::cout << fmt::format("{:<40} refused: {}\n", cfg.name(), refused);
      continue;
    }
    CountingHooks hooks;
    const Hit h = trace_one(view, batch, i, cfg, hooks);
    const RefHit rf = shadow ? ref.occluded(batch.rays[i]) : ref.intersect(batch.rays[i]);
    const RayVerdict v = judge_ray(p.scene, batch.rays[i], shadow, h, rf);
    mismatches += v.kind == VerdictKind::Mismatch;
    static const char* kinds[] = {"agree", "mismatch", "embree_wrong", "tie"};
    if (json)
      out.push_back({{"config", cfg.name()}, {"verdict", kinds[static_cast<int>(v.kind)]}, {"why", v.why}});
    else
      std::cout << fmt::format("{:<40} ray {}: {}{}\n", cfg.name(), i, kinds[static_cast<int>(v.kind)],
                               v.why.empty() ? "" : ": " + v.why);
  }
  if (json) std::cout << (out.size() == 1 ? out[0] : out).dump(2) << "\n";
  if (mismatches) throw CLI::RuntimeError(1);
}

}  // namespace

void register_check(CLI::App& app) {
  using Args = CheckArgs;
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
  cmd->add_option("--ray", a->ray, "check only ray N of the batch (its index as the check's examples give it)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--explain", a->explain,
                "with --ray N: print every node and leaf the traversal visited with its box intervals, the path to "
                "the leaf of Embree's triangle, where the two part, and both triangle tests in float and double");
  cmd->callback([a]() {
    if (a->explain && a->ray < 0) throw UserError("--explain needs --ray N: the index of the ray to explain");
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
    if (a->ray >= 0) {
      // One ray: the whole batch is made (as make_rays numbers its rays) and
      // only ray N is traced.
      const RayBatch batch = make_rays(type, p.scene, p.bvh, view, a->rays.opt);
      check_one_ray(p, view, batch, static_cast<std::size_t>(a->ray), configs, ref, a->explain, a->json);
      return;
    }
    const StreamedCheck checked = run_check_streamed(p.scene, p.bvh, view, gen, ref, configs, a->threads);
    progress_line(fmt::format("{} {} rays ({} not generated: primary miss)", checked.rays, ray_type_name(type),
                              checked.not_generated));
    uint64_t total_mismatch = 0;
    nlohmann::json results = nlohmann::json::array();
    for (const CheckResult& r : checked.results) {
      const MethodConfig& cfg = r.config;
      total_mismatch += r.mismatches;
      results.push_back(r.to_json());
      if (r.refused.empty()) {
        nlohmann::json cmds = nlohmann::json::array();
        for (uint64_t i : r.example_rays) cmds.push_back(check_explain_command(a->build, a->rays, cfg, i));
        results.back()["mismatch_explain"] = cmds;
      }
      if (!a->json) {
        if (!r.refused.empty())
          std::cout << fmt::format("{:<40} refused: {}\n", cfg.name(), r.refused);
        else
          std::cout << fmt::format("{:<40} {} rays, {} mismatches, {:.1f} nodes/ray, {:.2f} Mrays/s\n", cfg.name(),
                                   r.rays, r.mismatches, double(r.counts.nodes_visited()) / double(std::max<uint64_t>(1, r.rays)),
                                   r.seconds > 0 ? r.rays / r.seconds / 1e6 : 0.0);
        for (std::size_t k = 0; k < r.examples.size(); ++k)
          std::cout << "    " << r.examples[k] << "\n      explain: " << check_explain_command(a->build, a->rays, cfg, r.example_rays[k])
                    << "\n";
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
