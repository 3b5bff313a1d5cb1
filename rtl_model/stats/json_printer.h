#pragma once
// The JSON printer of a StatSet: values nested by their dotted names, and
// beside them one flat object from each name to its unit and help.
#include <nlohmann/json.hpp>

#include "rtl_model/stats/stat_set.h"

namespace ts::rtl {

/// {"units": {"box_test": {"busy_cycles": 12}}, ...}
nlohmann::json stats_to_json(const StatSet& stats);
/// {"units.box_test.busy_cycles": {"unit": "cycles", "help": "..."}, ...}
nlohmann::json stat_units_json(const StatSet& stats);

}  // namespace ts::rtl
