#include "rtl_model/stats/text_printer.h"

#include <fmt/format.h>

#include <string>

#include "golden/stats.h"

namespace ts::rtl {

namespace {

// Walks a JSON path "a.b.c" to its value; null when absent.
const nlohmann::json* lookup(const nlohmann::json& root, const std::string& dotted) {
  const nlohmann::json* at = &root;
  std::size_t from = 0;
  for (;;) {
    const std::size_t dot = dotted.find('.', from);
    const std::string part = dotted.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
    if (!at->is_object() || !at->contains(part)) return nullptr;
    at = &(*at)[part];
    if (dot == std::string::npos) return at;
    from = dot + 1;
  }
}

std::string value_text(const nlohmann::json& v) {
  if (v.is_number_unsigned() || v.is_number_integer()) return v.dump();
  if (v.is_number_float()) return fmt::format("{:.6g}", v.get<double>());
  return v.dump();
}

}  // namespace

void print_text(const nlohmann::json& result, std::ostream& out) {
  if (result.contains("model")) out << fmt::format("{:<48} {}\n", "model", result["model"].get<std::string>());
  if (result.contains("trace") && result["trace"].is_object()) {
    const auto& t = result["trace"];
    auto field = [&t](const char* k) -> std::string {
      if (!t.contains(k)) return "?";
      return t[k].is_string() ? t[k].get<std::string>() : t[k].dump();
    };
    const std::string blocks =
        t.contains("blocks") && t["blocks"].is_number_unsigned() ? blocks_name(t["blocks"].get<uint32_t>()) : field("blocks");
    out << fmt::format("{:<48} {} ({} {} rays), method {} [{}], tree depth {}\n", "trace", field("file"), field("ray_count"),
                       field("ray_type"), field("method"), blocks, field("depth"));
  }
  if (result.contains("registers")) {
    for (const auto& [k, v] : result["registers"].items())
      out << fmt::format("{:<48} {:>14} {:<12} # {}\n", "registers." + k, value_text(v["bits"]), "bits",
                         v.value("why", std::string()));
  }
  if (result.contains("slots") && result["slots"].is_object())
    out << fmt::format("{:<48} {:>14} {:<12} # {}\n", "slots", value_text(result["slots"]["count"]), "rays",
                       result["slots"].value("why", std::string()));
  if (result.contains("throughput") && result["throughput"].is_object())
    out << fmt::format("{:<48} {:>14} {:<12} # {}\n", "throughput.rays_per_second",
                       value_text(result["throughput"]["rays_per_second"]), "rays/s",
                       result["throughput"].value("why", std::string()));
  if (result.contains("storage") && result["storage"].is_object()) {
    const auto& s = result["storage"];
    out << fmt::format("storage (on chip), {} bits = {:.2f} KiB\n", value_text(s["total_bits"]),
                       s["total_kib"].get<double>());
    out << fmt::format("  {:<26} {:>12} {:>10} {:>14} {:>12}  {}\n", "structure", "bits", "entries", "bits/entry",
                       "area mm^2", "what");
    for (const auto& [name, e] : s["structures"].items()) {
      std::string mm2 = "-";
      if (result.contains("area") && result["area"].contains("by_structure") &&
          result["area"]["by_structure"].contains(name))
        mm2 = fmt::format("{:.5f}", result["area"]["by_structure"][name]["mm2"].get<double>());
      out << fmt::format("  {:<26} {:>12} {:>10} {:>14} {:>12}  {}\n", name, value_text(e["bits"]),
                         value_text(e["entries"]), value_text(e["bits_per_entry"]), mm2, e.value("what", std::string()));
    }
  }
  if (result.contains("area") && result["area"].is_object()) {
    const auto& a = result["area"];
    out << fmt::format("{:<48} {:>14} {:<12} # at {} nm; logic: {}\n", "area.total_mm2", value_text(a["total_mm2"]),
                       "mm^2", value_text(a["node_nm"]),
                       a["logic"].is_string() ? a["logic"].get<std::string>() : value_text(a["logic_mm2"]) + " mm^2");
  }
  if (result.contains("energy") && result["energy"].is_object()) {
    const auto& e = result["energy"];
    if (e["per_ray_pj"].is_null()) {
      out << fmt::format("{:<48} {:>14} {:<12} # {}\n", "energy.per_ray_pj", "-", "pJ/ray", e.value("note", std::string()));
    } else {
      out << fmt::format("{:<48} {:>14} {:<12} # SRAM {:.1f} + DRAM {:.1f}; {}\n", "energy.per_ray_pj",
                         value_text(e["per_ray_pj"]), "pJ/ray", e["sram_per_ray_pj"].get<double>(),
                         e["dram_per_ray_pj"].get<double>(), e.value("model", std::string()));
      for (const auto& [name, x] : e["by_structure"].items())
        out << fmt::format("  {:<26} {:>12} reads {:>12} writes {:>14.1f} pJ\n", name, value_text(x["reads"]),
                           value_text(x["writes"]), x["pj"].get<double>());
    }
  }
  if (!result.contains("stat_units")) return;
  for (const auto& [name, meta] : result["stat_units"].items()) {
    const nlohmann::json* v = lookup(result, name);
    if (!v) continue;
    out << fmt::format("{:<48} {:>14} {:<12} # {}\n", name, value_text(*v), meta.value("unit", std::string()),
                       meta.value("help", std::string()));
  }
}

}  // namespace ts::rtl
