// trailsim replay FILE: a trace through a model of the traversal unit.
#include <fmt/format.h>

#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/model.h"
#include "rtl_model/source/trace_source.h"
#include "rtl_model/stats/text_printer.h"
#include "traces/trace.h"

namespace ts {

void register_replay(CLI::App& app) {
  struct Args {
    std::string file;
    std::string model = "cycle";
    std::string config;
    std::vector<std::string> set;
    uint64_t rays = 0;
    bool json = false;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("replay", "Replay a trace in a model of the traversal unit and print its statistics");
  cmd->add_option("file", a->file, "trace file (trailsim capture)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--model", a->model, "model to run: " + rtl::models_help())
      ->check(CLI::IsMember(rtl::model_names()))
      ->capture_default_str();
  cmd->add_option("--config", a->config, "unit configuration, JSON (trailsim config --defaults prints every key)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", a->set, "override one parameter, KEY=VALUE (e.g. memory.latency=400); may repeat");
  cmd->add_option("--rays", a->rays, "replay only the first N rays (0: all)")->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->add_flag("--quiet", a->quiet, "no progress lines on stderr");
  cmd->callback([a]() {
    rtl::Config cfg = a->config.empty() ? rtl::Config() : rtl::Config::from_file(a->config);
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
    auto model = rtl::make_model(a->model, opt);
    nlohmann::json j = model->run(source, h, cfg);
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
