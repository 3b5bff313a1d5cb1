#pragma once
// Presets: named configurations shipped with trailsim (rtl_model/presets/
// NAME.json), each with the source of every value it sets. They are compiled
// into the program (CMake embeds the files), so `replay --preset NAME` works
// from any build folder and wherever the binary is installed. A preset file:
//   {"name": NAME, "description": "...", "config": {KEY: VALUE, ...},
//    "sources": {KEY: "where the value comes from", ...},
//    "unsourced": ["what stays at the model's defaults, and why", ...],
//    "notes": ["...", ...]}
// Every key of "config" has a source, and every source a key (checked).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtl_model/config/config.h"

namespace ts::rtl {

struct Preset {
  std::string name, description;
  nlohmann::json doc;  ///< the whole file
};

/// The shipped presets, by name (parsed and checked once; a shipped preset
/// that is not well formed is a bug: TS_PANIC).
const std::vector<Preset>& presets();

/// A shipped preset by name, or a preset file (a path ending in .json, in the
/// same format). UserError naming the known presets for an unknown name.
Preset find_preset(const std::string& name_or_file);

/// Checks a preset document: name, description, config and sources present,
/// each config key a parameter with a source, each source a config key.
/// Returns the problems (empty: well formed).
std::vector<std::string> preset_problems(const nlohmann::json& doc);

/// Sets the preset's values on `c` (UserError for a value out of range).
void apply_preset(Config& c, const Preset& p);

}  // namespace ts::rtl
