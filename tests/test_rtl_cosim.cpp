// Co-simulation (issue 18): the same rays replayed through the cycle model
// with its C++ backtrack and hash units and with the Verilated RTL units
// (backtrack.impl = rtl) take the same cycles, ray by ray, and give the
// same statistics, for the hash method with the default and with all
// blocks and for the stack baseline, each ray type; and the RTL is refused
// where it cannot stand in. Small images here; test_rtl_cosim_long runs
// conference and dragon at 256x192.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "test_rtl_cosim_util.h"

namespace ts::rtl::test {
namespace {

using ::testing::HasSubstr;

#if TRAILSIM_HAVE_RTL

// Every case and ray type; returns the model's statistics of each run, for
// checks that the configuration did what it is there for.
std::vector<nlohmann::json> expect_cosim(const ts::test::Built& b, uint32_t w, uint32_t h,
                                         const std::string& camera = "", const Config& cfg = Config()) {
  const SceneView view = b.view();
  std::vector<nlohmann::json> runs;
  for (const CosimCase& c : kCosimCases) {
    for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
      SCOPED_TRACE(fmt::format("{}, {} rays", c.name, ray_type_name(type)));
      auto wl = cosim_workload(b, c, type, w, h, camera);
      const CosimRun model = cosim_replay(wl->source, wl->header, view, "model", cfg);
      const CosimRun rtl = cosim_replay(wl->source, wl->header, view, "rtl", cfg);
      EXPECT_GT(model.stats["rays"].get<uint64_t>(), 100u);
      EXPECT_EQ(cosim_parting(model, rtl), "");
      runs.push_back(model.stats);
    }
  }
  return runs;
}

uint64_t total(const std::vector<nlohmann::json>& runs, const std::string& pointer) {
  uint64_t n = 0;
  for (const auto& r : runs) n += r[nlohmann::json::json_pointer(pointer)].get<uint64_t>();
  return n;
}

TEST(RtlCosim, ProceduralSceneTakesTheSameCyclesThroughTheRtl) {
  expect_cosim(ts::test::built("default"), 48, 32);
}

TEST(RtlCosim, ConferenceTakesTheSameCyclesThroughTheRtl) {
  TS_REQUIRE_SHARED_SCENES();
  expect_cosim(ts::test::built(ts::test::shared_scene("conference.glb")), 64, 48, "0,300,0,1000,200,300,0,1,0,60");
}

TEST(RtlCosim, OtherConfigurationsTakeTheSameCyclesThroughTheRtl) {
  // Few on-chip stack entries (spills and their reads), few slots and short
  // queues (back-pressure), a slow memory that refuses (max_outstanding),
  // the hash tables on chip, an issue interval.
  const ts::test::Built& b = ts::test::built("default");
  auto run = [&](const char* j) {
    SCOPED_TRACE(j);
    return expect_cosim(b, 32, 24, "", cfg(nlohmann::json::parse(j)));
  };
  const auto spills = run(R"({"stack": {"onchip_entries": 2}, "cache": {"stack": {"size_kib": 1}}})");
  EXPECT_GT(total(spills, "/traversal/stack/spill_reads"), 1000u);
  EXPECT_GT(total(spills, "/memory/stack/misses"), 100u);
  const auto full = run(R"({"unit": {"ray_slots": 8}, "backtrack": {"queue_entries": 1}, "hash": {"queue_entries": 1},
                            "dispatcher": {"return_entries": 1}})");
  EXPECT_GT(total(full, "/units/backtrack/stalls/output_full") + total(full, "/units/hash_lookup/stalls/output_full"),
            100u);
  const auto slow = run(R"({"unit": {"ray_slots": 256}, "memory": {"latency": 600, "max_outstanding": 4}})");
  EXPECT_GT(total(slow, "/memory/hash_d/refused") + total(slow, "/memory/hash_t/refused") +
                total(slow, "/memory/stack/refused"),
            100u);
  const auto sram = run(R"({"hash": {"placement": "sram", "sram_kib": 1024, "issue_interval": 3}})");
  EXPECT_GT(total(sram, "/units/hash_lookup/ops"), 1000u);
  EXPECT_EQ(total(sram, "/memory/hash_d/requests"), 0u);
}

TEST(RtlCosim, ADifferenceNamesTheFirstRayAndCycle) {
  // The helper that reports a parting: two runs of different latencies.
  const ts::test::Built& b = ts::test::built("default");
  auto wl = cosim_workload(b, kCosimCases[0], RayType::Primary, 16, 16);
  const CosimRun a = cosim_replay(wl->source, wl->header, b.view(), "model");
  const CosimRun r = cosim_replay(wl->source, wl->header, b.view(), "rtl", cfg({{"memory", {{"latency", 201}}}}));
  const std::string d = cosim_parting(a, r);
  EXPECT_THAT(d, HasSubstr("they part at ray "));
  EXPECT_THAT(d, HasSubstr("/cycles: "));
}

TEST(RtlCosim, TheRtlIsRefusedWhereItCannotStandIn) {
  const ts::test::Built& b = ts::test::built("default");
  const SceneView view = b.view();
  auto err = [&](const CosimCase& c, const Config& conf, const SceneView* scene) {
    auto wl = cosim_workload(b, c, RayType::Primary, 8, 8);
    RunOptions o;
    o.scene = scene;
    Config k = conf;
    k.set("backtrack.impl", nlohmann::json("rtl"), "test");
    try {
      make_model("cycle", o)->run(wl->source, wl->header, k);
    } catch (const UserError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const CosimCase restart{"restart", Method::Restart, 0};
  EXPECT_THAT(err(restart, Config(), &view), HasSubstr("this trace is of the restart method"));
  EXPECT_THAT(err(kCosimCases[0], Config(), nullptr), HasSubstr("needs the trace's scene"));
  EXPECT_THAT(err(kCosimCases[0], cfg({{"hash", {{"latency", 5}}}}), &view), HasSubstr("hash.latency 4"));
  EXPECT_THAT(err(kCosimCases[0], cfg({{"unit", {{"ray_slots", 300}}}}), &view), HasSubstr("at most 256 ray slots"));
  const ts::test::Built& other = ts::test::built("tetra:subdiv=2");
  const SceneView wrong = other.view();
  EXPECT_THAT(err(kCosimCases[0], Config(), &wrong), HasSubstr("the trace was taken on"));
}

#else

TEST(RtlCosim, TheRtlIsRefusedWithoutVerilator) {
  const ts::test::Built& b = ts::test::built("default");
  const SceneView view = b.view();
  auto wl = cosim_workload(b, kCosimCases[0], RayType::Primary, 8, 8);
  try {
    cosim_replay(wl->source, wl->header, view, "rtl");
    FAIL() << "expected a refusal";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("built without Verilator"));
  }
  GTEST_SKIP() << "skipped the co-simulation: this build has no Verilator (scripts/deps.sh installs it)";
}

#endif

}  // namespace
}  // namespace ts::rtl::test
