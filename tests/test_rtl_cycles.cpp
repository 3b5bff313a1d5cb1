// Cycle-exact tests of the traversal-unit model (ramulator2 tests/device_timings
// style): hand-built trees, single rays, totals derived by hand.
#include <gtest/gtest.h>

#include "test_rtl_util.h"

namespace ts::rtl::test {
namespace {

// Root with two leaves; the ray hits the left leaf's box and triangle and
// misses the right box (its triangle sits at y = 10). Events: NodeFetch(root),
// BoxTest(hit0), Descend(left leaf), Leaf, TriTest(hit); then the trail is
// empty and the ray ends.
Toy two_leaves() { return build(inner(leaf({tri_at(1, 0, true, 0)}), leaf({tri_at(2, 10, true, 1)}))); }

// memory.latency L = 100, one 64-byte line per cycle (X = 1), cache hits
// H = 2, box.latency B = 4, tri.latency T = 10. A miss costs H + L + X = 103.
nlohmann::json base_overrides() {
  return {{"memory", {{"latency", 100}, {"bytes_per_cycle", 64}}},
          {"cache",
           {{"nodes", {{"hit_latency", 2}}},
            {"triangles", {{"hit_latency", 2}}},
            {"hash", {{"hit_latency", 2}}},
            {"stack", {{"hit_latency", 2}}}}},
          {"box", {{"latency", 4}}},
          {"tri", {{"latency", 10}}}};
}

uint64_t cycles_of(const nlohmann::json& overrides) {
  const Toy t = two_leaves();
  auto w = record(t, Method::Hash, kAllBlocks & ~kBlockResume, {x_ray()});
  return run_cycle(*w, cfg(overrides))["cycles"].get<uint64_t>();
}

TEST(RtlCycles, SingleRayMatchesHandCount) {
  // Every hand-off between units is registered (visible the next cycle):
  //   c0   dispatcher loads the ray and sends the root fetch
  //   c1   node fetch reads node 0: miss, ready at 1 + 103 = 104
  //   c104 node goes to the box queue; c105 box test issues, done at 109
  //   c109 result into the return queue; c110 dispatcher: Descend, leaf fetch
  //   c111 leaf record read (another line): miss, ready at 214
  //   c214 to the leaf sequencer; c215 it sends triangle 0
  //   c216 triangle read: miss, ready at 319; c319 to the test queue
  //   c320 triangle test issues, done at 330, into the return queue
  //   c331 dispatcher: trail empty, the ray retires  ->  332 cycles
  EXPECT_EQ(cycles_of(base_overrides()), 332u);
}

TEST(RtlCycles, OneLatencyStepMovesTheTotalByThePredictedAmount) {
  const uint64_t base = cycles_of(base_overrides());
  auto with = [](const char* group, const char* key, uint64_t v) {
    nlohmann::json j = base_overrides();
    j[group][key] = v;
    return j;
  };
  // Three misses in series (node, leaf record, triangle).
  EXPECT_EQ(cycles_of(with("memory", "latency", 101)), base + 3);
  // One box test and one triangle test on the path.
  EXPECT_EQ(cycles_of(with("box", "latency", 5)), base + 1);
  EXPECT_EQ(cycles_of(with("tri", "latency", 11)), base + 1);
  // Two node-cache accesses (node and leaf record) and one triangle-cache access.
  nlohmann::json j = base_overrides();
  j["cache"]["nodes"]["hit_latency"] = 3;
  EXPECT_EQ(cycles_of(j), base + 2);
  j = base_overrides();
  j["cache"]["triangles"]["hit_latency"] = 3;
  EXPECT_EQ(cycles_of(j), base + 1);
  // Half the bandwidth: each 64-byte line now takes 2 cycles on the channel.
  j = base_overrides();
  j["memory"]["bytes_per_cycle"] = 32;
  EXPECT_EQ(cycles_of(j), base + 3);
}

TEST(RtlCycles, FullSlotTableStallsTheDispatcher) {
  const Toy t = two_leaves();
  auto w = record(t, Method::Hash, kAllBlocks & ~kBlockResume, {x_ray(), x_ray()});
  nlohmann::json o = base_overrides();
  o["unit"]["ray_slots"] = 1;
  const nlohmann::json r = run_cycle(*w, cfg(o));
  // Ray 0 retires in cycle 331 (see SingleRayMatchesHandCount); ray 1 waits
  // for the one slot in cycles 1 .. 330 and is loaded in cycle 331, the cycle
  // the slot frees. Its three reads now hit (H = 2): 28 cycles to retire in
  // cycle 359, so 360 cycles in all.
  EXPECT_EQ(r["units"]["dispatcher"]["stalls"]["slots_full"].get<uint64_t>(), 330u);
  EXPECT_EQ(r["cycles"].get<uint64_t>(), 360u);
  EXPECT_EQ(r["rays_in_flight"]["max"].get<uint64_t>(), 1u);

  o["unit"]["ray_slots"] = 2;
  const nlohmann::json r2 = run_cycle(*w, cfg(o));
  EXPECT_EQ(r2["units"]["dispatcher"]["stalls"]["slots_full"].get<uint64_t>(), 0u);
  EXPECT_EQ(r2["rays_in_flight"]["max"].get<uint64_t>(), 2u);
  EXPECT_LT(r2["cycles"].get<uint64_t>(), 360u);
}

TEST(RtlCycles, HashTablesOnChipRemoveTheLookupsMemoryReads) {
  uint32_t x = 0;
  const Toy t = build(complete(3, false, &x));
  // Block set "none": every backtrack is a hash lookup.
  auto w = record(t, Method::Hash, 0, {x_ray()});
  const nlohmann::json mem = run_cycle(*w, cfg({}));
  const uint64_t lookups = mem["lookups"]["hash"].get<uint64_t>();
  ASSERT_GT(lookups, 0u);
  EXPECT_EQ(mem["memory"]["hash_d"]["requests"].get<uint64_t>(), lookups);
  EXPECT_EQ(mem["memory"]["hash_t"]["requests"].get<uint64_t>(), lookups);

  const nlohmann::json sram = run_cycle(*w, cfg({{"hash", {{"placement", "sram"}}}}));
  EXPECT_EQ(sram["lookups"]["hash"].get<uint64_t>(), lookups);
  EXPECT_EQ(sram["memory"]["hash_d"]["requests"].get<uint64_t>(), 0u);
  EXPECT_EQ(sram["memory"]["hash_t"]["requests"].get<uint64_t>(), 0u);
  EXPECT_EQ(sram["memory"]["hash"]["bytes"].get<uint64_t>(), 0u);
  EXPECT_EQ(sram["units"]["hash_lookup"]["d_reads"].get<uint64_t>(), lookups);
  EXPECT_LT(sram["cycles"].get<uint64_t>(), mem["cycles"].get<uint64_t>());
  // Same traversal either way.
  EXPECT_EQ(json_diff(sram["traversal"], mem["traversal"]), "");
}

TEST(RtlCycles, HashLookupTakesHashingPlusTwoDependentReads) {
  // Only the hash pipeline's placement changes, so the difference per lookup
  // is exact: in memory a lookup's D and T reads each miss or hit the hash
  // cache; on chip each takes hash.sram_latency. One ray on a 2-level tree,
  // blocks none: lookups in series, nothing else overlaps them.
  uint32_t x = 0;
  const Toy t = build(complete(2, false, &x));
  auto w = record(t, Method::Hash, 0, {x_ray()});
  nlohmann::json o = base_overrides();
  o["hash"] = {{"placement", "sram"}, {"sram_latency", 2}};
  const nlohmann::json a = run_cycle(*w, cfg(o));
  o["hash"]["sram_latency"] = 3;
  const nlohmann::json b = run_cycle(*w, cfg(o));
  const uint64_t lookups = a["lookups"]["hash"].get<uint64_t>();
  // Two dependent reads per lookup, one cycle longer each.
  EXPECT_EQ(b["cycles"].get<uint64_t>(), a["cycles"].get<uint64_t>() + 2 * lookups);
  o["hash"]["sram_latency"] = 2;
  o["hash"]["latency"] = 5;  // one more cycle of hashing per lookup
  const nlohmann::json c = run_cycle(*w, cfg(o));
  EXPECT_EQ(c["cycles"].get<uint64_t>(), a["cycles"].get<uint64_t>() + lookups);
}

// Stack entries spilled by the events: pushes to a depth beyond the on-chip
// entries are written, pops of those entries read back.
void count_spills(Workload& w, uint32_t onchip, uint64_t* writes, uint64_t* reads, uint32_t* max_depth) {
  *writes = *reads = 0;
  *max_depth = 0;
  for (std::size_t i = 0; i < w.source.size(); ++i)
    for (const Event& e : w.source.events_of(i)) {
      if (e.kind != static_cast<uint8_t>(EventKind::StackOp)) continue;
      const uint32_t depth = static_cast<uint32_t>(e.ref);
      if (e.a) {
        *max_depth = std::max(*max_depth, depth);
        if (depth > onchip) ++*writes;  // entry index depth-1 >= onchip
      } else if (depth >= onchip) {
        ++*reads;  // entry index depth (after the pop) >= onchip
      }
    }
}

TEST(RtlCycles, StackSpillsExactlyWhenOnChipEntriesRunOut) {
  uint32_t x = 0;
  const Toy t = build(complete(4, false, &x), false);
  auto w = record(t, Method::Stack, 0, {x_ray()});
  uint64_t writes, reads;
  uint32_t depth;
  count_spills(*w, 0, &writes, &reads, &depth);
  ASSERT_EQ(depth, 4u);  // every box is hit: one push per level on the way down
  for (uint32_t onchip = 0; onchip <= 5; ++onchip) {
    count_spills(*w, onchip, &writes, &reads, &depth);
    const nlohmann::json r = run_cycle(*w, cfg({{"stack", {{"onchip_entries", onchip}, {"entry_bytes", 4}}}}));
    SCOPED_TRACE(onchip);
    EXPECT_EQ(r["traversal"]["stack"]["spill_writes"].get<uint64_t>(), writes);
    EXPECT_EQ(r["traversal"]["stack"]["spill_reads"].get<uint64_t>(), reads);
    EXPECT_EQ(r["memory"]["stack"]["requests"].get<uint64_t>(), writes + reads);
    EXPECT_EQ(r["memory"]["stack"]["bytes"].get<uint64_t>(), 4 * (writes + reads));
    EXPECT_EQ(r["units"]["dispatcher"]["stack_spill_writes"].get<uint64_t>(), writes);
    EXPECT_EQ(r["stack"]["entries_used"].get<uint64_t>(), 4u);
    if (onchip >= depth) {
      EXPECT_EQ(writes + reads, 0u);
    } else {
      EXPECT_GT(writes, 0u);
    }
  }
}

// Several rays over several trees and methods, with small caches so misses,
// pending hits, port conflicts and full queues all happen.
std::vector<std::unique_ptr<Workload>> mixed_workloads(const Toy& t) {
  std::vector<Ray> rays;
  for (int i = 0; i < 12; ++i) {
    Ray r = x_ray();
    r.org.y = 0.04f * float(i % 5) - 0.08f;
    r.org.z = 0.03f * float(i % 3);
    rays.push_back(r);
  }
  std::vector<std::unique_ptr<Workload>> v;
  v.push_back(record(t, Method::Hash, kAllBlocks & ~kBlockResume, rays));
  v.push_back(record(t, Method::Hash, 0, rays));
  v.push_back(record(t, Method::Hash, kAllBlocks & ~kBlockResume, rays, "shadow"));
  v.push_back(record(t, Method::Stack, 0, rays));
  v.push_back(record(t, Method::Restart, 0, rays));
  v.push_back(record(t, Method::Parent, 0, rays));
  return v;
}

// A tree mixing hit and box-only triangles, leaves of 1 to 3 triangles.
Toy mixed_tree() {
  uint32_t p = 0;
  auto L = [&p](std::initializer_list<std::pair<float, bool>> xs) {
    std::vector<Tri> tris;
    for (auto [x, hit] : xs) tris.push_back(tri_at(x, 0, hit, p++));
    return leaf(tris);
  };
  return build(inner(inner(inner(L({{1, false}}), L({{2, false}, {2.5f, false}})),
                           inner(L({{3, true}, {3.2f, false}, {3.4f, true}}), L({{4, false}}))),
                     inner(inner(L({{5, true}}), inner(L({{6, false}}), L({{7, true}, {7.5f, false}}))),
                           L({{8, false}, {9, true}}))));
}

TEST(RtlCycles, SkippingIdleCyclesGivesTheSameStatsAsTicking) {
  const Toy t = mixed_tree();
  auto ws = mixed_workloads(t);
  const nlohmann::json small = {{"unit", {{"ray_slots", 4}}},
                                {"cache",
                                 {{"nodes", {{"size_kib", 1}, {"ways", 2}, {"line_bytes", 32}}},
                                  {"triangles", {{"size_kib", 0}}},
                                  {"hash", {{"size_kib", 1}, {"ways", 1}}},
                                  {"stack", {{"size_kib", 1}}}}},
                                {"stack", {{"onchip_entries", 1}}},
                                {"fetch", {{"queue_entries", 1}, {"outstanding", 2}}},
                                {"box", {{"queue_entries", 1}, {"issue_interval", 3}}},
                                {"tri", {{"queue_entries", 1}, {"issue_interval", 2}}},
                                {"dispatcher", {{"return_entries", 1}, {"width", 1}}},
                                {"memory", {{"max_outstanding", 2}, {"bytes_per_cycle", 8}, {"latency", 37}}}};
  for (const nlohmann::json& base : {nlohmann::json::object(), small}) {
    for (auto& w : ws) {
      nlohmann::json a = base, b = base;
      a["sim"]["fast_forward"] = 1;
      b["sim"]["fast_forward"] = 0;
      nlohmann::json ra = run_cycle(*w, cfg(a)), rb = run_cycle(*w, cfg(b));
      EXPECT_LT(ra["host"]["cycles_operated"].get<uint64_t>(), rb["host"]["cycles_operated"].get<uint64_t>());
      EXPECT_EQ(rb["host"]["cycles_operated"].get<uint64_t>(), rb["cycles"].get<uint64_t>());
      for (const char* k : {"sim_seconds", "sim_cpu_seconds", "node_visits_per_second", "host", "config"}) {
        ra.erase(k);
        rb.erase(k);
      }
      SCOPED_TRACE(w->header.method + " " + w->header.ray_type);
      EXPECT_EQ(json_diff(ra, rb), "");
    }
  }
}

TEST(RtlCycles, EveryUnitAccountsForEveryCycle) {
  const Toy t = mixed_tree();
  auto ws = mixed_workloads(t);
  for (auto& w : ws) {
    const nlohmann::json r = run_cycle(*w, cfg({{"unit", {{"ray_slots", 3}}}}));
    const uint64_t cycles = r["cycles"].get<uint64_t>();
    for (const auto& [name, u] : r["units"].items()) {
      SCOPED_TRACE(name);
      EXPECT_LE(u["busy_cycles"].get<uint64_t>(), cycles);
      if (name != "memory") {
        EXPECT_LE(u["stall_cycles"].get<uint64_t>(), cycles);
        uint64_t by_cause = 0;
        for (const auto& [cause, n] : u["stalls"].items()) by_cause += n.get<uint64_t>();
        EXPECT_EQ(by_cause, u["stall_cycles"].get<uint64_t>());
      }
    }
    EXPECT_EQ(r["rays"].get<uint64_t>(), 12u);
    EXPECT_EQ(r["traversal"]["node_visits"].get<uint64_t>(),
              r["units"]["node_fetch"]["ops"].get<uint64_t>());  // one read per inner node or leaf
    EXPECT_LE(r["rays_in_flight"]["max"].get<uint64_t>(), 3u);
  }
}

}  // namespace
}  // namespace ts::rtl::test
