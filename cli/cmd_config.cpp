// trailsim config: the traversal-unit model's parameters. --defaults prints
// the full default configuration (a file `replay --config` takes back),
// --describe the table of every parameter with its unit, range and meaning,
// --check FILE validates a configuration and prints all it sets, --presets
// lists the shipped presets (replay --preset NAME) with what each sets and why.
#include <fmt/format.h>

#include <iostream>

#include "cli/commands.h"
#include "core/error.h"
#include "rtl_model/config/config.h"
#include "rtl_model/config/presets.h"

namespace ts {

void register_config(CLI::App& app) {
  struct Args {
    bool defaults = false;
    bool describe = false;
    std::string check;
    bool json = false;
    bool presets = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("config", "Print or check the traversal-unit model's configuration (trailsim replay --config)");
  auto* d = cmd->add_flag("--defaults", a->defaults, "print the full default configuration as JSON");
  auto* t = cmd->add_flag("--describe", a->describe, "print every parameter: default, unit, allowed range, meaning");
  auto* c = cmd->add_option("--check", a->check, "read a configuration file, refuse what is wrong, print the full result")
                ->check(CLI::ExistingFile);
  auto* pr = cmd->add_flag("--presets", a->presets,
                           "list the shipped presets (replay --preset NAME): each value they set with its source");
  cmd->add_flag("--json", a->json, "with --describe: the table as a JSON array; with --presets: the preset files");
  d->excludes(t)->excludes(c)->excludes(pr);
  t->excludes(c)->excludes(pr);
  c->excludes(pr);
  cmd->callback([a]() {
    using rtl::ParamSpec;
    if (a->defaults) {
      std::cout << rtl::default_config_json().dump(2) << "\n";
    } else if (a->describe) {
      if (a->json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const ParamSpec& s : rtl::param_table()) {
          nlohmann::json e = {{"name", s.name}, {"unit", s.unit}, {"help", s.help}};
          if (s.choices) {
            e["choices"] = s.choice_list();
            e["default"] = s.choice_list().at(static_cast<std::size_t>(s.def));
          } else if (s.real) {
            e["default"] = s.rdef;
            e["min"] = s.rmin;
            e["max"] = s.rmax;
            e["real"] = true;
          } else {
            e["default"] = s.def;
            e["min"] = s.min;
            e["max"] = s.max;
          }
          if (s.source) e["source"] = s.source;
          arr.push_back(e);
        }
        std::cout << arr.dump(2) << "\n";
      } else {
        std::cout << rtl::describe_params();
      }
    } else if (a->presets) {
      if (a->json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const rtl::Preset& p : rtl::presets()) arr.push_back(p.doc);
        std::cout << arr.dump(2) << "\n";
        return;
      }
      for (const rtl::Preset& p : rtl::presets()) {
        std::cout << fmt::format("{}\n  {}\n", p.name, p.description);
        for (const auto& [k, v] : p.doc["config"].items())
          std::cout << fmt::format("    {:<32} {:<10} {}\n", k, v.is_string() ? v.get<std::string>() : v.dump(),
                                   p.doc["sources"].value(k, std::string()));
        if (p.doc.contains("unsourced"))
          for (const auto& u : p.doc["unsourced"]) std::cout << fmt::format("    not from a figure: {}\n", u.get<std::string>());
        if (p.doc.contains("notes"))
          for (const auto& n : p.doc["notes"]) std::cout << fmt::format("    note: {}\n", n.get<std::string>());
      }
    } else if (!a->check.empty()) {
      std::cout << rtl::Config::from_file(a->check).to_json().dump(2) << "\n";
    } else {
      throw UserError("trailsim config: give --defaults, --describe, --presets or --check FILE");
    }
  });
}

}  // namespace ts
