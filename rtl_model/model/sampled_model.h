#pragma once
// The sampled model (after SMARTS, Wunderlich et al. 2003): the cycle model
// on a stratified random sample of units of U consecutive rays, each run in
// detail with W warm-up rays before it (they fill the slots and queues and
// are not measured), after F rays before those have warmed the caches
// functionally (model/warm.h), and at most T tail rays after it (so its last
// rays finish among others, not in an emptying unit). A unit's cycles follow
// from Little's law: the sum of its rays' latencies over the mean rays in
// flight. The rays between units are not simulated: their events are not
// even decoded; what the trace's index says of each chunk (its events, its
// compressed bytes, where its rays lie in the image) plans the sample and
// carries the estimate to them. The last place of the grid, which holds the
// final drain, is always measured and counted as it is. The other places
// are ordered band by band over the image (column bands as wide as a place,
// serpentine) and cut into equal strata, one unit drawn at random in each:
// a stratum is a compact patch of the image, and cost per event varies
// smoothly over the image.
//
// The estimate is a regression estimator (Cochran, Sampling Techniques, 7.1):
// a unit's cycles fitted on an intercept, its events and its compressed
// bytes, applied to the pool's totals (regression_estimate below; with few
// units the ratio to events). Its 95% interval: Student's t on the
// differences of neighbouring strata's residuals (Cochran 8.7). A unit's
// edges bias it (its first rays start in an empty table, its last ones end
// in an emptying one); bias probes, units run again with twice the warm-up
// and a tail that lasts until their rays are done, measure that bias; the
// estimate is corrected by it and its uncertainty joins the interval. With a
// target error E the sample grows (each stratum split into parts) until the
// interval's relative half-width is below E. A sample whose detailed runs
// would simulate as many rays as the trace holds is no cheaper than the
// cycle model, which then runs on every ray instead and is exact (no false
// zero: such a sample still carried the bias of its units' edges).
// Units are independent runs: measure_units runs them on a pool of threads,
// and the answer is the same for any number.
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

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
  /// Events of rays [begin, end).
  virtual uint64_t events_in(uint64_t begin, uint64_t end) const = 0;
  /// Calls f with the events of each ray of [begin, end), in order, without
  /// copying them.
  virtual void visit(uint64_t begin, uint64_t end, const std::function<void(std::span<const Event>)>& f) const = 0;
  /// A source over rays [begin, end).
  virtual std::unique_ptr<RaySource> range(uint64_t begin, uint64_t end) const = 0;
  /// The compressed bytes of rays [begin, end): each chunk's compressed
  /// size shared out among its rays, so the sum over every range is the
  /// file's. Negative where the store has none (rays in memory). A control
  /// variate the trace's index gives for every ray without reading it:
  /// rays that cost more cycles per event are those whose events compress
  /// less (they visit more distinct nodes, which miss in the caches).
  virtual double compressed_bytes_in(uint64_t begin, uint64_t end) const {
    (void)begin;
    (void)end;
    return -1;
  }
  /// The first ray after the chunk that holds `ray`, where the store reads
  /// rays in chunks (a trace file); `ray` itself where it holds them all.
  virtual uint64_t chunk_end(uint64_t ray) const { return ray; }
  /// A store over the same rays for one more thread. Contract: a store is
  /// used by one thread at a time (a trace store keeps the chunks it read
  /// last), so each worker of the sampled model reads through its own fork;
  /// the fork must not outlive this store.
  virtual std::unique_ptr<RayStore> fork() const = 0;
  /// Calls f with the records of all rays, in order, a run at a time (first
  /// ray of the run, its records): their pixels and event counts, for
  /// planning the sample. Over a trace file only the records are decoded,
  /// not the events.
  virtual void records(const std::function<void(uint64_t, std::span<const RayRecord>)>& f) const = 0;

  /// Where the rays of each place (rays [p*U, p*U+U), the last place to the
  /// end) lie in an image `width` wide: sums of their pixel columns and rows
  /// over `rays` rays, and the columns they span.
  struct PlacePixels {
    double x_sum = 0, y_sum = 0, rays = 0;
    uint32_t x_min = UINT32_MAX, x_max = 0;
  };
  /// From the ray records (exact); a trace of format version 2 whose chunks
  /// are no longer than a place answers from its index without reading a
  /// chunk (a place across chunks takes their columns, and their sums in
  /// proportion to its rays in each).
  virtual std::vector<PlacePixels> place_pixels(uint64_t unit_rays, uint64_t places, uint32_t width) const;
};

/// Over a trace file: chunks read (and checked) only where a unit needs them.
std::unique_ptr<RayStore> trace_ray_store(const TraceReader& reader);
/// Over rays held in memory (copied from a source).
std::unique_ptr<RayStore> memory_ray_store(RaySource& source);

struct SampleOptions {
  uint32_t unit_rays = 2048;     ///< U: rays measured per unit
  uint32_t warmup_rays = 256;    ///< W: detailed warm-up rays before each unit
  /// T: the most detailed rays after each unit, so that its rays end among
  /// others; the tail ends sooner when every ray of the unit is done.
  uint32_t tail_rays = 64;
  uint32_t warm_rays = 1024;     ///< F: rays before the warm-up that only warm the caches (functional warming)
  uint32_t units = 16;           ///< starting number of units
  double target_error = 0;       ///< relative half-width at 95% to reach; 0: take `units` once
  uint64_t seed = 1;             ///< seed of the random place in each stratum
  /// How places are ordered before the ordering is cut into strata:
  /// "image" band by band over the image by each place's mean pixel, in
  /// column bands as wide as a place (strata are compact patches of the
  /// image, where rays cost alike); "trace" in trace order.
  std::string order = "image";
  /// One unit in this many (and at least 4) is run again with twice the
  /// detailed warm-up and a tail that lasts until its rays are done: the
  /// mean difference is the bias that a unit's edges (its warm-up, its tail)
  /// give, which the estimate is corrected by and whose uncertainty the
  /// interval holds. 0: no such runs (the interval then leaves the bias out).
  uint32_t bias_probe_every = 16;
  /// Units simulated at once, each on its own thread (0: all cores). The
  /// units, their seeds and every number but the timings are the same for
  /// any count: each unit is its own detailed run, and the results are
  /// combined in the sample's order, not in the order they finish.
  unsigned threads = 1;
};

/// What the detailed run of one unit measured.
struct UnitMeasure {
  uint64_t place = 0;
  uint64_t warmup_rays = 0;  ///< the detailed warm-up it ran with
  uint64_t tail_rays = 0;    ///< the tail rays it ran with
  double cycles = 0;  ///< y: its rays' latencies over the mean rays in flight (Little's law); the last place: its cycles to the end
  double events = 0;  ///< x: its rays' events
  double compressed_bytes = -1;  ///< RayStore::compressed_bytes_in of its rays (negative: none)
  uint64_t rays = 0;  ///< its rays (U; the last place also those left over)
  uint64_t rays_detailed = 0, rays_warmed = 0;
};

/// The places of a trace of `rays` rays in units of `unit_rays`: place p
/// covers rays [p*U, p*U+U), the last one also the rays left over.
inline uint64_t place_count(uint64_t rays, uint64_t unit_rays) { return rays / unit_rays > 1 ? rays / unit_rays : 1; }

/// A unit's cycles by Little's law: the latencies of rays [first, end) of
/// `timings` over the mean rays in flight while they were loaded (from the
/// dispatch of `first` to that of `end`, so `end` must have a timing too);
/// `slots` when no ray was loaded in between.
double little_cycles(std::span<const RayTiming> timings, uint64_t first, uint64_t end, uint64_t slots);

/// The order in which the places the sample is drawn from (every place
/// but the last) are cut into strata, and where each place lies in the image.
struct SamplePlan {
  uint64_t places = 1;               ///< place_count(rays, unit_rays)
  std::vector<uint64_t> order;       ///< rank -> place; the last place is not in it (when places > 1)
  uint64_t bands = 1;                ///< column bands of image order (1: trace order)
  std::vector<RayStore::PlacePixels> pixels;  ///< per place; empty sums when not planned by image
};
/// Plans by `opt.order` from the store's ray records or index, without
/// reading an event.
SamplePlan plan_sample(const RayStore& store, const TraceHeader& header, const SampleOptions& opt);

/// Measures each of `places` on its own, as the sampled model measures a
/// unit (functional warming, detailed warm-up, the unit, its tail), on
/// `opt.threads` threads; the results in the order of `places`, the same
/// for any thread count. Adds the CPU seconds of the threads it started to
/// `cpu_seconds` (the calling thread works too; its time is the caller's to
/// count). `progress` (may be empty) is called on the calling thread with
/// the units done so far.
std::vector<UnitMeasure> measure_places(const RayStore& store, const TraceHeader& header, const Config& config,
                                        const SampleOptions& opt, std::span<const uint64_t> places,
                                        double& cpu_seconds, const std::function<void(uint64_t)>& progress = {});
/// How one unit is run: its place, its detailed warm-up, and the most tail
/// rays after it (the tail ends sooner when every ray of the unit is done).
struct UnitRun {
  uint64_t place = 0, warmup_rays = 0, tail_rays = 0;
  /// Run right after the run before it, on the same thread: it reads the
  /// same chunks (a bias probe after its unit), which are then decoded once.
  bool after_previous = false;
};
/// The same, each unit run as `runs` says.
std::vector<UnitMeasure> measure_units(const RayStore& store, const TraceHeader& header, const Config& config,
                                       const SampleOptions& opt, std::span<const UnitRun> runs, double& cpu_seconds,
                                       const std::function<void(uint64_t)>& progress = {});

/// The regression estimator of the pool's total cycles from a stratified
/// sample of one unit per stratum (Cochran, Sampling Techniques, 7.1 and
/// 8.7): y (cycles) on an intercept and the auxiliaries (events, and the
/// compressed bytes when the store has them), fitted on the sample, and
/// applied to the pool's known totals. The variance comes from the
/// differences of the residuals of neighbouring strata (in rank order), with
/// the degrees of freedom the fit used taken off.
struct RegressionEstimate {
  std::string method;    ///< "regression", or "ratio" (to events) with fewer than kMinRegressionUnits units
  double total = 0;      ///< estimated cycles of the pool
  double se = 0;         ///< its standard error (with the finite population correction)
  uint64_t dof = 0;      ///< degrees of freedom of `se`
  std::vector<std::string> auxiliaries;  ///< the auxiliaries used, in the order of `slope`
  double intercept = 0;  ///< cycles per unit at zero auxiliaries
  std::vector<double> slope;             ///< cycles per auxiliary unit
};
/// The fewest units the regression is fitted on; fewer take the ratio of
/// cycles to events (no intercept, one slope).
inline constexpr std::size_t kMinRegressionUnits = 16;
/// `units` in stratum (rank) order, from a pool of `pool` places whose
/// events total `pool_events` and compressed bytes `pool_compressed`
/// (negative: not known, the events alone are used). An auxiliary is left
/// out where it adds nothing the others do not (collinear on the sample).
RegressionEstimate regression_estimate(std::span<const UnitMeasure> units, uint64_t pool, double pool_events,
                                       double pool_compressed);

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
