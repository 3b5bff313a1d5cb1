#pragma once
// The failure atlas: a fixed set of hard cases, each run for every method and
// building block (and every other subject that applies: the hash builders,
// the input checks), with one outcome per pair: correct; refused, with the
// reason; or wrong. "wrong" is a bug in trailsim, never an accepted answer.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ts {

struct AtlasOutcome {
  std::string kase;     ///< case id, e.g. "depth/65"
  std::string subject;  ///< method config, hash scheme, "door", ...
  std::string outcome;  ///< "correct", "refused" or "wrong"
  std::string detail;   ///< the reason of a refusal, what was wrong, or a note
};

struct AtlasOptions {
  bool shared_scenes = true;  ///< include cases on ../shared/scenes when present
  std::string shared_dir;     ///< where the shared scenes are
  std::function<void(const std::string&)> progress;
};

/// A case added from outside golden/ (the unit models add theirs). It
/// appends its outcomes.
using AtlasCase = std::function<void(std::vector<AtlasOutcome>&)>;
void register_atlas_case(const std::string& name, AtlasCase fn);

std::vector<AtlasOutcome> run_atlas(const AtlasOptions& opt);

nlohmann::json atlas_to_json(const std::vector<AtlasOutcome>& rows);

/// Compares with an expected table (JSON as atlas_to_json writes): returns one
/// line per difference (outcome or refusal reason changed, case missing or
/// new). Details of "correct" rows are notes and are not compared.
std::vector<std::string> atlas_diff(const std::vector<AtlasOutcome>& rows, const nlohmann::json& expected);

}  // namespace ts
