#pragma once
// Statistics by name, each with its unit and a line of help (gem5 ADD_STAT
// style). Units count into their own plain members while they run; the model
// gathers them here once, at the end, and the printers (json_printer.h,
// text_printer.h) turn the set into output. Names are dotted paths
// ("units.box_test.busy_cycles"); the JSON printer nests them.
#include <cstdint>
#include <string>
#include <vector>

namespace ts::rtl {

struct Stat {
  std::string name;
  std::string unit;  ///< "cycles", "bytes", "rays", "1" (a pure number), ...
  std::string help;
  bool integer = true;
  uint64_t u = 0;
  double d = 0;
};

class StatSet {
 public:
  /// Adds a counter. A name may be added once (a second add is a bug).
  void add(const std::string& name, uint64_t value, const std::string& unit, const std::string& help);
  /// Adds a derived value (a rate, a mean).
  void add_real(const std::string& name, double value, const std::string& unit, const std::string& help);
  const std::vector<Stat>& all() const { return stats_; }
  /// The stat of that name, or null.
  const Stat* find(const std::string& name) const;

 private:
  std::vector<Stat> stats_;
};

/// a / b, 0 when b is 0 (rates of empty runs).
inline double ratio(double a, double b) { return b != 0 ? a / b : 0.0; }

}  // namespace ts::rtl
