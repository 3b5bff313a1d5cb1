#pragma once
// The cycle-level model: builds the Unit for the trace and configuration,
// runs it, and reports. Its JSON holds: model, rays, cycles, cycles_per_ray,
// rays_per_cycle, ray_latency, rays_in_flight, units (busy and stall cycles,
// stalls by cause, per unit), lookups, backtracks by distance, traversal,
// memory (bytes and hit rates per table), state_bits_per_ray, registers
// (widths and why), address_map, sim_seconds, node_visits_per_second, host,
// config (the full configuration used) and stat_units (unit and help of
// every statistic).
#include "rtl_model/model/model.h"

namespace ts::rtl {

class CycleModel final : public Model {
 public:
  explicit CycleModel(const RunOptions& options = {}) : options_(options) {}
  const char* name() const override { return "cycle"; }
  nlohmann::json run(RaySource& source, const TraceHeader& header, const Config& config) override;

 private:
  RunOptions options_;
};

}  // namespace ts::rtl
