#include "rtl_model/model/sampled_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <memory>

#include "core/error.h"
#include "rtl_model/model/cycle_model.h"
#include "rtl_model/source/trace_source.h"

namespace ts::rtl {

namespace {

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// Rays of a trace, chunk by chunk: only the chunks a unit lies in are read,
// and the last few are kept, since a unit's warm-up, measured rays and event
// count read the same chunks three times.
class TraceStore final : public RayStore {
 public:
  explicit TraceStore(const TraceReader& r) : r_(r) {}
  uint64_t size() const override { return r_.header().ray_count; }
  uint64_t total_events() const override { return r_.event_count(); }
  std::unique_ptr<RaySource> range(uint64_t b, uint64_t e) const override;
  /// The chunk holding `ray`.
  std::shared_ptr<const TraceChunk> chunk_of(uint64_t ray) const {
    std::size_t lo = 0, hi = r_.chunk_count();
    while (hi - lo > 1) {  // chunks are in ray order
      const std::size_t mid = (lo + hi) / 2;
      if (r_.chunk_info(mid).first_ray <= ray) lo = mid;
      else hi = mid;
    }
    for (const auto& [i, c] : cache_)
      if (i == lo) return c;
    auto c = std::make_shared<TraceChunk>();
    r_.read_chunk(lo, *c);
    if (cache_.size() >= 4) cache_.erase(cache_.begin());
    cache_.push_back({lo, c});
    return c;
  }

 private:
  const TraceReader& r_;
  mutable std::vector<std::pair<std::size_t, std::shared_ptr<const TraceChunk>>> cache_;
};

class TraceRangeSource final : public RaySource {
 public:
  TraceRangeSource(const TraceStore& s, uint64_t begin, uint64_t end) : s_(s), next_(begin), end_(end) {}
  bool next(RayRecord& rec, std::vector<Event>& events) override {
    if (next_ >= end_) return false;
    if (!chunk_ || next_ < chunk_->first_ray || next_ >= chunk_->first_ray + chunk_->rays.size())
      chunk_ = s_.chunk_of(next_);
    const std::size_t i = next_ - chunk_->first_ray;
    rec = chunk_->rays[i];
    const auto evs = chunk_->events_of(i);
    events.assign(evs.begin(), evs.end());
    ++next_;
    return true;
  }
  uint64_t size_hint() const override { return end_ > next_ ? end_ - next_ : 0; }

 private:
  const TraceStore& s_;
  uint64_t next_, end_;
  std::shared_ptr<const TraceChunk> chunk_;
};

std::unique_ptr<RaySource> TraceStore::range(uint64_t b, uint64_t e) const {
  return std::make_unique<TraceRangeSource>(*this, b, e);
}

class MemoryStore final : public RayStore {
 public:
  explicit MemoryStore(RaySource& src) {
    RayRecord rec;
    std::vector<Event> ev;
    while (src.next(rec, ev)) {
      recs_.push_back(rec);
      events_.insert(events_.end(), ev.begin(), ev.begin() + rec.event_count);
      offsets_.push_back(events_.size());
    }
  }
  uint64_t size() const override { return recs_.size(); }
  uint64_t total_events() const override { return events_.size(); }
  std::unique_ptr<RaySource> range(uint64_t b, uint64_t e) const override {
    auto m = std::make_unique<MemoryRaySource>();
    for (uint64_t i = b; i < e && i < recs_.size(); ++i)
      m->add(recs_[i], {events_.data() + offsets_[i], events_.data() + offsets_[i + 1]});
    return m;
  }

 private:
  std::vector<RayRecord> recs_;
  std::vector<Event> events_;
  std::vector<uint64_t> offsets_{0};
};

}  // namespace

std::unique_ptr<RayStore> trace_ray_store(const TraceReader& reader) { return std::make_unique<TraceStore>(reader); }
std::unique_ptr<RayStore> memory_ray_store(RaySource& source) { return std::make_unique<MemoryStore>(source); }

double student_t975(uint64_t dof) {
  // Exact table for small dof, then the Cornish-Fisher expansion.
  static const double table[] = {0,      12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                 2.201,  2.179,  2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080,
                                 2.074,  2.069,  2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof == 0) return INFINITY;
  if (dof <= 30) return table[dof];
  const double z = 1.959964, n = double(dof);
  return z + (z * z * z + z) / (4 * n) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * n * n);
}

nlohmann::json SampledModel::run(RaySource& source, const TraceHeader& header, const Config& config) {
  if (opt_.unit_rays == 0) throw UserError("sampled model: --unit-rays must be at least 1");
  std::unique_ptr<RayStore> own;
  const RayStore* store = store_;
  if (!store) {
    own = memory_ray_store(source);
    store = own.get();
  }
  const uint64_t n = store->size();
  const uint64_t U = opt_.unit_rays, W = opt_.warmup_rays;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();

  // Positions of units on a grid of `slots` places of U rays; a unit at place
  // p covers rays [p*U, p*U+U). The phase comes from the seed.
  const uint64_t places = std::max<uint64_t>(1, n / U);
  struct UnitResult {
    double cycles = 0;  // y: cycles of the unit's rays
    double events = 0;  // x: their events
  };
  std::map<uint64_t, UnitResult> unit_cpr;  // place -> result
  uint64_t detailed = 0;
  CycleModel cycle;  // no progress lines per unit
  auto measure = [&](uint64_t place) {
    const uint64_t b = place * U, e = std::min(n, b + U);
    const uint64_t wb = b >= W ? b - W : 0;
    uint64_t warm_cycles = 0;
    if (wb < b) {
      auto ws = store->range(wb, b);
      warm_cycles = cycle.run(*ws, header, config).at("cycles").get<uint64_t>();
    }
    auto all = store->range(wb, e);
    const uint64_t total = cycle.run(*all, header, config).at("cycles").get<uint64_t>();
    detailed += (b - wb) * 2 + (e - b);
    uint64_t events = 0;
    {
      auto us = store->range(b, e);
      RayRecord rec;
      std::vector<Event> ev;
      while (us->next(rec, ev)) events += rec.event_count;
    }
    unit_cpr[place] = {double(total - std::min(total, warm_cycles)), double(events)};
  };
  // Systematic sample: `units` places spaced evenly from an offset drawn
  // from the seed. Doubling the count keeps every old place (they are the
  // even ones of the finer grid), so a target error only adds units.
  uint64_t units = std::min<uint64_t>(std::max<uint32_t>(2, opt_.units), places);
  const uint64_t phase_bits = (opt_.seed * 0x9e3779b97f4a7c15ull) >> 11;  // 53 bits
  const double offset = double(phase_bits) / double(1ull << 53) * double(places) / double(units);
  auto place_of = [&](uint64_t i, uint64_t count) {
    const double at = std::fmod(offset + double(i) * double(places) / double(count), double(places));
    return std::min<uint64_t>(places - 1, static_cast<uint64_t>(at));
  };
  double mean = 0, half = INFINITY, rel = INFINITY;
  bool whole = false;
  std::string note;
  for (;;) {
    for (uint64_t i = 0; i < units; ++i) {
      const uint64_t p = place_of(i, units);
      if (!unit_cpr.count(p)) measure(p);
    }
    const uint64_t m = unit_cpr.size();
    double sy = 0, sx = 0;
    for (const auto& [p, r] : unit_cpr) {
      sy += r.cycles;
      sx += r.events;
    }
    const double events_per_ray = double(store->total_events()) / double(std::max<uint64_t>(1, n));
    const double R = sx > 0 ? sy / sx : 0.0;  // cycles per event
    mean = R * events_per_ray;                // cycles per ray
    double var = 0;
    for (const auto& [p, r] : unit_cpr) var += (r.cycles - R * r.events) * (r.cycles - R * r.events);
    var = m > 1 ? var / double(m - 1) : INFINITY;
    const double xbar = sx / double(m);
    // Finite population correction: the sample is part of `places` units.
    const double fpc = places > 1 ? std::max(0.0, 1.0 - double(m) / double(places)) : 0.0;
    const double se_R = xbar > 0 ? std::sqrt(var * fpc / double(m)) / xbar : INFINITY;
    half = student_t975(m - 1) * se_R * events_per_ray;
    rel = mean > 0 ? half / mean : INFINITY;
    whole = m >= places;
    if (run_.progress) run_.progress(m * U, places * U, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (opt_.target_error <= 0 || rel <= opt_.target_error || whole) break;
    units = std::min<uint64_t>(units * 2, places);
  }
  if (whole) note = "every unit of the trace was simulated in detail: the estimate has no sampling error";
  else if (opt_.target_error > 0 && rel > opt_.target_error) note = "target error not reached";
  else if (unit_cpr.size() < 8) note = "fewer than 8 units: the interval rests on a small sample";
  const double cpu = thread_cpu_seconds() - cpu0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  nlohmann::json j;
  j["model"] = name();
  j["rays"] = n;
  j["cycles_per_ray"] = mean;
  j["cycles"] = mean * double(n);
  j["rays_per_cycle"] = mean > 0 ? 1.0 / mean : 0.0;
  j["confidence"] = 0.95;
  j["half_width"] = half;
  j["error_bound"] = rel;
  j["interval"] = {mean - half, mean + half};
  j["rays_detailed"] = detailed;
  j["units"] = unit_cpr.size();
  j["estimator"] = "ratio to events (cycles per event on the units x events per ray of the trace)";
  j["unit_rays"] = U;
  j["warmup_rays"] = W;
  j["target_error"] = opt_.target_error;
  j["seed"] = opt_.seed;
  if (!note.empty()) j["note"] = note;
  j["sim_seconds"] = secs;
  j["sim_cpu_seconds"] = cpu;
  j["config"] = config.to_json();
  return j;
}

}  // namespace ts::rtl
