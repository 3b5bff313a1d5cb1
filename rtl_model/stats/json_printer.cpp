#include "rtl_model/stats/json_printer.h"

#include "core/error.h"

namespace ts::rtl {

nlohmann::json stats_to_json(const StatSet& stats) {
  nlohmann::json root = nlohmann::json::object();
  for (const Stat& s : stats.all()) {
    nlohmann::json* at = &root;
    std::size_t from = 0;
    for (;;) {
      const std::size_t dot = s.name.find('.', from);
      const std::string part = s.name.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
      if (dot == std::string::npos) {
        TS_ASSERT(!at->contains(part), "stat name used as a group and a value: " + s.name);
        if (s.integer)
          (*at)[part] = s.u;
        else
          (*at)[part] = s.d;
        break;
      }
      nlohmann::json& next = (*at)[part];
      TS_ASSERT(next.is_null() || next.is_object(), "stat name used as a value and a group: " + s.name);
      if (next.is_null()) next = nlohmann::json::object();
      at = &next;
      from = dot + 1;
    }
  }
  return root;
}

nlohmann::json stat_units_json(const StatSet& stats) {
  nlohmann::json j = nlohmann::json::object();
  for (const Stat& s : stats.all()) j[s.name] = {{"unit", s.unit}, {"help", s.help}};
  return j;
}

}  // namespace ts::rtl
