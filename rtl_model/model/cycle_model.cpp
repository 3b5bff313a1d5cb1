#include "rtl_model/model/cycle_model.h"

#include <chrono>
#include <ctime>
#include <memory>

#include "golden/stats.h"
#include "rtl_model/cost/cost.h"
#include "rtl_model/stats/json_printer.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

namespace {
// CPU time of the calling thread: the model runs on one core, and wall time
// on a loaded machine would measure the other jobs too.
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
}  // namespace

nlohmann::json CycleModel::run(RaySource& source, const TraceHeader& header, const Config& given) {
  const TraceInfo t = trace_info(header);
  const RegisterWidths w = size_registers(t, given);
  // The slots: unit.ray_slots, or what fits in unit.state_budget_bits.
  const SlotChoice slots = choose_slots(t, w, given);
  const Config config = with_slots(given, slots);
  const uint64_t sram_bytes = check_hash_sram(t, config);

  // On the heap, not the stack: the stack's start moves within a page from
  // process to process, and with the unit's hot fields (queues, the progress
  // counter) on the stack, some processes ran bench_rtl's restart and parent
  // 25-60% slower (0.24-0.30 s against 0.19 s). With address randomization
  // off it followed the size of the environment, so the stack's offset: most
  // likely 4K aliasing against other hot data. On the heap, parent ran in
  // 0.185-0.22 s at each of 256 stack offsets 16 bytes apart.
  auto unit_ptr = std::make_unique<Unit>(config, t, w, source);
  Unit& unit = *unit_ptr;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  const uint64_t cycles = unit.run(options_);
  const double cpu = thread_cpu_seconds() - cpu0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const CheckCounts& k = unit.counts();
  StatSet st;
  st.add("rays", k.rays, "rays", "rays replayed");
  st.add("cycles", cycles, "cycles", "cycles from the first ray's load to the last ray's retire");
  st.add_real("cycles_per_ray", ratio(double(cycles), double(k.rays)), "cycles/ray", "cycles / rays (throughput)");
  st.add_real("rays_per_cycle", ratio(double(k.rays), double(cycles)), "rays/cycle", "rays / cycles");
  unit.report(st);
  st.add_real("sim_seconds", secs, "s", "host seconds the simulation took");
  st.add_real("sim_cpu_seconds", cpu, "s", "CPU seconds of the simulating thread (what one core spent)");
  st.add_real("node_visits_per_second", ratio(double(k.nodes_visited()), cpu), "visits/s",
              "simulated node visits per CPU second of one core (sim_cpu_seconds: a loaded machine does not lower it)");
  st.add("host.cycles_operated", unit.cycles_operated(), "cycles",
         "cycles in which the components were operated (the rest were skipped)");

  nlohmann::json j = stats_to_json(st);
  j["model"] = name();
  j["config"] = config.to_json();
  j["registers"] = w.to_json();
  j["address_map"] = unit.address_map().to_json();

  // Per-ray state: the golden model's accounting, with the widths the unit is
  // built with (the trail width stands for the depth: trail and tmask bits,
  // and the level fields of the link registers).
  StateBits sb = state_bits(t.method, t.blocks, w.trail, w.address, k.max_stack);
  for (auto& r : sb.regs)
    if (r.first == "key") r.second = w.key;
  j["state_bits_per_ray"] = sb.to_json();
  if (t.method == Method::Stack) {
    const uint64_t onchip = config[P::stack_onchip_entries];
    j["state_bits_per_ray"]["stack_onchip"] = onchip * w.address;
    j["stack"] = {{"entries_used", k.max_stack}, {"onchip_entries", onchip}, {"entry_bits", w.address}};
  }
  if (t.method == Method::Hash)
    j["hash_tables"] = {{"placement", config.choice(P::hash_placement)}, {"onchip_bytes_needed", sram_bytes},
                        {"d_entries", t.d_size}, {"t_entries", t.t_size}};
  j["stat_units"] = stat_units_json(st);
  add_cost_report(j, t, w, config, slots, true);
  return j;
}

}  // namespace ts::rtl
