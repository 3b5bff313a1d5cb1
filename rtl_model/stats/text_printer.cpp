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
  if (!result.contains("stat_units")) return;
  for (const auto& [name, meta] : result["stat_units"].items()) {
    const nlohmann::json* v = lookup(result, name);
    if (!v) continue;
    out << fmt::format("{:<48} {:>14} {:<12} # {}\n", name, value_text(*v), meta.value("unit", std::string()),
                       meta.value("help", std::string()));
  }
  // A model's word on how to read its numbers (the sampled model's).
  if (result.contains("note") && result["note"].is_string())
    out << fmt::format("{:<48} {}\n", "note", result["note"].get<std::string>());
}

}  // namespace ts::rtl
