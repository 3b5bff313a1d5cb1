#include "rtl_model/cost/cost.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "golden/stats.h"

namespace ts::rtl {

namespace {

constexpr const char* kNote =
    "consistent estimates for comparing designs with one another, not sign-off figures: SRAM arrays from CACTI and "
    "Horowitz's figures at the stated node (cost.* in trailsim config --describe), dynamic energy only";

struct Point {
  double bits, value;
};

// Log-log interpolation through the points (increasing bits); outside them
// the end value (clamp) or the end segment's slope (extrapolate).
double loglog(const Point* p, std::size_t n, double bits, bool extrapolate) {
  bits = std::max(bits, 1.0);
  std::size_t i = 0;
  if (bits <= p[0].bits) {
    if (!extrapolate) return p[0].value;
    i = 0;
  } else if (bits >= p[n - 1].bits) {
    if (!extrapolate) return p[n - 1].value;
    i = n - 2;
  } else {
    while (bits > p[i + 1].bits) ++i;
  }
  const double x0 = std::log(p[i].bits), x1 = std::log(p[i + 1].bits);
  const double y0 = std::log(p[i].value), y1 = std::log(p[i + 1].value);
  return std::exp(y0 + (y1 - y0) * (std::log(bits) - x0) / (x1 - x0));
}

constexpr double kB = 8.0;  // bits per byte

const nlohmann::json& need(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* at = &j;
  std::string where;
  for (const char* k : path) {
    where += where.empty() ? k : std::string(".") + k;
    if (!at->is_object() || !at->contains(k))
      throw UserError(fmt::format("energy: the replay's result has no '{}'", where));
    at = &(*at)[k];
  }
  return *at;
}
uint64_t u(const nlohmann::json& j, std::initializer_list<const char*> path) { return need(j, path).get<uint64_t>(); }

uint64_t words_of_bits(uint64_t bits) { return (bits + 63) / 64; }

}  // namespace

double sram_um2_per_bit(uint64_t bits, const Config& c) {
  const Point pts[] = {{256 * kB, c.real(P::cost_cacti_um2_per_bit_256b)},
                       {2048 * kB, c.real(P::cost_cacti_um2_per_bit_2k)},
                       {16384 * kB, c.real(P::cost_cacti_um2_per_bit_16k)},
                       {131072 * kB, c.real(P::cost_cacti_um2_per_bit_128k)},
                       {1048576 * kB, c.real(P::cost_cacti_um2_per_bit_1m)}};
  return loglog(pts, 5, double(bits), false);
}

double sram_pj_per_64b(uint64_t bits, bool write, const Config& c) {
  if (c.choice(P::cost_sram_energy) == "horowitz") {
    const Point pts[] = {{8192 * kB, c.real(P::cost_horowitz_pj_8k)},
                         {32768 * kB, c.real(P::cost_horowitz_pj_32k)},
                         {1048576 * kB, c.real(P::cost_horowitz_pj_1m)}};
    return loglog(pts, 3, double(bits), true);
  }
  const Point rd[] = {{256 * kB, c.real(P::cost_cacti_read_pj_256b)},
                      {2048 * kB, c.real(P::cost_cacti_read_pj_2k)},
                      {16384 * kB, c.real(P::cost_cacti_read_pj_16k)},
                      {131072 * kB, c.real(P::cost_cacti_read_pj_128k)},
                      {1048576 * kB, c.real(P::cost_cacti_read_pj_1m)}};
  const Point wr[] = {{256 * kB, c.real(P::cost_cacti_write_pj_256b)},
                      {2048 * kB, c.real(P::cost_cacti_write_pj_2k)},
                      {16384 * kB, c.real(P::cost_cacti_write_pj_16k)},
                      {131072 * kB, c.real(P::cost_cacti_write_pj_128k)},
                      {1048576 * kB, c.real(P::cost_cacti_write_pj_1m)}};
  return loglog(write ? wr : rd, 5, double(bits), true);
}

CostActivity activity_from_stats(const nlohmann::json& r, const TraceInfo& t, const Storage& st, const Config& c) {
  CostActivity a;
  const bool cycle = r.value("model", std::string()) == "cycle";
  a.rays = u(r, {"rays"});
  const uint64_t node_fetches = u(r, {"traversal", "node_fetches"}), leaves = u(r, {"traversal", "leaves"});
  const uint64_t tri_tests = cycle ? u(r, {"traversal", "tri_tests"}) : u(r, {"traversal", "triangle_tests"});
  uint64_t backtracks = 0;
  for (const char* d : {"0", "1", "2", "3+"}) backtracks += u(r, {"backtracks", d});

  // The slot table: one read and one write of the ray's entry per operation
  // (node, leaf, triangle, backtrack), one write when the ray is loaded and
  // one read when it retires.
  if (const StorageItem* s = st.find("slot_table")) {
    const uint64_t ops = node_fetches + leaves + tri_tests + backtracks;
    Access& x = a.by_structure["slot_table"];
    x.reads = x.writes = ops + a.rays;
    x.read_words = x.write_words = x.reads * words_of_bits(s->bits_per_entry);
  }
  if (const StorageItem* s = st.find("stack_onchip")) {
    const uint64_t pushes = u(r, {"traversal", "stack", "pushes"}), pops = u(r, {"traversal", "stack", "pops"});
    const uint64_t sw = u(r, {"traversal", "stack", "spill_writes"}), sr = u(r, {"traversal", "stack", "spill_reads"});
    Access& x = a.by_structure["stack_onchip"];
    x.writes = pushes - std::min(pushes, sw);
    x.reads = pops - std::min(pops, sr);
    x.read_words = x.reads * words_of_bits(s->bits_per_entry);
    x.write_words = x.writes * words_of_bits(s->bits_per_entry);
  }
  if (t.method == Method::Hash && st.find("hash_sram.d")) {
    const uint64_t lookups = u(r, {"lookups", "hash"});
    for (const char* n : {"hash_sram.d", "hash_sram.t"}) {
      Access& x = a.by_structure[n];
      x.reads = lookups;
      x.read_words = lookups * words_of_bits(st.find(n)->bits_per_entry);
    }
  }

  // Caches: each request reads its bytes from the data array (writes, for
  // stack spills) and one set of tags; each line filled from memory is one
  // write of the line and of its tag. The tables a cache serves follow
  // cache.*.share.
  auto cache_of_table = [&c](const std::string& table) -> std::string {
    if (table == "triangles") return c.choice(P::cache_triangles_share) == "nodes" ? "nodes" : "triangles";
    if (table == "hash" || table == "hash_d" || table == "hash_t")
      return c.choice(P::cache_hash_share) == "nodes" ? "nodes" : "hash";
    if (table == "stack") return c.choice(P::cache_stack_share) == "nodes" ? "nodes" : "stack";
    return "nodes";  // nodes, leaves, parent links
  };
  const std::vector<std::string> tables =
      cycle ? std::vector<std::string>{"nodes", "leaves", "parents", "triangles", "hash_d", "hash_t", "stack"}
            : std::vector<std::string>{"nodes", "leaves", "triangles", "hash", "stack"};
  const bool sram = c.choice(P::hash_placement) == "sram";
  for (const std::string& table : tables) {
    if (sram && (table == "hash" || table == "hash_d" || table == "hash_t")) continue;
    const std::string cache = cache_of_table(table);
    const StorageItem* data = st.find("cache." + cache + ".data");
    const StorageItem* tags = st.find("cache." + cache + ".tags");
    const nlohmann::json& m = need(r, {"memory", table.c_str()});
    const uint64_t requests = m.at("requests").get<uint64_t>(), bytes = m.at("bytes").get<uint64_t>();
    const uint64_t misses = m.at("misses").get<uint64_t>();
    if (!data || requests == 0) continue;  // no cache: every access goes to memory (counted below)
    Access& d = a.by_structure[data->name];
    const bool writes = table == "stack";  // spills are written and read back; the model counts both as requests
    const uint64_t words = std::max(requests, (bytes + 7) / 8);
    if (writes) {
      const uint64_t spill_w = u(r, {"traversal", "stack", "spill_writes"});
      const uint64_t wr = std::min(requests, spill_w);
      d.writes += wr;
      d.reads += requests - wr;
      d.write_words += words * wr / requests;
      d.read_words += words - words * wr / requests;
    } else {
      d.reads += requests;
      d.read_words += words;
    }
    d.writes += misses;
    d.write_words += misses * (data->bits_per_entry / 64);
    Access& g = a.by_structure[tags->name];
    const uint64_t ways = std::max<uint64_t>(1, cache == "nodes"       ? c[P::cache_nodes_ways]
                                                : cache == "triangles" ? c[P::cache_triangles_ways]
                                                : cache == "hash"      ? c[P::cache_hash_ways]
                                                                       : c[P::cache_stack_ways]);
    g.reads += requests;
    g.read_words += requests * words_of_bits(ways * tags->bits_per_entry);
    g.writes += misses;
    g.write_words += misses * words_of_bits(tags->bits_per_entry);
  }
  if (cycle) {
    a.dram_bytes = u(r, {"memory", "total", "memory_bytes"});
  } else {
    for (const std::string& table : tables) a.dram_bytes += u(r, {"memory", table.c_str(), "memory_bytes"});
  }
  a.how = cycle ? "the cycle model's counts: operations, stack pushes and pops, cache requests and line fills per "
                  "table, bytes moved on the memory channel"
                : "the functional model's counts: operations, stack pushes and pops, cache requests and misses, "
                  "line fills (the functional model writes no stack spills to memory)";
  return a;
}

nlohmann::json synth_logic(const std::string& dir, const TraceInfo& t, uint32_t trail_bits, const Config& c) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw UserError(fmt::format("--synth {}: no such folder", dir));
  // Every report in the folder, by block and width.
  std::map<std::string, std::map<uint32_t, nlohmann::json>> by_block;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    nlohmann::json j;
    try {
      in >> j;
    } catch (const nlohmann::json::exception& x) {
      throw UserError(fmt::format("{}: not valid JSON: {}", e.path().string(), x.what()));
    }
    if (!j.is_object() || !j.contains("block") || !j.contains("width") || !j.contains("gate_equivalents"))
      throw UserError(fmt::format("{}: not a synthesis report (keys block, width, gate_equivalents expected)",
                                  e.path().string()));
    j["file"] = e.path().string();
    by_block[j["block"].get<std::string>()][j["width"].get<uint32_t>()] = j;
  }
  if (by_block.empty()) throw UserError(fmt::format("--synth {}: no synthesis report (*.json) in the folder", dir));
  nlohmann::json blocks = nlohmann::json::object();
  double ge = 0;
  for (const auto& [block, widths] : by_block) {
    if (block.find("hash") != std::string::npos && t.method != Method::Hash) continue;
    const auto it = widths.lower_bound(trail_bits);
    if (it == widths.end())
      throw UserError(fmt::format("--synth {}: block {} is synthesized at widths up to {} bits; the unit needs {}", dir,
                                  block, widths.rbegin()->first, trail_bits));
    const double g = it->second["gate_equivalents"].get<double>();
    ge += g;
    blocks[block] = {{"width", it->first},
                     {"gate_equivalents", g},
                     {"mm2", g * c.real(P::cost_ge_um2) / 1e6},
                     {"file", it->second["file"]},
                     {"why", it->first == trail_bits
                                 ? fmt::format("synthesized at the unit's trail width, {} bits", trail_bits)
                                 : fmt::format("the narrowest report wider than the unit's trail ({} bits)", trail_bits)}};
    for (const char* k : {"cells", "transistors", "logic_depth"})
      if (it->second.contains(k)) blocks[block][k] = it->second[k];
  }
  return {{"folder", dir},
          {"gate_equivalents", ge},
          {"mm2", ge * c.real(P::cost_ge_um2) / 1e6},
          {"ge_um2", c.real(P::cost_ge_um2)},
          {"blocks", blocks}};
}

nlohmann::json area_json(const Storage& st, const Config& c, const nlohmann::json& logic) {
  nlohmann::json by = nlohmann::json::object();
  double storage = 0;
  for (const StorageItem& i : st.items) {
    const double per_bit = sram_um2_per_bit(i.bits(), c);
    const double mm2 = double(i.bits()) * per_bit / 1e6;
    storage += mm2;
    by[i.name] = {{"mm2", mm2}, {"um2_per_bit", per_bit}};
  }
  nlohmann::json j = {{"node_nm", c[P::cost_node_nm]}, {"storage_mm2", storage}, {"by_structure", by},
                      {"note", kNote}};
  if (logic.is_null()) {
    j["logic_mm2"] = nullptr;
    j["logic"] = "not counted: no synthesis reports given (replay --synth DIR, from scripts/synth.sh)";
    j["total_mm2"] = storage;
  } else {
    j["logic_mm2"] = logic["mm2"];
    j["logic"] = logic;
    j["total_mm2"] = storage + logic["mm2"].get<double>();
  }
  j["what"] =
      "storage: each structure an SRAM array, bits x CACTI's area per bit at its size; logic: synthesized blocks only "
      "(the box and triangle tests, the same for every method, are not counted)";
  return j;
}

nlohmann::json energy_json(const Storage& st, const CostActivity& a, const Config& c) {
  nlohmann::json by = nlohmann::json::object();
  double sram = 0;
  for (const auto& [name, x] : a.by_structure) {
    const StorageItem* item = st.find(name);
    TS_ASSERT(item, "energy: an access to a structure the storage does not hold: " + name);
    const double rd = sram_pj_per_64b(item->bits(), false, c), wr = sram_pj_per_64b(item->bits(), true, c);
    const double pj = double(x.read_words) * rd + double(x.write_words) * wr;
    sram += pj;
    by[name] = {{"reads", x.reads},           {"writes", x.writes},          {"read_words_64b", x.read_words},
                {"write_words_64b", x.write_words}, {"pj_per_64b_read", rd}, {"pj_per_64b_write", wr},
                {"pj", pj}};
  }
  const double dram = double(a.dram_bytes) * c.real(P::cost_dram_pj_per_byte);
  const double rays = double(std::max<uint64_t>(1, a.rays));
  return {{"node_nm", c[P::cost_node_nm]},
          {"model", c.choice(P::cost_sram_energy)},
          {"per_ray_pj", (sram + dram) / rays},
          {"sram_per_ray_pj", sram / rays},
          {"dram_per_ray_pj", dram / rays},
          {"total_pj", sram + dram},
          {"by_structure", by},
          {"dram", {{"bytes", a.dram_bytes}, {"pj_per_byte", c.real(P::cost_dram_pj_per_byte)}, {"pj", dram}}},
          {"counted_from", a.how},
          {"note", std::string(kNote) +
                       "; SRAM accesses charged per started 64 bits; no leakage, wires, arithmetic or queues"}};
}

nlohmann::json throughput_json(double rays_per_cycle, const Config& c) {
  const double mhz = double(c[P::unit_clock_mhz]), units = double(c[P::unit_count]);
  return {{"clock_mhz", c[P::unit_clock_mhz]},
          {"units", c[P::unit_count]},
          {"rays_per_second", rays_per_cycle * mhz * 1e6 * units},
          {"why", fmt::format("rays/cycle x {} MHz (unit.clock_mhz) x {} unit(s) (unit.count), each replaying these "
                              "rays with no contention between units",
                              c[P::unit_clock_mhz], c[P::unit_count])}};
}

void add_cost_report(nlohmann::json& j, const TraceInfo& t, const RegisterWidths& w, const Config& c,
                     const SlotChoice& s, bool with_energy) {
  const Storage st = unit_storage(t, w, c);
  j["slots"] = s.to_json();
  j["storage"] = st.to_json();
  j["area"] = area_json(st, c, nullptr);
  if (with_energy)
    j["energy"] = energy_json(st, activity_from_stats(j, t, st, c), c);
  else
    j["energy"] = {{"per_ray_pj", nullptr},
                   {"note", "not measured: the sampled model estimates cycles only; replay with --model cycle or "
                            "functional for the counts energy needs"}};
  j["throughput"] = throughput_json(j.value("rays_per_cycle", 0.0), c);
}

}  // namespace ts::rtl
