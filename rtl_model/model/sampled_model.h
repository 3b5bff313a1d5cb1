#pragma once
// The sampled model (after SMARTS, Wunderlich et al. 2003): the cycle model
// on a systematic sample of units of U consecutive rays, each preceded by W
// rays of detailed warm-up (they fill the slots and warm the caches and are
// not measured). A unit's cycles are the difference of two snapshots: the
// cycle model run over W+U rays minus the same model over the W rays alone.
// The rays between units are not simulated in detail (they are
// fast-forwarded: only the units' neighbourhoods are read from the trace).
// The estimate is a ratio estimator (Cochran, Sampling Techniques, ch. 6):
// cycles per event, measured on the units, times the events of the whole
// trace (known from its index without reading it), per ray. Cycles per event
// varies far less from unit to unit than cycles per ray does, since the
// events are the work. The 95% confidence interval comes from Student's t on
// the residuals y - R x; with a target error E it doubles the
// number of units (new ones half way between the old) until the interval's
// relative half-width is below E, or every ray is in a unit (then it says so).
#include <memory>

#include "rtl_model/model/model.h"
#include "traces/trace.h"

namespace ts::rtl {

/// Random access to the rays of a trace, for sampling.
class RayStore {
 public:
  virtual ~RayStore() = default;
  virtual uint64_t size() const = 0;
  /// Events of all rays: known without reading the rays (the trace's index).
  virtual uint64_t total_events() const = 0;
  /// A source over rays [begin, end).
  virtual std::unique_ptr<RaySource> range(uint64_t begin, uint64_t end) const = 0;
};

/// Over a trace file: chunks read (and checked) only where a unit needs them.
std::unique_ptr<RayStore> trace_ray_store(const TraceReader& reader);
/// Over rays held in memory (copied from a source).
std::unique_ptr<RayStore> memory_ray_store(RaySource& source);

struct SampleOptions {
  uint32_t unit_rays = 256;      ///< U: rays measured per unit
  uint32_t warmup_rays = 256;    ///< W: detailed warm-up rays before each unit
  uint32_t units = 16;           ///< starting number of units
  double target_error = 0;       ///< relative half-width at 95% to reach; 0: take `units` once
  uint64_t seed = 1;             ///< phase of the systematic sample
};

class SampledModel final : public Model {
 public:
  SampledModel(const RunOptions& run, const SampleOptions& sample, const RayStore* store = nullptr)
      : run_(run), opt_(sample), store_(store) {}
  const char* name() const override { return "sampled"; }
  /// With a RayStore given at construction, `source` is not read.
  nlohmann::json run(RaySource& source, const TraceHeader& header, const Config& config) override;

 private:
  RunOptions run_;
  SampleOptions opt_;
  const RayStore* store_;
};

/// Two-sided 97.5% quantile of Student's t with `dof` degrees of freedom.
double student_t975(uint64_t dof);

}  // namespace ts::rtl
