#include "rtl_model/model/functional_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ctime>

#include "core/error.h"
#include "golden/stats.h"
#include "rtl_model/cost/cost.h"
#include "rtl_model/memory/impl/cache.h"
#include "rtl_model/unit/address_map.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

namespace {

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// A functional cache: hit or miss, LRU, no timing.
struct FCache {
  Cache c;
  uint64_t hit_latency = 0, miss_latency = 0;
  uint64_t hits = 0, misses = 0, bytes = 0, requests = 0, miss_bytes = 0;
  void init(const Config& cfg, P size, P ways, P line, P hit, uint64_t mem_latency) {
    c.init(cfg[size] * 1024, static_cast<uint32_t>(cfg[ways]), static_cast<uint32_t>(cfg[line]));
    hit_latency = cfg[hit];
    miss_latency = mem_latency;
  }
  // Latency of reading `n` bytes at `addr`: the slowest line it touches.
  uint64_t access(uint64_t addr, uint32_t n) {
    ++requests;
    bytes += n;
    const uint32_t lb = c.enabled() ? c.line_bytes() : 64;
    const uint64_t first = addr / lb, last = (addr + n - 1) / lb;
    uint64_t lat = 0;
    for (uint64_t line = first; line <= last; ++line) {
      if (!c.enabled()) {
        ++misses;
        miss_bytes += lb;
        lat = std::max(lat, miss_latency);
        continue;
      }
      uint32_t slot = c.find(line);
      if (slot != Cache::kMiss) {
        ++hits;
        c.touch(slot);
        lat = std::max(lat, hit_latency);
      } else {
        ++misses;
        miss_bytes += lb;
        slot = c.victim(line);
        c.install(slot, line);
        c.touch(slot);
        lat = std::max(lat, hit_latency + miss_latency);
      }
    }
    return lat;
  }
  nlohmann::json to_json() const {
    const uint64_t n = hits + misses;
    return {{"requests", requests}, {"bytes", bytes}, {"hits", hits}, {"misses", misses},
            {"hit_rate", n ? double(hits) / double(n) : 0.0}, {"memory_bytes", miss_bytes}};
  }
};

}  // namespace

nlohmann::json FunctionalModel::run(RaySource& source, const TraceHeader& header, const Config& given) {
  const TraceInfo t = trace_info(header);
  const RegisterWidths w = size_registers(t, given);
  const SlotChoice slot_choice = choose_slots(t, w, given);
  const Config cfg = with_slots(given, slot_choice);
  check_hash_sram(t, cfg);
  const AddressMap am = AddressMap::make(t, cfg);
  const uint64_t mem = cfg[P::memory_latency];
  FCache nodes, leaves, tris, hash, stack;
  nodes.init(cfg, P::cache_nodes_size_kib, P::cache_nodes_ways, P::cache_nodes_line_bytes, P::cache_nodes_hit_latency, mem);
  leaves = nodes;  // leaf records: a functional cache of the node cache's shape, counted apart
  tris.init(cfg, P::cache_triangles_size_kib, P::cache_triangles_ways, P::cache_triangles_line_bytes,
            P::cache_triangles_hit_latency, mem);
  hash.init(cfg, P::cache_hash_size_kib, P::cache_hash_ways, P::cache_hash_line_bytes, P::cache_hash_hit_latency, mem);
  stack.init(cfg, P::cache_stack_size_kib, P::cache_stack_ways, P::cache_stack_line_bytes, P::cache_stack_hit_latency, mem);
  // A table group that shares the node cache (cache.*.share) reads through it.
  FCache& tri_c = cfg.choice(P::cache_triangles_share) == "nodes" ? nodes : tris;
  FCache& hash_c = cfg.choice(P::cache_hash_share) == "nodes" ? nodes : hash;
  FCache& stack_c = cfg.choice(P::cache_stack_share) == "nodes" ? nodes : stack;
  const bool sram = cfg.choice(P::hash_placement) == "sram";
  const uint64_t box_lat = cfg[P::box_latency], tri_lat = cfg[P::tri_latency], bt_lat = cfg[P::backtrack_latency];
  const uint64_t hash_lat = cfg[P::hash_latency], sram_lat = cfg[P::hash_sram_latency];
  const uint64_t onchip = cfg[P::stack_onchip_entries];

  CheckCounts k;
  uint64_t sum_latency = 0, max_latency = 0, min_latency = ~0ull, hash_reads = 0;
  RayRecord rec;
  std::vector<Event> ev;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  auto last_progress = t0;
  const uint64_t total = source.size_hint();
  while (source.next(rec, ev)) {
    uint64_t lat = 0;
    uint32_t visits = 0, lookups = 0;
    NodeRef last_parent = kNoRef;
    uint32_t depth = 0, max_depth = 0;
    for (uint32_t i = 0; i < rec.event_count; ++i) {
      const Event& e = ev[i];
      switch (static_cast<EventKind>(e.kind)) {
        case EventKind::NodeFetch:
          ++k.node_fetches;
          ++visits;
          lat += nodes.access(am.node(e.ref), kNodeBytes) + box_lat;
          break;
        case EventKind::BoxTest:
          break;
        case EventKind::Descend:
          ++k.descends;
          break;
        case EventKind::Leaf:
          ++k.leaves;
          ++visits;
          lat += leaves.access(am.leaf(e.ref), kLeafBytes);
          break;
        case EventKind::TriTest:
          ++k.tri_tests;
          if (e.a) ++k.tri_hits;
          lat += tri_c.access(am.tri(static_cast<uint32_t>(e.ref)), kTriBytes) + tri_lat;
          break;
        case EventKind::Backtrack: {
          ++k.backtracks[e.a < 3 ? e.a : 3];
          const Source src = static_cast<Source>(e.b);
          if (e.b < kSourceCount) ++k.by_source[e.b];
          lat += bt_lat;
          if (src == Source::Parent && last_parent != kNoRef) lat += nodes.access(am.node(last_parent), kNodeBytes);
          last_parent = kNoRef;
          break;
        }
        case EventKind::HashRead:
          ++k.hash_lookups;
          ++lookups;
          hash_reads += 2;
          if (sram)
            lat += hash_lat + 2 * sram_lat;
          else
            lat += hash_lat + hash_c.access(am.hash_d(static_cast<uint32_t>(e.ref)), am.d_entry_bytes) +
                   hash_c.access(am.hash_t(static_cast<uint32_t>(e.u64)), 4);
          break;
        case EventKind::RestartFetch:
          ++k.restart_nodes;
          lat += nodes.access(am.node(e.ref), kNodeBytes);
          break;
        case EventKind::ParentStep:
          ++k.parent_steps;
          lat += nodes.access(am.parent_link(e.ref), 4);
          last_parent = static_cast<NodeRef>(static_cast<uint32_t>(e.u64));
          break;
        case EventKind::StackOp:
          depth = static_cast<uint32_t>(e.ref);
          if (e.a) {
            ++k.stack_pushes;
            max_depth = std::max(max_depth, depth);
            if (depth > onchip) ++k.stack_spill_writes;  // written behind the ray, off its path
          } else {
            ++k.stack_pops;
            if (depth + 1 > onchip) {
              ++k.stack_spill_reads;
              lat += stack_c.access(am.stack_entry(0, depth), am.stack_entry_bytes);
            }
          }
          break;
        case EventKind::TMaskCull:
          ++k.tmask_culls;
          k.tmask_culled_levels += static_cast<uint64_t>(__builtin_popcountll(e.u64));
          break;
        default:
          throw UserError(fmt::format("ray {}: event kind {} is not a trace event", k.rays, e.kind));
      }
    }
    ++k.rays;
    if (rec.prim != kNoHit) ++k.rays_hit;
    if (rec.status != 0) ++k.rays_bad_status;
    k.max_stack = std::max(k.max_stack, max_depth);
    k.stack_sum += max_depth;
    sum_latency += lat;
    max_latency = std::max(max_latency, lat);
    min_latency = std::min(min_latency, lat);
    if (per_ray_) per_ray_->push_back({rec.pixel, lat, visits, lookups});
    if (options_.progress && (k.rays & 4095) == 0) {
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last_progress).count() >= options_.progress_every_s) {
        last_progress = now;
        options_.progress(k.rays, total, std::chrono::duration<double>(now - t0).count());
      }
    }
  }
  const double cpu = thread_cpu_seconds() - cpu0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // The bounds; the largest is the answer.
  const uint64_t slots = cfg[P::unit_ray_slots];
  const uint64_t miss_bytes = nodes.miss_bytes + leaves.miss_bytes + tris.miss_bytes + hash.miss_bytes + stack.miss_bytes;
  const std::vector<std::pair<std::string, uint64_t>> bounds = {
      {"latency", (sum_latency + slots - 1) / slots},
      {"box_test", k.node_fetches * cfg[P::box_issue_interval]},
      {"tri_test", k.tri_tests * cfg[P::tri_issue_interval]},
      {"hash_lookup", k.hash_lookups * cfg[P::hash_issue_interval]},
      {"memory", (miss_bytes + cfg[P::memory_bytes_per_cycle] - 1) / cfg[P::memory_bytes_per_cycle]},
      {"dispatcher", (k.rays + cfg[P::dispatcher_rays_per_cycle] - 1) / cfg[P::dispatcher_rays_per_cycle]},
  };
  uint64_t cycles = 0;
  std::string binding;
  nlohmann::json bj = nlohmann::json::object();
  for (const auto& [n, v] : bounds) {
    bj[n] = v;
    if (v > cycles) {
      cycles = v;
      binding = n;
    }
  }
  const double rays = double(std::max<uint64_t>(1, k.rays));
  nlohmann::json j;
  j["model"] = name();
  j["rays"] = k.rays;
  j["cycles"] = cycles;
  j["cycles_per_ray"] = double(cycles) / rays;
  j["rays_per_cycle"] = cycles ? double(k.rays) / double(cycles) : 0.0;
  j["bounds"] = bj;
  j["binding_bound"] = binding;
  j["ray_latency"] = {{"mean", double(sum_latency) / rays}, {"max", max_latency}, {"min", k.rays ? min_latency : 0}};
  j["traversal"] = {{"node_fetches", k.node_fetches}, {"leaves", k.leaves},         {"node_visits", k.nodes_visited()},
                    {"box_tests", 2 * k.node_fetches}, {"triangle_tests", k.tri_tests}, {"descends", k.descends},
                    {"rays_hit", k.rays_hit},          {"rays_bad_status", k.rays_bad_status},
                    {"tmask_culls", k.tmask_culls},    {"tmask_culled_levels", k.tmask_culled_levels},
                    {"stack", {{"pushes", k.stack_pushes}, {"pops", k.stack_pops}, {"max_entries", k.max_stack},
                               {"spill_writes", k.stack_spill_writes}, {"spill_reads", k.stack_spill_reads},
                               {"mean_max_entries", double(k.stack_sum) / rays}}}};
  j["lookups"] = {{"hash", k.by_source[int(Source::Hash)]},
                  {"postponed", k.by_source[int(Source::Postponed)]},
                  {"uncle", k.by_source[int(Source::Uncle)]},
                  {"grand_uncle", k.by_source[int(Source::GrandUncle)]},
                  {"restart_nodes", k.restart_nodes},
                  {"restarts", k.by_source[int(Source::Restart)]},
                  {"parent_steps", k.parent_steps},
                  {"parent_climbs", k.by_source[int(Source::Parent)]},
                  {"stack_pops", k.by_source[int(Source::Stack)]}};
  j["backtracks"] = {{"0", k.backtracks[0]}, {"1", k.backtracks[1]}, {"2", k.backtracks[2]}, {"3+", k.backtracks[3]}};
  j["memory"] = {{"nodes", nodes.to_json()}, {"leaves", leaves.to_json()}, {"triangles", tris.to_json()},
                 {"hash", hash.to_json()},   {"stack", stack.to_json()},   {"hash_reads", hash_reads},
                 {"hash_placement", sram ? "sram" : "memory"}};
  StateBits sb = state_bits(t.method, t.blocks, w.trail, w.address, k.max_stack);
  for (auto& r : sb.regs)
    if (r.first == "key") r.second = w.key;
  j["state_bits_per_ray"] = sb.to_json();
  if (t.method == Method::Stack) j["state_bits_per_ray"]["stack_onchip"] = onchip * w.address;
  j["registers"] = w.to_json();
  j["sim_seconds"] = secs;
  j["sim_cpu_seconds"] = cpu;
  j["node_visits_per_second"] = cpu > 0 ? double(k.nodes_visited()) / cpu : 0.0;
  j["config"] = cfg.to_json();
  add_cost_report(j, t, w, cfg, slot_choice, true);
  return j;
}

}  // namespace ts::rtl
