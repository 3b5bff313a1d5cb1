// The unit model's configuration: one table of parameters, unknown keys and
// out-of-range values refused, register widths sized from the trace or
// refused when too narrow, hash tables refused when they do not fit on chip.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "rtl_model/config/config.h"
#include "rtl_model/unit/trace_info.h"
#include "test_rtl_util.h"

namespace ts::rtl::test {
namespace {

std::string error_of(const nlohmann::json& j) {
  try {
    Config::from_json(j, "my.json");
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

TEST(RtlConfig, DefaultsRoundTripAndCoverEveryParameter) {
  const nlohmann::json d = default_config_json();
  const Config c = Config::from_json(d, "defaults");
  EXPECT_EQ(c.to_json(), d);
  for (const ParamSpec& s : param_table()) {
    SCOPED_TRACE(s.name);
    EXPECT_GE(find_param(s.name), 0);
    EXPECT_NE(std::string(s.help), "");
    EXPECT_NE(std::string(s.unit), "");
    if (!s.choices) {
      EXPECT_LE(s.min, s.def);
      EXPECT_LE(s.def, s.max);
    }
  }
  EXPECT_EQ(c[P::unit_ray_slots], 32u);
  EXPECT_EQ(c.choice(P::hash_placement), "memory");
  EXPECT_NE(describe_params().find("memory.latency"), std::string::npos);
  EXPECT_NE(describe_params().find("bytes/cycle"), std::string::npos);
}

TEST(RtlConfig, NestedAndDottedKeysBothWork) {
  const Config a = Config::from_json({{"box", {{"latency", 12}}}});
  const Config b = Config::from_json({{"box.latency", 12}});
  EXPECT_EQ(a[P::box_latency], 12u);
  EXPECT_EQ(a.to_json(), b.to_json());
  EXPECT_EQ(Config::from_json({{"sim", {{"fast_forward", false}}}})[P::sim_fast_forward], 0u);
  EXPECT_EQ(Config::from_json({{"hash", {{"placement", "sram"}}}}).choice(P::hash_placement), "sram");
}

TEST(RtlConfig, UnknownKeysAreRefusedByName) {
  const std::string e = error_of({{"box", {{"latncy", 3}}}});
  EXPECT_NE(e.find("my.json"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'box.latncy'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'box.latency'"), std::string::npos) << e;
  EXPECT_NE(error_of({{"warp", 1}}).find("unknown key 'warp'"), std::string::npos);
  EXPECT_NE(error_of({{"box.latency", 3}, {"box", {{"latency", 4}}}}).find("given twice"), std::string::npos);
  EXPECT_NE(error_of({{"box", {{"latency", {{"x", 1}}}}}}).find("must be a value"), std::string::npos);
}

TEST(RtlConfig, OutOfRangeValuesNameTheAllowedRange) {
  std::string e = error_of({{"box", {{"latency", 0}}}});
  EXPECT_NE(e.find("'box.latency' = 0 is out of range: allowed 1 .. 1000000 cycles"), std::string::npos) << e;
  e = error_of({{"unit", {{"ray_slots", 5000}}}});
  EXPECT_NE(e.find("'unit.ray_slots' = 5000 is out of range: allowed 1 .. 4096 rays"), std::string::npos) << e;
  e = error_of({{"memory", {{"latency", -3}}}});
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  e = error_of({{"memory", {{"latency", 2.5}}}});
  EXPECT_NE(e.find("whole number"), std::string::npos) << e;
  e = error_of({{"memory", {{"latency", "fast"}}}});
  EXPECT_NE(e.find("must be a number"), std::string::npos) << e;
  e = error_of({{"hash", {{"placement", "l2"}}}});
  EXPECT_NE(e.find("one of memory, sram"), std::string::npos) << e;
  e = error_of({{"cache", {{"nodes", {{"line_bytes", 48}}}}}});
  EXPECT_NE(e.find("power of two"), std::string::npos) << e;
  e = error_of({{"cache", {{"nodes", {{"size_kib", 3}, {"ways", 4}, {"line_bytes", 1024}}}}}});
  EXPECT_NE(e.find("whole number of sets"), std::string::npos) << e;
  EXPECT_EQ(error_of(nlohmann::json::array()), "my.json: the configuration must be a JSON object");
}

TraceInfo info(uint32_t depth, Method m) {
  TraceInfo t;
  t.method = m;
  t.depth = depth;
  t.inner_nodes = 1000;
  t.leaves = 1001;
  t.triangles = 4000;
  t.d_size = 300;
  t.t_size = 2001;
  return t;
}

std::string sizing_error(const TraceInfo& t, const nlohmann::json& j) {
  try {
    size_registers(t, Config::from_json(j));
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

TEST(RtlConfig, RegistersAreSizedFromTheTraceAndExplained) {
  const RegisterWidths w = size_registers(info(23, Method::Hash), Config());
  EXPECT_EQ(w.trail, 23u);
  EXPECT_EQ(w.key, 24u);
  EXPECT_EQ(w.address, 11u);  // 1001 leaves: 10 index bits and a leaf flag
  EXPECT_NE(w.trail_why.find("tree depth 23"), std::string::npos);
  const RegisterWidths f = size_registers(info(23, Method::Hash), Config::from_json({{"registers", {{"trail_bits", 64}, {"key_bits", 64}}}}));
  EXPECT_EQ(f.trail, 64u);
  EXPECT_EQ(f.key, 64u);
  EXPECT_NE(f.trail_why.find("configured"), std::string::npos);
  // The stack method has no trail or key.
  const RegisterWidths s = size_registers(info(23, Method::Stack), Config());
  EXPECT_EQ(s.trail, 0u);
  EXPECT_EQ(s.key, 0u);
}

TEST(RtlConfig, RegistersNarrowerThanTheTreeAreRefused) {
  EXPECT_EQ(sizing_error(info(70, Method::Hash), {{"registers", {{"trail_bits", 64}}}}),
            "tree depth 70 needs a 70-bit trail; the configured unit has 64 (registers.trail_bits)");
  EXPECT_EQ(sizing_error(info(70, Method::Hash), nlohmann::json::object()),
            "tree depth 70 needs a 70-bit trail; the model's registers hold at most 64");
  EXPECT_EQ(sizing_error(info(40, Method::Restart), {{"registers", {{"key_bits", 40}}}}),
            "tree depth 40 needs a 41-bit key; the configured unit has 40 (registers.key_bits)");
  EXPECT_NE(sizing_error(info(10, Method::Parent), {{"registers", {{"address_bits", 8}}}}).find("need 11-bit node references"),
            std::string::npos);
  EXPECT_EQ(sizing_error(info(64, Method::Parent), nlohmann::json::object()), "");  // parent keeps no key
}

TEST(RtlConfig, HashTablesThatDoNotFitOnChipAreRefusedWithTheirSizes) {
  TraceInfo t = info(20, Method::Hash);
  t.d_size = 100000;
  t.t_size = 400000;
  t.d_entry_bits = 20;
  t.t_entry_bits = 19;
  const Config c = Config::from_json({{"hash", {{"placement", "sram"}, {"sram_kib", 256}}}});
  try {
    check_hash_sram(t, c);
    FAIL() << "not refused";
  } catch (const UserError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("|D| = 100000 entries x 20 bits"), std::string::npos) << m;
    EXPECT_NE(m.find("|T| = 400000 entries x 19 bits"), std::string::npos) << m;
    EXPECT_NE(m.find("1171.9 KiB"), std::string::npos) << m;
    EXPECT_NE(m.find("hash.sram_kib is 256"), std::string::npos) << m;
  }
  EXPECT_EQ(check_hash_sram(t, Config::from_json({{"hash", {{"placement", "sram"}, {"sram_kib", 2048}}}})), 1200000u);
  EXPECT_NO_THROW(check_hash_sram(t, Config()));  // in memory: no limit
}

TEST(RtlConfig, TheModelRefusesATraceItsRegistersCannotHold) {
  uint32_t x = 0;
  const Toy t = build(complete(3, false, &x));
  auto w = record(t, Method::Hash, 0, {x_ray()});
  try {
    run_cycle(*w, cfg({{"registers", {{"trail_bits", 2}}}}));
    FAIL() << "not refused";
  } catch (const UserError& e) {
    EXPECT_STREQ(e.what(), "tree depth 3 needs a 3-bit trail; the configured unit has 2 (registers.trail_bits)");
  }
  const nlohmann::json r = run_cycle(*w, cfg({}));
  EXPECT_EQ(r["registers"]["trail"]["bits"].get<uint32_t>(), 3u);
  EXPECT_EQ(r["registers"]["key"]["bits"].get<uint32_t>(), 4u);
  EXPECT_EQ(r["state_bits_per_ray"]["trail"].get<uint32_t>(), 3u);
  EXPECT_EQ(r["state_bits_per_ray"]["key"].get<uint32_t>(), 4u);
  EXPECT_EQ(r["config"], cfg({}).to_json());
}

TEST(RtlConfig, OnlyExistingModelsAreOffered) {
  const std::vector<std::string> names = model_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "cycle"), names.end());
  for (const std::string& n : names) EXPECT_EQ(make_model(n)->name(), n);  // every name offered can be made
  EXPECT_THROW(make_model("no-such-model"), UserError);
  EXPECT_STREQ(make_model("cycle")->name(), "cycle");
}

}  // namespace
}  // namespace ts::rtl::test
