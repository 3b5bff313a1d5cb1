#pragma once
// The configuration of the traversal-unit model: one JSON file whose keys are
// the parameters of config/params.def, nested by their dots
// ({"box": {"latency": 8}}; a dotted key "box.latency" is taken too). Every
// parameter has a default; unknown keys, values out of range and impossible
// cache shapes are refused with a UserError naming the key and what is
// allowed (STYLE.md items 6 and 9).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ts::rtl {

/// One id per parameter, in the order of params.def.
enum class P : uint16_t {
#define TS_PARAM(id, ...) id,
#define TS_CHOICE(id, ...) id,
#define TS_SOURCED(id, ...) id,
#define TS_REAL(id, ...) id,
#include "rtl_model/config/params.def"
#undef TS_PARAM
#undef TS_CHOICE
#undef TS_SOURCED
#undef TS_REAL
  kCount
};
inline constexpr std::size_t kParamCount = static_cast<std::size_t>(P::kCount);

struct ParamSpec {
  const char* name;     ///< dotted JSON name
  const char* unit;     ///< unit shown by --describe and the stats
  int64_t def, min, max;
  const char* help;
  const char* choices;  ///< "a|b|c" for a choice parameter (value = index), else null
  const char* source = nullptr;  ///< where the default comes from (TS_SOURCED, TS_REAL), else null
  bool real = false;             ///< a real number (TS_REAL): rdef, rmin, rmax hold it
  double rdef = 0, rmin = 0, rmax = 0;
  /// The choices as a list (empty for a number).
  std::vector<std::string> choice_list() const;
};

/// The table, indexed by P.
const std::array<ParamSpec, kParamCount>& param_table();
const ParamSpec& spec(P p);

/// Values of one configuration; constructed with every default.
class Config {
 public:
  Config();

  /// Reads a JSON object of overrides. `where` names the source in messages
  /// (a file name). Throws UserError for unknown keys, wrong types, values out
  /// of range, keys given twice and impossible cache shapes.
  static Config from_json(const nlohmann::json& j, const std::string& where = "config");
  /// Applies a JSON object of overrides on top of this configuration (a
  /// preset, then a file, then --set), with from_json's checks but without
  /// validate(): call it once everything is applied.
  void apply_json(const nlohmann::json& j, const std::string& where = "config");
  /// Reads a JSON file (UserError when unreadable or not JSON).
  static Config from_file(const std::string& path);

  uint64_t get(P p) const { return static_cast<uint64_t>(v_[static_cast<std::size_t>(p)]); }
  uint64_t operator[](P p) const { return get(p); }
  /// The value of a real parameter (TS_REAL); a whole-number one as a double.
  double real(P p) const;
  /// The choice name of a choice parameter ("memory", "sram").
  std::string choice(P p) const;

  /// Sets one value, checked against the table (UserError out of range).
  void set(P p, int64_t value);
  /// Sets a real parameter, checked against its range.
  void set_real(P p, double value);
  /// Sets a value by name from JSON (numbers, true/false for flags, a choice
  /// name for choices); UserError naming the key when it does not fit.
  void set(const std::string& name, const nlohmann::json& value, const std::string& where = "config");

  /// Checks relations between parameters (cache shapes). from_json calls it;
  /// call it after set() by hand.
  void validate(const std::string& where = "config") const;

  /// The full configuration, nested, every parameter present.
  nlohmann::json to_json() const;

 private:
  std::array<int64_t, kParamCount> v_;
  std::array<double, kParamCount> r_;  ///< real parameters' values (others: unused)
};

/// The default configuration as nested JSON (what `trailsim config --defaults` prints).
nlohmann::json default_config_json();
/// A table of every parameter: name, default, unit, range, help, and the
/// source of those whose default comes from a published figure.
std::string describe_params();
/// The parameter of that dotted name, or -1.
int find_param(const std::string& name);

}  // namespace ts::rtl
