#include "rtl_model/config/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"

namespace ts::rtl {

namespace {

constexpr std::array<ParamSpec, kParamCount> kTable = {{
#define TS_PARAM(id, name, unit, def, min, max, help) {name, unit, def, min, max, help, nullptr},
#define TS_CHOICE(id, name, choices, def, help) {name, "choice", def, 0, 0, help, choices},
#define TS_SOURCED(id, name, unit, def, min, max, help, source) {name, unit, def, min, max, help, nullptr, source},
#define TS_REAL(id, name, unit, def, min, max, help, source) \
  {name, unit, 0, 0, 0, help, nullptr, source, true, def, min, max},
#include "rtl_model/config/params.def"
#undef TS_PARAM
#undef TS_CHOICE
#undef TS_SOURCED
#undef TS_REAL
}};

// Edit distance, for "did you mean" on an unknown key.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest_name(const std::string& name) {
  std::size_t best = SIZE_MAX;
  std::string out;
  for (const ParamSpec& s : kTable) {
    const std::size_t d = edit_distance(name, s.name);
    if (d < best) {
      best = d;
      out = s.name;
    }
  }
  return best <= std::max<std::size_t>(3, name.size() / 4) ? out : std::string();
}

std::string range_text(const ParamSpec& s) {
  if (s.choices) return fmt::format("one of {}", fmt::join(s.choice_list(), ", "));
  if (s.real) return fmt::format("{:g} .. {:g} {}", s.rmin, s.rmax, s.unit);
  return fmt::format("{} .. {} {}", s.min, s.max, s.unit);
}

// Flattens nested objects into dotted names; a name reached twice is refused.
void flatten(const nlohmann::json& j, const std::string& prefix, std::map<std::string, nlohmann::json>& out,
             const std::string& where) {
  for (const auto& [k, v] : j.items()) {
    const std::string name = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object()) {
      // A parameter name given an object is a type error, not a group.
      if (find_param(name) >= 0)
        throw UserError(fmt::format("{}: '{}' must be a value ({}), not an object", where, name,
                                    range_text(kTable[static_cast<std::size_t>(find_param(name))])));
      flatten(v, name, out, where);
    } else {
      if (out.count(name)) throw UserError(fmt::format("{}: '{}' is given twice", where, name));
      out[name] = v;
    }
  }
}

bool is_pow2(uint64_t x) { return x && !(x & (x - 1)); }

}  // namespace

std::vector<std::string> ParamSpec::choice_list() const {
  std::vector<std::string> v;
  if (!choices) return v;
  std::stringstream ss(choices);
  std::string item;
  while (std::getline(ss, item, '|')) v.push_back(item);
  return v;
}

const std::array<ParamSpec, kParamCount>& param_table() { return kTable; }
const ParamSpec& spec(P p) { return kTable[static_cast<std::size_t>(p)]; }

int find_param(const std::string& name) {
  for (std::size_t i = 0; i < kParamCount; ++i)
    if (name == kTable[i].name) return static_cast<int>(i);
  return -1;
}

Config::Config() {
  for (std::size_t i = 0; i < kParamCount; ++i) {
    v_[i] = kTable[i].def;
    r_[i] = kTable[i].rdef;
  }
}

double Config::real(P p) const {
  const std::size_t i = static_cast<std::size_t>(p);
  return kTable[i].real ? r_[i] : static_cast<double>(v_[i]);
}

void Config::set_real(P p, double value) {
  const ParamSpec& s = spec(p);
  TS_ASSERT(s.real, std::string("set_real on a whole-number parameter: ") + s.name);
  if (!(value >= s.rmin && value <= s.rmax))
    throw UserError(fmt::format("'{}' = {:g} is out of range: allowed {}", s.name, value, range_text(s)));
  r_[static_cast<std::size_t>(p)] = value;
}

std::string Config::choice(P p) const {
  const auto list = spec(p).choice_list();
  TS_ASSERT(!list.empty(), std::string("not a choice parameter: ") + spec(p).name);
  return list.at(static_cast<std::size_t>(v_[static_cast<std::size_t>(p)]));
}

void Config::set(P p, int64_t value) {
  const ParamSpec& s = spec(p);
  if (s.real) return set_real(p, static_cast<double>(value));
  const int64_t hi = s.choices ? static_cast<int64_t>(s.choice_list().size()) - 1 : s.max;
  if (value < s.min || value > hi) {
    if (s.choices)
      throw UserError(fmt::format("'{}' choice {} does not exist: allowed {}", s.name, value, range_text(s)));
    throw UserError(fmt::format("'{}' = {} is out of range: allowed {}", s.name, value, range_text(s)));
  }
  v_[static_cast<std::size_t>(p)] = value;
}

void Config::set(const std::string& name, const nlohmann::json& value, const std::string& where) {
  const int idx = find_param(name);
  if (idx < 0) {
    const std::string near = nearest_name(name);
    throw UserError(fmt::format("{}: unknown key '{}'{}; `trailsim config --describe` lists every parameter", where,
                                name, near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near)));
  }
  const ParamSpec& s = kTable[static_cast<std::size_t>(idx)];
  const P p = static_cast<P>(idx);
  if (s.choices) {
    if (!value.is_string())
      throw UserError(fmt::format("{}: '{}' must be a string, {}; got {}", where, name, range_text(s), value.dump()));
    const auto list = s.choice_list();
    const auto it = std::find(list.begin(), list.end(), value.get<std::string>());
    if (it == list.end())
      throw UserError(fmt::format("{}: '{}' = {} is not allowed: {}", where, name, value.dump(), range_text(s)));
    v_[static_cast<std::size_t>(idx)] = it - list.begin();
    return;
  }
  if (s.real) {
    if (!value.is_number())
      throw UserError(fmt::format("{}: '{}' must be a number ({}); got {}", where, name, range_text(s), value.dump()));
    try {
      set_real(p, value.get<double>());
    } catch (const UserError& e) {
      throw UserError(fmt::format("{}: {}", where, e.what()));
    }
    return;
  }
  int64_t v = 0;
  if (value.is_boolean() && s.min == 0 && s.max == 1) {
    v = value.get<bool>() ? 1 : 0;
  } else if (value.is_number_unsigned()) {
    const uint64_t u = value.get<uint64_t>();
    if (u > static_cast<uint64_t>(INT64_MAX))
      throw UserError(fmt::format("{}: '{}' = {} is out of range: allowed {}", where, name, value.dump(), range_text(s)));
    v = static_cast<int64_t>(u);
  } else if (value.is_number_integer()) {
    v = value.get<int64_t>();
  } else if (value.is_number_float()) {
    const double d = value.get<double>();
    if (d != static_cast<double>(static_cast<int64_t>(d)))
      throw UserError(fmt::format("{}: '{}' = {} must be a whole number ({})", where, name, value.dump(), range_text(s)));
    v = static_cast<int64_t>(d);
  } else {
    throw UserError(fmt::format("{}: '{}' must be a number ({}); got {}", where, name, range_text(s), value.dump()));
  }
  try {
    set(p, v);
  } catch (const UserError& e) {
    throw UserError(fmt::format("{}: {}", where, e.what()));
  }
}

void Config::validate(const std::string& where) const {
  struct CacheKeys {
    const char* name;
    P size, ways, line;
  };
  const CacheKeys caches[] = {
      {"nodes", P::cache_nodes_size_kib, P::cache_nodes_ways, P::cache_nodes_line_bytes},
      {"triangles", P::cache_triangles_size_kib, P::cache_triangles_ways, P::cache_triangles_line_bytes},
      {"hash", P::cache_hash_size_kib, P::cache_hash_ways, P::cache_hash_line_bytes},
      {"stack", P::cache_stack_size_kib, P::cache_stack_ways, P::cache_stack_line_bytes},
  };
  for (const CacheKeys& c : caches) {
    const uint64_t line = get(c.line), ways = get(c.ways), bytes = get(c.size) * 1024;
    if (!is_pow2(line))
      throw UserError(fmt::format("{}: 'cache.{}.line_bytes' = {} must be a power of two", where, c.name, line));
    if (bytes == 0) continue;
    if (bytes % (ways * line) != 0)
      throw UserError(fmt::format(
          "{}: cache.{}: {} KiB is not a whole number of sets of {} ways x {} bytes; change 'cache.{}.size_kib', "
          "'cache.{}.ways' or 'cache.{}.line_bytes'",
          where, c.name, get(c.size), ways, line, c.name, c.name, c.name));
  }
}

void Config::apply_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw UserError(fmt::format("{}: the configuration must be a JSON object", where));
  std::map<std::string, nlohmann::json> flat;
  flatten(j, "", flat, where);
  for (const auto& [name, value] : flat) set(name, value, where);
}

Config Config::from_json(const nlohmann::json& j, const std::string& where) {
  Config c;
  c.apply_json(j, where);
  c.validate(where);
  return c;
}

Config Config::from_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UserError(fmt::format("{}: cannot read the configuration file", path));
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  return from_json(j, path);
}

nlohmann::json Config::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < kParamCount; ++i) {
    const ParamSpec& s = kTable[i];
    nlohmann::json* at = &j;
    std::string name = s.name;
    std::size_t dot;
    while ((dot = name.find('.')) != std::string::npos) {
      at = &(*at)[name.substr(0, dot)];
      name = name.substr(dot + 1);
    }
    if (s.choices)
      (*at)[name] = s.choice_list().at(static_cast<std::size_t>(v_[i]));
    else if (s.real)
      (*at)[name] = r_[i];
    else
      (*at)[name] = v_[i];
  }
  return j;
}

nlohmann::json default_config_json() { return Config().to_json(); }

std::string describe_params() {
  std::string out = fmt::format("{:<30} {:>10}  {:<15} {:<28} {}\n", "parameter", "default", "unit", "allowed", "meaning");
  for (const ParamSpec& s : kTable) {
    const std::string def = s.choices ? s.choice_list().at(static_cast<std::size_t>(s.def))
                            : s.real  ? fmt::format("{:g}", s.rdef)
                                      : std::to_string(s.def);
    const std::string allowed = s.choices ? fmt::format("{}", fmt::join(s.choice_list(), " | "))
                                : s.real  ? fmt::format("{:g} .. {:g}", s.rmin, s.rmax)
                                          : fmt::format("{} .. {}", s.min, s.max);
    out += fmt::format("{:<30} {:>10}  {:<15} {:<28} {}\n", s.name, def, s.unit, allowed, s.help);
    if (s.source) out += fmt::format("{:<30} {:>10}  source: {}\n", "", "", s.source);
  }
  return out;
}

}  // namespace ts::rtl
