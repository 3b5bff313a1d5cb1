#pragma once
// The functional model: the counts of every event of the trace, with fixed
// latencies and no contention. Each access is looked up in functional caches
// (the same shapes as the cycle model's, in ray order, without timing) and
// costs the hit latency, or the hit latency plus memory.latency on a miss.
// A ray's latency is the sum of its operations' latencies, one after
// another; the unit's cycles are the largest of the bounds
//   latency:    sum of ray latencies / unit.ray_slots
//   box, tri, hash units: operations x issue_interval
//   memory:     bytes of missed lines / memory.bytes_per_cycle
//   dispatcher: rays / dispatcher.rays_per_cycle
// so it is fast and honest about what it leaves out (queueing, the overlap
// of rays beyond the slot count, bank and port conflicts). Its counts
// (traversal, lookups, backtracks) equal the cycle model's; only the timing
// differs. The sampled model uses it to fast-forward.
#include "rtl_model/model/model.h"

namespace ts::rtl {

/// Per-ray result of the functional model, for heat maps and sampling.
struct FunctionalRay {
  uint32_t pixel = 0;
  uint64_t latency = 0;      ///< cycles, operations one after another
  uint32_t node_visits = 0;  ///< inner node fetches and leaves
  uint32_t hash_lookups = 0;
};

class FunctionalModel final : public Model {
 public:
  explicit FunctionalModel(const RunOptions& options = {}) : options_(options) {}
  const char* name() const override { return "functional"; }
  nlohmann::json run(RaySource& source, const TraceHeader& header, const Config& config) override;
  /// When set, run() appends one entry per ray.
  void record_rays(std::vector<FunctionalRay>* out) { per_ray_ = out; }

 private:
  RunOptions options_;
  std::vector<FunctionalRay>* per_ray_ = nullptr;
};

}  // namespace ts::rtl
