#include "rtl_model/model/model.h"

#include <fmt/format.h>

#include "core/error.h"
#include "rtl_model/model/cycle_model.h"
#include "rtl_model/model/functional_model.h"
#include "rtl_model/model/sampled_model.h"

namespace ts::rtl {

namespace {
struct ModelEntry {
  const char* name;
  const char* help;
  std::unique_ptr<Model> (*make)(const RunOptions&);
};
// The registry: a new model adds one line here.
const ModelEntry kModels[] = {
    {"cycle", "cycle-level model of every unit, cache and queue, with the functional check",
     [](const RunOptions& o) -> std::unique_ptr<Model> { return std::make_unique<CycleModel>(o); }},
    {"functional", "event counts with fixed latencies and functional caches, no contention (fast, approximate timing)",
     [](const RunOptions& o) -> std::unique_ptr<Model> { return std::make_unique<FunctionalModel>(o); }},
    {"sampled", "the cycle model on a stratified random sample of ray units, each after a warm-up, with a 95% "
                "interval that holds the warm-up's measured bias (units on --threads threads)",
     [](const RunOptions& o) -> std::unique_ptr<Model> { return std::make_unique<SampledModel>(o, SampleOptions{}); }},
};
}  // namespace

std::vector<std::string> model_names() {
  std::vector<std::string> v;
  for (const ModelEntry& m : kModels) v.push_back(m.name);
  return v;
}

std::string models_help() {
  std::string s;
  for (const ModelEntry& m : kModels) s += fmt::format("{}{}: {}", s.empty() ? "" : "; ", m.name, m.help);
  return s;
}

std::unique_ptr<Model> make_model(const std::string& name, const RunOptions& options) {
  for (const ModelEntry& m : kModels)
    if (name == m.name) return m.make(options);
  throw UserError(fmt::format("unknown model '{}': use {}", name, fmt::join(model_names(), ", ")));
}

}  // namespace ts::rtl
