// trailsim replay FILE: a trace through a model of the traversal unit.
#include <fmt/format.h>

#include <fstream>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/heatmap.h"
#include "core/error.h"
#include "rtl_model/config/config.h"
#include "rtl_model/config/presets.h"
#include "rtl_model/cost/cost.h"
#include "rtl_model/model/model.h"
#include "rtl_model/model/functional_model.h"
#include "rtl_model/model/sampled_model.h"
#include "rtl_model/source/trace_source.h"
#include "rtl_model/stats/text_printer.h"
#include "traces/trace.h"

namespace ts {

void register_replay(CLI::App& app) {
  struct Args {
    std::string file;
    std::string model = "cycle";
    std::string config;
    std::string preset;
    std::string synth;
    std::vector<std::string> set;
    uint64_t rays = 0;
    bool json = false;
    bool quiet = false;
    rtl::SampleOptions sample;
    std::string heatmap;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("replay", "Replay a trace in a model of the traversal unit and print its statistics");
  cmd->add_option("file", a->file, "trace file (trailsim capture)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--model", a->model, "model to run: " + rtl::models_help())
      ->check(CLI::IsMember(rtl::model_names()))
      ->capture_default_str();
  cmd->add_option("--preset", a->preset,
                  "start from a shipped preset (trailsim config --presets lists them) or a preset file NAME.json; "
                  "--config and --set apply on top of it");
  cmd->add_option("--config", a->config, "unit configuration, JSON (trailsim config --defaults prints every key)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", a->set, "override one parameter, KEY=VALUE (e.g. memory.latency=400); may repeat");
  cmd->add_option("--synth", a->synth,
                  "folder of synthesis reports (scripts/synth.sh --out DIR: DIR/BLOCK_wWIDTH.json) whose gate "
                  "equivalents give the logic area in the result's \"area\"; without it logic is not counted")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--rays", a->rays, "replay only the first N rays (0: all)")->capture_default_str();
  auto* g = cmd->add_option_group("Sampled model");
  g->add_option("--unit-rays", a->sample.unit_rays, "rays measured per sample unit")
      ->check(CLI::Range(1u, 1u << 24))
      ->capture_default_str();
  g->add_option("--warmup-rays", a->sample.warmup_rays, "rays of detailed warm-up before each unit")
      ->check(CLI::Range(0u, 1u << 24))
      ->capture_default_str();
  g->add_option("--warm-rays", a->sample.warm_rays,
                "rays before each unit's warm-up that only warm the caches (functional warming; 0: none)")
      ->check(CLI::Range(0u, 1u << 24))
      ->capture_default_str();
  g->add_option("--tail-rays", a->sample.tail_rays,
                "rays simulated in detail after each unit, so that its rays end among others")
      ->check(CLI::Range(1u, 1u << 24))
      ->capture_default_str();
  g->add_option("--units", a->sample.units, "sample units to start with (at least 2)")
      ->check(CLI::Range(2u, 1u << 24))
      ->capture_default_str();
  g->add_option("--target-error", a->sample.target_error,
                "add units until the 95% interval's relative half-width is below this (e.g. 0.01); 0: take --units once")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  g->add_option("--sample-seed", a->sample.seed, "seed of the random place drawn in each stratum")->capture_default_str();
  g->add_option("--sample-order", a->sample.order,
                "how places are ordered before they are cut into strata: image (by mean pixel, down and up column "
                "bands as wide as a place: strata are compact patches of the image) or trace (trace order: stripes "
                "of rows)")
      ->check(CLI::IsMember({"image", "trace"}))
      ->capture_default_str();
  cmd->add_option("--heatmap", a->heatmap,
                  "write per-pixel cycles, nodes visited and hash lookups to this OpenEXR file (and FILE.f32 with "
                  "FILE.f32.json beside it for previews); cycle and functional models")
      ->check([](const std::string& s) { return s.empty() ? std::string("needs a file name") : std::string(); });
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->add_flag("--quiet", a->quiet, "no progress lines on stderr");
  cmd->callback([a]() {
    // Defaults, then the preset, then the file, then each --set; checked once at the end.
    rtl::Config cfg;
    std::string preset_name;
    if (!a->preset.empty()) {
      const rtl::Preset p = rtl::find_preset(a->preset);
      rtl::apply_preset(cfg, p);
      preset_name = p.name;
    }
    if (!a->config.empty()) {
      std::ifstream in(a->config);
      if (!in) throw UserError(fmt::format("{}: cannot read the configuration file", a->config));
      nlohmann::json cj;
      try {
        in >> cj;
      } catch (const nlohmann::json::exception& e) {
        throw UserError(fmt::format("{}: not valid JSON: {}", a->config, e.what()));
      }
      cfg.apply_json(cj, a->config);
      cfg.validate(a->config);
    }
    for (const std::string& kv : a->set) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) throw UserError(fmt::format("--set '{}': expected KEY=VALUE", kv));
      const std::string key = kv.substr(0, eq), text = kv.substr(eq + 1);
      // A number or true/false as JSON; anything else is a choice name.
      nlohmann::json v = nlohmann::json::parse(text, nullptr, false);
      if (v.is_discarded() || v.is_object() || v.is_array()) v = text;
      cfg.set(key, v, "--set");
    }
    cfg.validate("--set");

    const TraceReader reader(a->file);
    const TraceHeader& h = reader.header();
    rtl::TraceRaySource source(reader, a->rays);
    rtl::RunOptions opt;
    if (!a->quiet) {
      opt.progress = [](uint64_t done, uint64_t total, double s) {
        progress_line(fmt::format("replay: {} / {} rays ({:.1f}%), {:.1f} k rays/s", done, total,
                                  total ? 100.0 * double(done) / double(total) : 0.0, double(done) / s / 1e3));
      };
    }
    if (!a->heatmap.empty() && a->model == "sampled")
      throw UserError("--heatmap needs every ray simulated: use --model cycle or --model functional");
    if (!a->heatmap.empty() && (h.width == 0 || h.height == 0))
      throw UserError(fmt::format("{}: the trace holds no image size, so it has no heat map", a->file));
    std::vector<rtl::RayTiming> timings;
    std::vector<rtl::FunctionalRay> per_ray;
    if (!a->heatmap.empty()) opt.ray_timings = &timings;
    std::unique_ptr<rtl::Model> model;
    std::unique_ptr<rtl::RayStore> store;
    if (a->model == "sampled") {
      // Seek to the units in the file; with --rays, sample the first N rays.
      store = a->rays ? rtl::memory_ray_store(source) : rtl::trace_ray_store(reader);
      model = std::make_unique<rtl::SampledModel>(opt, a->sample, store.get());
    } else {
      model = rtl::make_model(a->model, opt);
      if (auto* f = dynamic_cast<rtl::FunctionalModel*>(model.get()); f && !a->heatmap.empty()) f->record_rays(&per_ray);
    }
    nlohmann::json j = model->run(source, h, cfg);
    if (!a->heatmap.empty()) {
      HeatMap m(h.width, h.height, {"cycles", "nodes", "hash_lookups"},
                {a->model == "cycle" ? "cycles, load to retire"
                                     : "cycles, operations in series",
                 "nodes visited", "hash lookups"});
      m.model = a->model;
      // The trace again, for each ray's pixel and counts.
      rtl::TraceRaySource again(reader, a->rays);
      RayRecord rec;
      std::vector<Event> ev;
      uint64_t i = 0;
      while (again.next(rec, ev)) {
        uint32_t nodes = 0, lookups = 0;
        for (uint32_t e = 0; e < rec.event_count; ++e) {
          const auto k = static_cast<EventKind>(ev[e].kind);
          nodes += k == EventKind::NodeFetch || k == EventKind::Leaf;
          lookups += k == EventKind::HashRead;
        }
        double cycles = 0;
        if (a->model == "cycle") {
          if (i >= timings.size()) throw UserError("heat map: the cycle model retired fewer rays than the trace holds");
          cycles = double(timings[i].retire - timings[i].dispatch);
        } else {
          if (i >= per_ray.size()) throw UserError("heat map: the model reported fewer rays than the trace holds");
          cycles = double(per_ray[i].latency);
        }
        m.add(rec.pixel, 0, cycles);
        m.add(rec.pixel, 1, nodes);
        m.add(rec.pixel, 2, lookups);
        ++i;
      }
      const auto files = write_heatmap(m, a->heatmap);
      j["heatmap"] = {{"exr", files[0]}, {"raw", files[1]}, {"sidecar", files[2]}, {"width", h.width},
                      {"height", h.height}, {"channels", m.channels}};
      if (!a->quiet) progress_line(fmt::format("replay: heat map written to {}", files[0]));
    }
    if (!a->synth.empty()) {
      // Logic area of the synthesized blocks at the unit's trail width.
      const rtl::TraceInfo ti = rtl::trace_info(h);
      const rtl::Config ran = rtl::Config::from_json(j["config"], "the replay's configuration");
      const nlohmann::json logic = rtl::synth_logic(a->synth, ti, j["registers"]["trail"]["bits"].get<uint32_t>(), ran);
      j["area"]["logic"] = logic;
      j["area"]["logic_mm2"] = logic["mm2"];
      j["area"]["total_mm2"] = j["area"]["storage_mm2"].get<double>() + logic["mm2"].get<double>();
    }
    if (!preset_name.empty()) j["preset"] = preset_name;
    j["trace"] = h.to_json();
    j["trace"]["file"] = a->file;
    if (a->json) {
      std::cout << j.dump(2) << "\n";
    } else {
      rtl::print_text(j, std::cout);
    }
  });
}

}  // namespace ts
