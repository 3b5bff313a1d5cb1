// Storage accounting, the state budget, area and energy, and the presets
// (issue 16). The slot table's bits are derived here by hand from the tree's
// shape, not by calling the code under test.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "core/error.h"
#include "golden/stats.h"
#include "rtl_model/config/presets.h"
#include "rtl_model/cost/cost.h"
#include "rtl_model/unit/storage.h"
#include "test_rtl_util.h"

namespace ts::rtl {
namespace {

using test::build;
using test::cfg;
using test::complete;
using test::record;
using test::run_cycle;
using test::x_ray;

// A complete tree of 4 levels below the root: 15 inner nodes, 16 leaves, depth 4.
test::Toy toy4() {
  uint32_t x = 0;
  return build(complete(4, false, &x));
}

std::vector<Ray> rays(int n) { return std::vector<Ray>(static_cast<std::size_t>(n), x_ray()); }

TEST(Storage, SlotTableBitsDerivedByHand) {
  const test::Toy t = toy4();
  ASSERT_EQ(t.depth, 4u);
  ASSERT_EQ(t.nodes.size(), 15u);
  ASSERT_EQ(t.leaves.size(), 16u);
  // By hand: node references index 16 leaves (4 bits) plus a leaf flag = 5
  // bits; trail 4 bits (one per level), key 5 (depth + 1); a level field
  // needs bit_width(4 + 1) = 3 bits. Hash with the default blocks
  // (uncle, grand_uncle, postponed): node 5 + trail 4 + key 5 + postponed
  // (5 + 3 + 1 valid) + uncle links (5 + 5 + 3) = 36, plus 390 ray data.
  const uint64_t hash_entry = 390 + 5 + 4 + 5 + (5 + 3 + 1) + (5 + 5 + 3);
  // Stack: node 5 + stack pointer bit_width(64) = 7, plus 390; on-chip
  // entries are a structure of their own: slots x 8 x 5 bits.
  const uint64_t stack_entry = 390 + 5 + 7;
  // Parent: node 5 + trail 4; restart: node 5 + trail 4 + key 5.
  const uint64_t parent_entry = 390 + 5 + 4, restart_entry = 390 + 5 + 4 + 5;

  struct Case {
    Method m;
    uint32_t blocks;
    uint64_t entry;
  };
  for (const Case& k : {Case{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed, hash_entry},
                        Case{Method::Stack, 0, stack_entry}, Case{Method::Parent, 0, parent_entry},
                        Case{Method::Restart, 0, restart_entry}}) {
    auto w = record(t, k.m, k.blocks, rays(8));
    const nlohmann::json j = run_cycle(*w, cfg({{"unit", {{"ray_slots", 16}}}}));
    const auto& s = j.at("storage").at("structures").at("slot_table");
    SCOPED_TRACE(method_name(k.m));
    EXPECT_EQ(s.at("entries").get<uint64_t>(), 16u);
    EXPECT_EQ(s.at("bits_per_entry").get<uint64_t>(), k.entry);
    EXPECT_EQ(s.at("bits").get<uint64_t>(), 16 * k.entry);
    EXPECT_EQ(j.at("slots").at("count").get<uint32_t>(), 16u);
    // The total is the sum of its structures.
    uint64_t sum = 0;
    for (const auto& [name, e] : j["storage"]["structures"].items()) {
      EXPECT_EQ(e["bits"].get<uint64_t>(), e["entries"].get<uint64_t>() * e["bits_per_entry"].get<uint64_t>()) << name;
      sum += e["bits"].get<uint64_t>();
    }
    EXPECT_EQ(j["storage"]["total_bits"].get<uint64_t>(), sum);
    if (k.m == Method::Stack) {
      const auto& st = j["storage"]["structures"].at("stack_onchip");
      EXPECT_EQ(st.at("bits").get<uint64_t>(), 16u * 8u * 5u);
      EXPECT_TRUE(j["storage"]["structures"].contains("cache.stack.data"));
      EXPECT_FALSE(j["storage"]["structures"].contains("cache.hash.data"));
    }
    if (k.m == Method::Hash) {
      EXPECT_TRUE(j["storage"]["structures"].contains("cache.hash.data"));
      EXPECT_FALSE(j["storage"]["structures"].contains("cache.stack.data"));
    }
  }
}

TEST(Storage, CacheDataAndTagsAreCountedApart) {
  const test::Toy t = toy4();
  auto w = record(t, Method::Parent, 0, rays(4));
  const nlohmann::json j = run_cycle(*w, cfg(nullptr));
  const auto& s = j["storage"]["structures"];
  // 64 KiB node cache of 64-byte lines, 4 ways: 1024 lines, 256 sets.
  EXPECT_EQ(s["cache.nodes.data"]["entries"].get<uint64_t>(), 1024u);
  EXPECT_EQ(s["cache.nodes.data"]["bits_per_entry"].get<uint64_t>(), 512u);
  EXPECT_EQ(s["cache.nodes.tags"]["entries"].get<uint64_t>(), 1024u);
  // Tags: address bits - 8 index - 6 offset, + valid + 2 LRU bits.
  const std::string what = s["cache.nodes.tags"]["what"].get<std::string>();
  EXPECT_NE(what.find("index 8 - offset 6"), std::string::npos) << what;
  // A table group that shares the node cache has no cache of its own.
  const nlohmann::json k = run_cycle(*w, cfg({{"cache", {{"triangles", {{"share", "nodes"}}}}}}));
  EXPECT_FALSE(k["storage"]["structures"].contains("cache.triangles.data"));
  EXPECT_TRUE(j["storage"]["structures"].contains("cache.triangles.data"));
}

TEST(Budget, StackAndHashSlotsInTheInverseRatioOfTheirBitsPerRay) {
  const test::Toy t = toy4();
  auto hash = record(t, Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed, rays(40));
  auto stack = record(t, Method::Stack, 0, rays(40));
  // One budget for both; the stack's spill cache left outside it, so the
  // slots are exactly floor(budget / bits per ray).
  const uint64_t budget = 20000;
  const Config c = cfg({{"unit", {{"state_budget_bits", budget}, {"budget_counts_stack_cache", 0}}}});
  const nlohmann::json h = run_cycle(*hash, c), s = run_cycle(*stack, c);
  const uint64_t hb = h["slots"]["bits_per_ray"].get<uint64_t>(), sb = s["slots"]["bits_per_ray"].get<uint64_t>();
  EXPECT_EQ(hb, 390u + 36u);
  EXPECT_EQ(sb, 390u + 12u + 8u * 5u);  // the on-chip stack counts per ray
  const uint64_t hs = h["slots"]["count"].get<uint64_t>(), ss = s["slots"]["count"].get<uint64_t>();
  EXPECT_EQ(hs, budget / hb);
  EXPECT_EQ(ss, budget / sb);
  EXPECT_GT(hs, ss);
  // The run used those slots, and the storage counts them.
  EXPECT_EQ(h["config"]["unit"]["ray_slots"].get<uint64_t>(), hs);
  EXPECT_EQ(h["storage"]["structures"]["slot_table"]["entries"].get<uint64_t>(), hs);
  EXPECT_EQ(s["storage"]["structures"]["stack_onchip"]["entries"].get<uint64_t>(), ss * 8);
  EXPECT_NE(h["slots"]["why"].get<std::string>().find("floor(20000 / 426 bits per ray)"), std::string::npos)
      << h["slots"]["why"];
}

TEST(Budget, StackCacheCountsInsideTheBudgetWhenAsked) {
  const test::Toy t = toy4();
  auto stack = record(t, Method::Stack, 0, rays(10));
  const uint64_t budget = 100000;
  const nlohmann::json in = run_cycle(*stack, cfg({{"unit", {{"state_budget_bits", budget}}}}));
  const nlohmann::json out =
      run_cycle(*stack, cfg({{"unit", {{"state_budget_bits", budget}, {"budget_counts_stack_cache", 0}}}}));
  const uint64_t outside = in["slots"]["outside_bits"].get<uint64_t>();
  // 8 KiB of data plus its tags.
  EXPECT_GT(outside, 8u * 1024u * 8u);
  EXPECT_EQ(in["slots"]["count"].get<uint64_t>(), (budget - outside) / in["slots"]["bits_per_ray"].get<uint64_t>());
  EXPECT_EQ(out["slots"]["count"].get<uint64_t>(), budget / out["slots"]["bits_per_ray"].get<uint64_t>());
  // The cache the budget paid for is the one the storage holds.
  const auto& st = in["storage"]["structures"];
  EXPECT_LE(st["cache.stack.data"]["bits"].get<uint64_t>() + st["cache.stack.tags"]["bits"].get<uint64_t>(), outside);
}

TEST(Budget, TooSmallForOneRayIsRefusedNamingTheBitsNeeded) {
  const test::Toy t = toy4();
  auto hash = record(t, Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed, rays(2));
  try {
    run_cycle(*hash, cfg({{"unit", {{"state_budget_bits", 400}}}}));
    FAIL() << "a budget of 400 bits holds no 426-bit ray";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("too small for one ray: hash needs 426 bits per ray"), std::string::npos)
        << e.what();
  }
  auto stack = record(t, Method::Stack, 0, rays(2));
  try {
    run_cycle(*stack, cfg({{"unit", {{"state_budget_bits", 60000}}}}));
    FAIL() << "the 8 KiB stack cache alone exceeds 60000 bits";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("the stack-spill cache alone takes"), std::string::npos) << e.what();
  }
}

TEST(Budget, GpuRegisterAllocationAsCudaOccupancyComputesIt) {
  // 64 K registers, 4 sub-partitions, 256-register granule per warp of 32,
  // blocks of 128, at most 2048 threads: 64 registers give 1024 threads, 79
  // (80 allocated) 768 (cuda_occupancy.h, cudaOccMaxBlocksPerSMRegsLimit).
  const test::Toy t = toy4();
  const Config c = cfg({{"unit",
                         {{"state_bits_from", "registers"},
                          {"state_budget_bits", 65536 * 32},
                          {"budget_counts_stack_cache", 0},
                          {"register_granule", 256},
                          {"slot_group", 32},
                          {"budget_partitions", 4},
                          {"block_slots", 128},
                          {"max_ray_slots", 2048},
                          {"registers", {{"stack", 64}, {"hash", 79}, {"parent", 24}}}}}});
  const TraceInfo ts = trace_info(record(t, Method::Stack, 0, rays(1))->header);
  const TraceInfo th = trace_info(record(t, Method::Hash, kBlockPostponed, rays(1))->header);
  const TraceInfo tp = trace_info(record(t, Method::Parent, 0, rays(1))->header);
  EXPECT_EQ(choose_slots(ts, size_registers(ts, c), c).count, 1024u);
  EXPECT_EQ(choose_slots(th, size_registers(th, c), c).count, 768u);
  EXPECT_EQ(choose_slots(th, size_registers(th, c), c).bits_per_ray, 80u * 32u);
  // 24 registers: 84 warps' worth, capped at 2048 threads.
  EXPECT_EQ(choose_slots(tp, size_registers(tp, c), c).count, 2048u);
  const TraceInfo tr = trace_info(record(t, Method::Restart, 0, rays(1))->header);
  EXPECT_THROW(choose_slots(tr, size_registers(tr, c), c), UserError);  // unit.registers.restart not set
}

TEST(Cost, SramFiguresAreTheCitedPointsAndInterpolateBetween) {
  const Config c;
  EXPECT_DOUBLE_EQ(sram_um2_per_bit(16384 * 8, c), c.real(P::cost_cacti_um2_per_bit_16k));
  EXPECT_DOUBLE_EQ(sram_um2_per_bit(64, c), c.real(P::cost_cacti_um2_per_bit_256b));  // clamped below
  const double mid = sram_um2_per_bit(4096 * 8, c);
  EXPECT_LT(mid, c.real(P::cost_cacti_um2_per_bit_2k));
  EXPECT_GT(mid, c.real(P::cost_cacti_um2_per_bit_16k));
  EXPECT_NEAR(sram_pj_per_64b(8192 * 8, false, c), 10.0, 1e-9);   // Horowitz, 8 KB
  EXPECT_NEAR(sram_pj_per_64b(32768 * 8, false, c), 20.0, 1e-9);  // 32 KB
  EXPECT_NEAR(sram_pj_per_64b(16384 * 8, false, c), std::sqrt(200.0), 1e-9);  // log-log midway
  Config k = cfg({{"cost", {{"sram_energy", "cacti"}}}});
  EXPECT_NEAR(sram_pj_per_64b(2048 * 8, true, k), k.real(P::cost_cacti_write_pj_2k), 1e-9);
}

TEST(Cost, AreaAndEnergyFollowTheStructuresAndCounts) {
  const test::Toy t = toy4();
  auto w = record(t, Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed, rays(30));
  const nlohmann::json j = run_cycle(*w, cfg(nullptr));
  double sum = 0;
  for (const auto& [name, a] : j["area"]["by_structure"].items()) {
    const uint64_t bits = j["storage"]["structures"][name]["bits"].get<uint64_t>();
    EXPECT_NEAR(a["mm2"].get<double>(), double(bits) * a["um2_per_bit"].get<double>() / 1e6, 1e-12) << name;
    sum += a["mm2"].get<double>();
  }
  EXPECT_NEAR(j["area"]["total_mm2"].get<double>(), sum, 1e-12);
  EXPECT_TRUE(j["area"]["logic_mm2"].is_null());
  EXPECT_EQ(j["area"]["node_nm"].get<int>(), 45);
  const auto& e = j["energy"];
  EXPECT_GT(e["per_ray_pj"].get<double>(), 0.0);
  // Every replayed ray reads its node cache: the slot table and the node cache are charged.
  EXPECT_GT(e["by_structure"]["slot_table"]["pj"].get<double>(), 0.0);
  EXPECT_GT(e["by_structure"]["cache.nodes.data"]["reads"].get<uint64_t>(), 0u);
  EXPECT_NEAR(e["dram"]["pj"].get<double>(),
              double(j["memory"]["total"]["memory_bytes"].get<uint64_t>()) * 243.75, 1e-6);
  EXPECT_NEAR(e["per_ray_pj"].get<double>(), e["total_pj"].get<double>() / 30.0, 1e-9);
  // A bigger DRAM figure raises only the DRAM part.
  const nlohmann::json k = run_cycle(*w, cfg({{"cost", {{"dram_pj_per_byte", 487.5}}}}));
  EXPECT_NEAR(k["energy"]["dram"]["pj"].get<double>(), 2 * e["dram"]["pj"].get<double>(), 1e-6);
  EXPECT_NEAR(k["energy"]["sram_per_ray_pj"].get<double>(), e["sram_per_ray_pj"].get<double>(), 1e-9);
  // Rays per second at the stated clock.
  EXPECT_NEAR(j["throughput"]["rays_per_second"].get<double>(), j["rays_per_cycle"].get<double>() * 1e9, 1e-3);
}

TEST(Cost, SynthesisReportsGiveTheLogicArea) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("trailsim_synth_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto put = [&dir](const std::string& name, const nlohmann::json& j) { std::ofstream(dir / name) << j.dump(); };
  put("backtrack_w8.json", {{"block", "backtrack"}, {"width", 8}, {"cells", 100}, {"gate_equivalents", 250.0},
                            {"transistors", 1000}, {"logic_depth", 9}});
  put("backtrack_w16.json", {{"block", "backtrack"}, {"width", 16}, {"cells", 200}, {"gate_equivalents", 520.0},
                             {"transistors", 2080}, {"logic_depth", 11}});
  put("hash_w8.json", {{"block", "hash"}, {"width", 8}, {"cells", 900}, {"gate_equivalents", 1000.0},
                       {"transistors", 4000}, {"logic_depth", 30}});
  const Config c;
  const test::Toy t = toy4();
  const TraceInfo th = trace_info(record(t, Method::Hash, kBlockPostponed, rays(1))->header);
  const TraceInfo tp = trace_info(record(t, Method::Parent, 0, rays(1))->header);
  // Trail of 4 bits: the 8-bit reports, the narrowest wider one.
  const nlohmann::json h = synth_logic(dir.string(), th, 4, c);
  EXPECT_NEAR(h["gate_equivalents"].get<double>(), 1250.0, 1e-9);
  EXPECT_NEAR(h["mm2"].get<double>(), 1250.0 * 0.798 / 1e6, 1e-12);
  EXPECT_EQ(h["blocks"]["backtrack"]["width"].get<int>(), 8);
  // The parent method has no hash pipeline; a trail of 12 bits takes the 16-bit report.
  const nlohmann::json p = synth_logic(dir.string(), tp, 12, c);
  EXPECT_NEAR(p["gate_equivalents"].get<double>(), 520.0, 1e-9);
  EXPECT_FALSE(p["blocks"].contains("hash"));
  // Wider than every report: refused, naming the block.
  EXPECT_THROW(synth_logic(dir.string(), tp, 32, c), UserError);
  put("junk.json", {{"nope", 1}});
  EXPECT_THROW(synth_logic(dir.string(), tp, 4, c), UserError);
  fs::remove_all(dir);
}

TEST(Presets, EveryShippedPresetIsWellFormedAndSourced) {
  const auto& all = presets();
  ASSERT_GE(all.size(), 2u);
  bool gpu = false, unit = false;
  for (const Preset& p : all) {
    SCOPED_TRACE(p.name);
    EXPECT_TRUE(preset_problems(p.doc).empty());
    Config c;
    apply_preset(c, p);
    c.validate(p.name);
    gpu |= p.name.find("gpu") != std::string::npos;
    unit |= p.name == "unit";
  }
  EXPECT_TRUE(gpu) << "a preset named with gpu";
  EXPECT_TRUE(unit) << "a preset named unit";
  // A value without a source, or a source without a value, is refused.
  nlohmann::json doc = all.front().doc;
  doc["config"]["box.latency"] = 9;
  EXPECT_FALSE(preset_problems(doc).empty());
  doc = all.front().doc;
  doc["sources"]["box.latency"] = "made up";
  EXPECT_FALSE(preset_problems(doc).empty());
  EXPECT_THROW(find_preset("no-such-preset"), UserError);
}

TEST(Presets, GpuPresetRegisterCountsAreTheBuildsPtxasReport) {
  // The preset's registers per thread are sm_75's timing kernels, read from
  // the ptxas report a CUDA build writes; without a CUDA build there is no
  // report to compare with.
  std::ifstream in(TRAILSIM_REGS_JSON);
  if (!in) GTEST_SKIP() << "no register report at " << TRAILSIM_REGS_JSON << " (a build without CUDA)";
  nlohmann::json regs;
  in >> regs;
  const Preset p = find_preset("gpu-titanx");
  int found = 0;
  for (const auto& k : regs["kernels"]) {
    if (k.value("arch", "") != "sm_75" || k.value("kind", "") != "timing") continue;
    const std::string key = "unit.registers." + k["method"].get<std::string>();
    ASSERT_TRUE(p.doc["config"].contains(key)) << key;
    EXPECT_EQ(p.doc["config"][key].get<int>(), k["registers"].get<int>()) << key;
    ++found;
  }
  if (found == 0) GTEST_SKIP() << "the register report has no sm_75 timing kernels";
  EXPECT_EQ(found, 4);
}

TEST(Presets, GpuPresetGivesTheOccupancySlots) {
  const test::Toy t = toy4();
  Config c;
  apply_preset(c, find_preset("gpu-titanx"));
  c.validate("test");
  auto stack = record(t, Method::Stack, 0, rays(8));
  auto hash = record(t, Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed, rays(8));
  const nlohmann::json s = run_cycle(*stack, c), h = run_cycle(*hash, c);
  // Stack 88 registers: 2816 a warp, floor(16384 / 2816) = 5 warps in each of
  // 4 sub-partitions, 640 threads; hash 99: 3328 a warp, 4 warps, 512.
  EXPECT_EQ(s["slots"]["count"].get<int>(), 640);
  EXPECT_EQ(h["slots"]["count"].get<int>(), 512);
  // No on-chip stack: the stack lives in memory, behind the L2 share.
  EXPECT_FALSE(s["storage"]["structures"].contains("stack_onchip"));
  EXPECT_EQ(s["storage"]["structures"]["cache.stack.data"]["bits"].get<uint64_t>(), 128u * 1024u * 8u);
  // 24 SMs at 1000 MHz.
  EXPECT_NEAR(h["throughput"]["rays_per_second"].get<double>(), h["rays_per_cycle"].get<double>() * 24e9, 1.0);
}

}  // namespace
}  // namespace ts::rtl
