#include "rtl_model/stats/stat_set.h"

#include "core/error.h"

namespace ts::rtl {

void StatSet::add(const std::string& name, uint64_t value, const std::string& unit, const std::string& help) {
  TS_ASSERT(find(name) == nullptr, "stat added twice: " + name);
  Stat s;
  s.name = name;
  s.unit = unit;
  s.help = help;
  s.integer = true;
  s.u = value;
  s.d = static_cast<double>(value);
  stats_.push_back(std::move(s));
}

void StatSet::add_real(const std::string& name, double value, const std::string& unit, const std::string& help) {
  TS_ASSERT(find(name) == nullptr, "stat added twice: " + name);
  Stat s;
  s.name = name;
  s.unit = unit;
  s.help = help;
  s.integer = false;
  s.d = value;
  stats_.push_back(std::move(s));
}

const Stat* StatSet::find(const std::string& name) const {
  for (const Stat& s : stats_)
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace ts::rtl
