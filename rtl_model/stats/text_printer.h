#pragma once
// The text printer: one line per statistic of a model's result, with its
// unit, sorted by name. It reads the result JSON (the
// values) and its "stat_units" object (units and help), so it prints what
// the JSON printer printed, never a second computation.
#include <nlohmann/json.hpp>
#include <ostream>

namespace ts::rtl {

/// Prints `result` (what Model::run returned) as aligned "name value unit"
/// lines; the config and other non-stat objects are summarised, not dumped.
void print_text(const nlohmann::json& result, std::ostream& out);

}  // namespace ts::rtl
