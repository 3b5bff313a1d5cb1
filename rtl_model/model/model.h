#pragma once
// The models of the traversal unit that `trailsim replay --model NAME` runs.
// Each replays a RaySource taken with the trace header's method on the unit
// described by a Config and returns one JSON object of results. Models are
// made by name from the registry in model.cpp; --model accepts exactly the
// names model_names() returns.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtl_model/config/config.h"
#include "rtl_model/source/ray_source.h"
#include "rtl_model/unit/unit.h"
#include "traces/trace.h"

namespace ts::rtl {

class Model {
 public:
  virtual ~Model() = default;
  virtual const char* name() const = 0;
  /// Replays every ray of `source`. Throws UserError when the trace does not
  /// fit the configuration (registers too narrow, hash tables too big for
  /// the SRAM), when the functional check finds a difference, or when the
  /// watchdog finds a stuck unit.
  virtual nlohmann::json run(RaySource& source, const TraceHeader& header, const Config& config) = 0;
};

/// The models that exist, for --model.
std::vector<std::string> model_names();
/// One line of help per model, "name: what it does".
std::string models_help();
/// Makes a model by name (UserError for a name model_names() does not hold).
std::unique_ptr<Model> make_model(const std::string& name, const RunOptions& options = {});

}  // namespace ts::rtl
