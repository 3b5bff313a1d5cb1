#include "rtl_model/model/sampled_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <set>
#include <memory>

#include "core/error.h"
#include "core/hash_view.h"  // mix64
#include "rtl_model/cost/cost.h"
#include "rtl_model/model/cycle_model.h"
#include "rtl_model/model/warm.h"
#include "rtl_model/source/trace_source.h"
#include "rtl_model/stats/json_printer.h"
#include "rtl_model/stats/stat_set.h"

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
  /// Its own chunk cache over the same reader (TraceReader::read_chunk may be
  /// called from several threads at once).
  std::unique_ptr<RayStore> fork() const override { return std::make_unique<TraceStore>(r_); }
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
    std::shared_ptr<TraceChunk> c;
    if (cache_.size() >= 8) {
      // Reuse the oldest chunk's buffers when no source holds it: decoding
      // into pages already mapped is most of what a unit's read costs.
      if (cache_.front().second.use_count() == 1) c = std::const_pointer_cast<TraceChunk>(cache_.front().second);
      cache_.erase(cache_.begin());
    }
    if (!c) c = std::make_shared<TraceChunk>();
    r_.read_chunk(lo, *c);
    cache_.push_back({lo, c});
    return c;
  }
  void visit(uint64_t b, uint64_t e, const std::function<void(std::span<const Event>)>& f) const override {
    for (uint64_t r = b; r < e;) {
      const auto c = chunk_of(r);
      const uint64_t end = std::min<uint64_t>(e, c->first_ray + c->rays.size());
      TS_ASSERT(end > r, fmt::format("ray {} lies past the trace's end", r));
      for (; r < end; ++r) f(c->events_of(r - c->first_ray));
    }
  }
  void records(const std::function<void(uint64_t, std::span<const RayRecord>)>& f) const override {
    std::vector<RayRecord> recs;
    for (std::size_t i = 0; i < r_.chunk_count(); ++i) {
      r_.read_chunk_rays(i, recs);
      f(r_.chunk_info(i).first_ray, recs);
    }
  }
  std::vector<PlacePixels> place_pixels(uint64_t U, uint64_t places, uint32_t width) const override {
    // The records are read when the index cannot say: a version-1 trace, or
    // chunks longer than a place (their columns would be the places').
    for (std::size_t i = 0; i < r_.chunk_count(); ++i)
      if (!r_.chunk_info(i).has_pixels || (r_.chunk_info(i).ray_count > U && i + 1 < r_.chunk_count()))
        return RayStore::place_pixels(U, places, width);
    std::vector<PlacePixels> out(places);
    if (width == 0 || places == 0) return out;
    for (std::size_t i = 0; i < r_.chunk_count(); ++i) {
      const TraceChunkInfo& c = r_.chunk_info(i);
      const uint64_t end = c.first_ray + c.ray_count;
      for (uint64_t p = std::min(places - 1, c.first_ray / U);; ++p) {
        const uint64_t pb = p * U, pe = p == places - 1 ? ~0ull : pb + U;
        const uint64_t lo = std::max(pb, c.first_ray), hi = std::min(pe, end);
        if (hi > lo) {
          const double share = double(hi - lo) / double(c.ray_count);
          PlacePixels& q = out[p];
          q.x_sum += share * double(c.x_sum);
          q.y_sum += share * double(c.y_sum);
          q.rays += double(hi - lo);
          q.x_min = std::min(q.x_min, c.x_min);
          q.x_max = std::max(q.x_max, c.x_max);
        }
        if (pe >= end || p == places - 1) break;
      }
    }
    return out;
  }
  uint64_t chunk_end(uint64_t ray) const override {
    std::size_t lo = 0, hi = r_.chunk_count();
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      if (r_.chunk_info(mid).first_ray <= ray) lo = mid;
      else hi = mid;
    }
    return lo < r_.chunk_count() ? r_.chunk_info(lo).first_ray + r_.chunk_info(lo).ray_count : ray;
  }
  double compressed_bytes_in(uint64_t b, uint64_t e) const override {
    // From the index alone: the chunks are in ray order.
    std::size_t lo = 0, hi = r_.chunk_count();
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      if (r_.chunk_info(mid).first_ray <= b) lo = mid;
      else hi = mid;
    }
    double sum = 0;
    for (std::size_t i = lo; i < r_.chunk_count() && r_.chunk_info(i).first_ray < e; ++i) {
      const TraceChunkInfo& c = r_.chunk_info(i);
      const uint64_t from = std::max(b, c.first_ray), to = std::min<uint64_t>(e, c.first_ray + c.ray_count);
      if (to > from) sum += double(c.compressed_bytes) * double(to - from) / double(c.ray_count);
    }
    return sum;
  }
  uint64_t events_in(uint64_t b, uint64_t e) const override {
    uint64_t sum = 0;
    for (uint64_t r = b; r < e;) {
      const auto c = chunk_of(r);
      const uint64_t end = std::min<uint64_t>(e, c->first_ray + c->rays.size());
      TS_ASSERT(end > r, fmt::format("ray {} lies past the trace's end", r));
      sum += c->offsets[end - c->first_ray] - c->offsets[r - c->first_ray];
      r = end;
    }
    return sum;
  }

 private:
  const TraceReader& r_;
  mutable std::vector<std::pair<std::size_t, std::shared_ptr<const TraceChunk>>> cache_;
};

class TraceRangeSource final : public RaySource {
 public:
  TraceRangeSource(const TraceStore& s, uint64_t begin, uint64_t end) : s_(s), next_(begin), end_(end) {}
  bool next(RayRecord& rec, std::vector<Event>& events) override { return next_copied(*this, rec, events); }
  /// No copy: the events stay in the store's chunk, which `keep` holds.
  bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                 std::vector<Event>&) override {
    if (next_ >= end_) return false;
    if (!chunk_ || next_ < chunk_->first_ray || next_ >= chunk_->first_ray + chunk_->rays.size())
      chunk_ = s_.chunk_of(next_);
    const std::size_t i = next_ - chunk_->first_ray;
    rec = chunk_->rays[i];
    events = chunk_->events_of(i);
    keep = chunk_;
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
  void visit(uint64_t b, uint64_t e, const std::function<void(std::span<const Event>)>& f) const override {
    for (uint64_t i = b; i < e && i < recs_.size(); ++i) f({events_.data() + offsets_[i], events_.data() + offsets_[i + 1]});
  }
  void records(const std::function<void(uint64_t, std::span<const RayRecord>)>& f) const override { f(0, recs_); }
  const RayRecord& record(uint64_t i) const { return recs_[i]; }
  std::span<const Event> events_of(uint64_t i) const {
    return {events_.data() + offsets_[i], events_.data() + offsets_[i + 1]};
  }
  uint64_t events_in(uint64_t b, uint64_t e) const override {
    e = std::min<uint64_t>(e, recs_.size());
    return b < e ? offsets_[e] - offsets_[b] : 0;
  }
  /// Nothing changes after construction, so every thread may read it:
  /// the fork only refers to it.
  std::unique_ptr<RayStore> fork() const override;
  /// Views into the store, no copy (a unit's run may be given a long range
  /// and read a small part of it).
  std::unique_ptr<RaySource> range(uint64_t b, uint64_t e) const override;

 private:
  std::vector<RayRecord> recs_;
  std::vector<Event> events_;
  std::vector<uint64_t> offsets_{0};
};

// A second name for a store that every thread may read at once.
class SharedStore final : public RayStore {
 public:
  explicit SharedStore(const RayStore& s) : s_(s) {}
  uint64_t size() const override { return s_.size(); }
  uint64_t total_events() const override { return s_.total_events(); }
  uint64_t events_in(uint64_t b, uint64_t e) const override { return s_.events_in(b, e); }
  double compressed_bytes_in(uint64_t b, uint64_t e) const override { return s_.compressed_bytes_in(b, e); }
  uint64_t chunk_end(uint64_t ray) const override { return s_.chunk_end(ray); }
  void visit(uint64_t b, uint64_t e, const std::function<void(std::span<const Event>)>& f) const override {
    s_.visit(b, e, f);
  }
  std::unique_ptr<RaySource> range(uint64_t b, uint64_t e) const override { return s_.range(b, e); }
  void records(const std::function<void(uint64_t, std::span<const RayRecord>)>& f) const override { s_.records(f); }
  std::unique_ptr<RayStore> fork() const override { return std::make_unique<SharedStore>(s_); }

 private:
  const RayStore& s_;
};

std::unique_ptr<RayStore> MemoryStore::fork() const { return std::make_unique<SharedStore>(*this); }

class MemoryRangeSource final : public RaySource {
 public:
  MemoryRangeSource(const MemoryStore& s, uint64_t b, uint64_t e) : s_(s), next_(b), end_(std::min(e, s.size())) {}
  bool next(RayRecord& rec, std::vector<Event>& events) override { return next_copied(*this, rec, events); }
  bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                 std::vector<Event>&) override {
    if (next_ >= end_) return false;
    rec = s_.record(next_);
    events = s_.events_of(next_);
    keep.reset();  // valid while the store lives
    ++next_;
    return true;
  }
  uint64_t size_hint() const override { return end_ > next_ ? end_ - next_ : 0; }

 private:
  const MemoryStore& s_;
  uint64_t next_, end_;
};

std::unique_ptr<RaySource> MemoryStore::range(uint64_t b, uint64_t e) const {
  return std::make_unique<MemoryRangeSource>(*this, b, e);
}

}  // namespace

std::vector<RayStore::PlacePixels> RayStore::place_pixels(uint64_t U, uint64_t places, uint32_t width) const {
  std::vector<PlacePixels> out(places);
  if (width == 0 || places == 0) return out;
  records([&](uint64_t first, std::span<const RayRecord> recs) {
    for (std::size_t i = 0; i < recs.size(); ++i) {
      PlacePixels& p = out[std::min(places - 1, (first + i) / U)];
      const uint32_t x = recs[i].pixel % width;
      p.x_sum += double(x);
      p.y_sum += double(recs[i].pixel / width);
      p.rays += 1;
      p.x_min = std::min(p.x_min, x);
      p.x_max = std::max(p.x_max, x);
    }
  });
  return out;
}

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

namespace {

// The rays of one unit's detailed run: its warm-up rays and its own, then
// tail rays until every ray of the unit is done (and at least until
// `min_end`), or the range given runs out (at most T tail rays for the
// sample's units). A tail that ends while the
// unit's longest rays still run leaves them to finish in a table that
// empties, faster than in the whole run: on conference 512x384 (warm-up 512
// rays) a tail of at most 64 rays read 0.09% lower than one that lasted until
// the unit's rays were done, 256 rays 0.01%; dragon did not move. Such a
// tail costs many rays where rays are long (340 a unit of 2048 on conference
// 6.3M), so the sample's units take a short one and the bias probes, whose
// tail lasts, measure what it costs in bias. The dispatcher asks for the
// next ray when it loads one, after every retire before it: whether the
// unit's rays are done is read off their timings.
class TailSource final : public RaySource {
 public:
  TailSource(std::unique_ptr<RaySource> rays, uint64_t unit_begin, uint64_t unit_end, uint64_t min_end,
             const std::vector<RayTiming>& timings)
      : rays_(std::move(rays)), pending_(unit_begin), unit_end_(unit_end), min_end_(min_end), timings_(timings) {}
  bool next(RayRecord& rec, std::vector<Event>& events) override { return next_copied(*this, rec, events); }
  bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                 std::vector<Event>& buf) override {
    if (given_ >= min_end_) {
      // A ray that has retired has its retire cycle set (it is at least 1).
      while (pending_ < unit_end_ && pending_ < timings_.size() && timings_[pending_].retire > 0) ++pending_;
      if (pending_ >= unit_end_) return false;
    }
    if (!rays_->next_view(rec, events, keep, buf)) return false;
    ++given_;
    return true;
  }
  uint64_t given() const { return given_; }

 private:
  std::unique_ptr<RaySource> rays_;
  uint64_t pending_, unit_end_, min_end_, given_ = 0;
  const std::vector<RayTiming>& timings_;
};

// The bias probes' tail: until the unit's rays are done (this only bounds
// the range the run reads from).
constexpr uint64_t kMaxTail = 1u << 20;

// One thread's detailed runs, one unit at a time. Each unit is one detailed
// run over its W warm-up rays, its U rays and at most T tail rays (fewer when
// its rays are done sooner; a probe's tail lasts until they are: TailSource),
// after the F rays before the warm-up have warmed the caches functionally.
// Its cycles come from Little's law: the cycles a stretch of rays takes is
// the sum of their latencies over the rays in flight, y = sum(retire -
// dispatch) / occupancy. (The difference of two runs' end times, W+U rays
// against W alone, is biased low: a long ray in the warm-up ends both runs
// and hides the unit's work; dispatch-to-dispatch intervals need a warm-up as
// long as the longest ray to see the slots it holds.) The last place holds
// the final drain, when the table empties: it is measured by its dispatch
// times, y = end - dispatch of its first ray.
class UnitRunner {
 public:
  UnitRunner(const RayStore& store, const TraceHeader& header, const Config& config, const SampleOptions& opt)
      : store_(store), header_(header), config_(config), opt_(opt),
        n_(store.size()), places_(place_count(n_, opt.unit_rays)),
        slots_(config[P::unit_ray_slots]), sram_(config.choice(P::hash_placement) == "sram") {
    cycle_opt_.ray_timings = &timings_;  // and no progress lines per unit
  }

  UnitMeasure measure(const UnitRun& run) {
    const uint64_t place = run.place, W = run.warmup_rays, T = std::max<uint64_t>(1, run.tail_rays);
    const uint64_t U = opt_.unit_rays, F = opt_.warm_rays;
    const uint64_t last = places_ - 1;
    const uint64_t b = place * U, e = place == last ? n_ : b + U;
    const uint64_t wb = b >= W ? b - W : 0;
    // Functional warming: the F rays before the warm-up touch the caches,
    // one ray after another. (Interleaving them as the slots run them was
    // tried: conference 512x384 read 0.05% higher with a warm-up of 256
    // rays, the same with 1024, and it cost 7% more host time.)
    uint64_t fb = wb >= F ? wb - F : 0;
    // Where the warming would start a chunk that nothing else reads, it
    // starts at the next chunk instead, as long as half its rays are left:
    // decoding was a fifth of the sampled model's time on dragon. With the
    // default chunks of 1024 rays a unit of 2048 starts a chunk, and 768
    // warming and 256 warm-up rays fill the one before it (conference
    // 512x384 read the same with 512 warming rays as with 2048).
    if (const uint64_t nb = store_.chunk_end(fb); nb > fb && nb <= wb && wb - nb >= F / 2) fb = nb;
    cycle_opt_.before_run = [&](MemorySystem& mem, const AddressMap& am) {
      store_.visit(fb, wb, [&](std::span<const Event> ev) { warm_ray(mem, am, sram_, ev); });
    };
    TailSource rays(store_.range(wb, place == last ? n_ : std::min(n_, e + T)), b - wb, e - wb, e - wb + 1,
                    timings_);
    const uint64_t end = CycleModel(cycle_opt_).run(rays, header_, config_).at("cycles").get<uint64_t>();
    const uint64_t re = wb + rays.given();
    if (timings_.size() != re - wb) TS_PANIC("sampled model: the detailed run retired a different number of rays");
    if (place != last && re < std::min(n_, e + 1)) TS_PANIC("sampled model: a unit's run ended before its first tail ray");
    UnitMeasure m;
    m.place = place;
    m.warmup_rays = W;
    m.tail_rays = place == last ? 0 : re - e;
    m.rays = e - b;
    m.rays_detailed = re - wb;
    m.rays_warmed = wb - fb;
    m.events = double(store_.events_in(b, e));
    m.compressed_bytes = store_.compressed_bytes_in(b, e);
    if (place == last) {
      m.cycles = double(end - std::min(end, timings_[b - wb].dispatch));
      return m;
    }
    m.cycles = little_cycles(timings_, b - wb, e - wb, slots_);
    return m;
  }

 private:
  const RayStore& store_;
  const TraceHeader& header_;
  const Config& config_;
  const SampleOptions& opt_;
  const uint64_t n_, places_, slots_;
  const bool sram_;
  std::vector<RayTiming> timings_;
  RunOptions cycle_opt_;
};

}  // namespace

double little_cycles(std::span<const RayTiming> timings, uint64_t first, uint64_t end, uint64_t slots) {
  TS_ASSERT(first < end && end < timings.size(), "a unit's rays and one ray after them must have timings");
  uint64_t lat = 0;
  for (uint64_t i = first; i < end; ++i) lat += timings[i].retire - timings[i].dispatch;
  // Rays in flight, on average, while the unit's rays were loaded: the
  // slot count when the table stays full, fewer when loading is the
  // limit (short rays, more slots than rays to fill them).
  const uint64_t w0 = timings[first].dispatch, w1 = timings[end].dispatch;
  double occupancy = double(slots);
  if (w1 > w0) {
    uint64_t busy = 0;
    for (const RayTiming& r : timings)
      if (r.dispatch < w1 && r.retire > w0) busy += std::min(r.retire, w1) - std::max(r.dispatch, w0);
    occupancy = std::max(1.0, double(busy) / double(w1 - w0));
  }
  return double(lat) / occupancy;
}

namespace {

unsigned thread_count(unsigned asked) {
  return asked ? asked : std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

std::vector<UnitMeasure> measure_places(const RayStore& store, const TraceHeader& header, const Config& config,
                                        const SampleOptions& opt, std::span<const uint64_t> places,
                                        double& cpu_seconds, const std::function<void(uint64_t)>& progress) {
  std::vector<UnitRun> runs;
  for (uint64_t p : places) runs.push_back({p, opt.warmup_rays, opt.tail_rays});
  return measure_units(store, header, config, opt, runs, cpu_seconds, progress);
}

std::vector<UnitMeasure> measure_units(const RayStore& store, const TraceHeader& header, const Config& config,
                                       const SampleOptions& opt, std::span<const UnitRun> places, double& cpu_seconds,
                                       const std::function<void(uint64_t)>& progress) {
  std::vector<UnitMeasure> out(places.size());
  const uint64_t count = place_count(store.size(), opt.unit_rays);
  for (const UnitRun& r : places)
    TS_ASSERT(r.place < count, fmt::format("place {} of a trace of {} places", r.place, count));
  // Runs are handed out in the order given, a group at a time (a run and
  // those after it marked after_previous); each result goes to its own
  // index, so the output does not depend on which thread ran what. An error
  // stops the hand-out; the one of the lowest index is rethrown, which is
  // the same error whatever the thread count (every lower index was handed
  // out before it and runs to its end).
  std::vector<std::size_t> group;  // the first run of each group, and the end
  for (std::size_t i = 0; i < places.size(); ++i)
    if (i == 0 || !places[i].after_previous) group.push_back(i);
  const std::size_t groups = group.size();
  group.push_back(places.size());
  const unsigned threads = static_cast<unsigned>(std::min<uint64_t>(thread_count(opt.threads), groups));
  std::atomic<uint64_t> next{0}, done{0};
  std::atomic<bool> stop{false};
  std::vector<std::exception_ptr> errors(places.size());
  std::vector<double> cpu(std::max(1u, threads), 0.0);
  auto work = [&](const RayStore& s, unsigned t, bool report) {
    const double c0 = thread_cpu_seconds();
    UnitRunner runner(s, header, config, opt);
    for (uint64_t g; !stop.load() && (g = next.fetch_add(1)) < groups;) {
      for (std::size_t i = group[g]; i < group[g + 1]; ++i) {
        try {
          out[i] = runner.measure(places[i]);
        } catch (...) {
          errors[i] = std::current_exception();
          stop = true;
          break;
        }
        const uint64_t d = done.fetch_add(1) + 1;
        if (report && progress) progress(d);
      }
    }
    cpu[t] = thread_cpu_seconds() - c0;
  };
  {
    std::vector<std::unique_ptr<RayStore>> forks;
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) {
      forks.push_back(store.fork());
      pool.emplace_back(work, std::cref(*forks.back()), t, false);
    }
    work(store, 0, true);  // the calling thread works too, and reports
    for (std::thread& th : pool) th.join();
  }
  for (unsigned t = 1; t < cpu.size(); ++t) cpu_seconds += cpu[t];
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

RegressionEstimate regression_estimate(std::span<const UnitMeasure> u, uint64_t pool, double pool_events,
                                       double pool_compressed) {
  RegressionEstimate r;
  r.method = u.size() < kMinRegressionUnits ? "ratio" : "regression";
  const std::size_t m = u.size();
  const double N = double(pool);
  if (m == 0) {
    r.se = INFINITY;
    return r;
  }
  // Residual variance from the differences of neighbouring strata (Cochran
  // 8.7: a smooth trend along the strata does not inflate it), with the
  // degrees of freedom the fit used taken off; the finite population
  // correction for a sample of m of the pool's places.
  auto finish = [&](const std::vector<double>& e, std::size_t params) {
    const std::size_t df = m > params ? m - params : 0;
    r.dof = df;
    if (m < 2 || df == 0) {
      r.se = INFINITY;
      return;
    }
    double v = 0;
    for (std::size_t i = 1; i < m; ++i) v += (e[i] - e[i - 1]) * (e[i] - e[i - 1]);
    v = v / (2.0 * double(m - 1)) * double(m - 1) / double(df);
    const double fpc = std::max(0.0, 1.0 - double(m) / N);
    r.se = N * std::sqrt(v * fpc / double(m));
  };
  double sy = 0, sx = 0;
  for (const UnitMeasure& x : u) {
    sy += x.cycles;
    sx += x.events;
  }
  if (m < kMinRegressionUnits) {
    // Too few units to fit an intercept and slopes and to trust the
    // residuals' variance (the slopes' own error is left out of it, which
    // only many units make small): the ratio to events. On a 60-level tree
    // (primary rays, 8 units of 128) the regression read -0.9% with a
    // half-width of 0.5%; the ratio +0.35%, with 3.4%.
    const double R = sx > 0 ? sy / sx : 0.0;
    r.total = R * pool_events;
    r.auxiliaries = {"events"};
    r.slope = {R};
    std::vector<double> e(m);
    for (std::size_t i = 0; i < m; ++i) e[i] = u[i].cycles - R * u[i].events;
    finish(e, 1);
    return r;
  }
  // Candidate auxiliaries, centred on the sample: events, then compressed
  // bytes where every unit and the pool have them.
  struct Aux {
    std::string name;
    std::vector<double> a;  // centred values
    double mean = 0, total = 0;
  };
  std::vector<Aux> cand;
  auto add = [&](const char* name, double total, auto get) {
    Aux x{name, std::vector<double>(m), 0, total};
    for (std::size_t i = 0; i < m; ++i) x.mean += get(u[i]) / double(m);
    for (std::size_t i = 0; i < m; ++i) x.a[i] = get(u[i]) - x.mean;
    cand.push_back(std::move(x));
  };
  add("events", pool_events, [](const UnitMeasure& x) { return x.events; });
  bool have_c = pool_compressed >= 0;
  for (const UnitMeasure& x : u) have_c = have_c && x.compressed_bytes >= 0;
  if (have_c) add("compressed_bytes", pool_compressed, [](const UnitMeasure& x) { return x.compressed_bytes; });
  // Keep an auxiliary only where it is not (nearly) a combination of those
  // kept before it on the sample (Gram-Schmidt): a constant or collinear
  // column would make the fit singular.
  std::vector<Aux> keep;
  std::vector<std::vector<double>> ortho;
  for (Aux& c : cand) {
    std::vector<double> q = c.a;
    double n0 = 0;
    for (double v : q) n0 += v * v;
    for (const auto& o : ortho) {
      double dot = 0, oo = 0;
      for (std::size_t i = 0; i < m; ++i) {
        dot += q[i] * o[i];
        oo += o[i] * o[i];
      }
      for (std::size_t i = 0; i < m; ++i) q[i] -= dot / oo * o[i];
    }
    double n1 = 0;
    for (double v : q) n1 += v * v;
    if (n0 > 0 && n1 > 1e-9 * n0) {
      ortho.push_back(std::move(q));
      keep.push_back(std::move(c));
    }
  }
  // Least squares on the centred columns: the normal equations, solved by
  // Gaussian elimination (at most two slopes).
  const std::size_t k = keep.size();
  const double ybar = sy / double(m);
  std::vector<std::vector<double>> g(k, std::vector<double>(k + 1, 0.0));
  for (std::size_t a = 0; a < k; ++a) {
    for (std::size_t b = 0; b < k; ++b)
      for (std::size_t i = 0; i < m; ++i) g[a][b] += keep[a].a[i] * keep[b].a[i];
    for (std::size_t i = 0; i < m; ++i) g[a][k] += keep[a].a[i] * (u[i].cycles - ybar);
  }
  for (std::size_t c = 0; c < k; ++c) {
    std::size_t piv = c;
    for (std::size_t rr = c + 1; rr < k; ++rr)
      if (std::abs(g[rr][c]) > std::abs(g[piv][c])) piv = rr;
    std::swap(g[c], g[piv]);
    for (std::size_t rr = 0; rr < k; ++rr) {
      if (rr == c) continue;
      const double f = g[rr][c] / g[c][c];
      for (std::size_t cc = c; cc <= k; ++cc) g[rr][cc] -= f * g[c][cc];
    }
  }
  r.slope.resize(k);
  r.total = N * ybar;
  r.intercept = ybar;
  for (std::size_t a = 0; a < k; ++a) {
    r.slope[a] = g[a][k] / g[a][a];
    r.auxiliaries.push_back(keep[a].name);
    r.total += r.slope[a] * (keep[a].total - N * keep[a].mean);
    r.intercept -= r.slope[a] * keep[a].mean;
  }
  std::vector<double> e(m);
  for (std::size_t i = 0; i < m; ++i) {
    e[i] = u[i].cycles - ybar;
    for (std::size_t a = 0; a < k; ++a) e[i] -= r.slope[a] * keep[a].a[i];
  }
  finish(e, 1 + k);
  return r;
}

SamplePlan plan_sample(const RayStore& store, const TraceHeader& header, const SampleOptions& opt) {
  if (opt.unit_rays == 0) throw UserError("sampled model: --unit-rays must be at least 1");
  // What the sample is planned from: where each place lies in the image
  // (from a version-2 trace's index, or the ray records), not its events.
  const uint64_t img_w = header.width, img_h = header.height;
  const bool by_image = opt.order == "image" && img_w > 0 && img_h > 0;
  SamplePlan plan;
  const uint64_t U = opt.unit_rays, places = place_count(store.size(), U), last = places - 1;
  const uint64_t pool = places > 1 ? last : 1;
  plan.places = places;
  plan.pixels =
      by_image ? store.place_pixels(U, places, static_cast<uint32_t>(img_w)) : std::vector<RayStore::PlacePixels>(places);
  const std::vector<RayStore::PlacePixels>& pix = plan.pixels;
  // The pool's places in the order the strata cut. In trace order a
  // stratum is a stripe of rows, and when a place is narrower than a row it
  // mixes the image's columns, which cost differently. In image order the
  // image is cut into column bands as wide as a place (the median span of
  // the places' columns) and the places are taken band by band, down one
  // band and up the next: neighbouring places then lie one above the other,
  // and a stratum is a compact patch. With places a row wide or wider there
  // is one band, and image order is trace order.
  std::vector<uint64_t>& order = plan.order;
  order.resize(pool);
  for (uint64_t q = 0; q < pool; ++q) order[q] = q;
  uint64_t& bands = plan.bands;
  if (by_image && places > 1) {
    std::vector<uint32_t> span;
    for (uint64_t q = 0; q < pool; ++q)
      if (pix[q].rays > 0) span.push_back(pix[q].x_max - pix[q].x_min + 1);
    if (!span.empty()) {
      std::nth_element(span.begin(), span.begin() + span.size() / 2, span.end());
      bands = std::clamp<uint64_t>((img_w + span[span.size() / 2] / 2) / span[span.size() / 2], 1, img_w);
    }
  }
  if (bands > 1) {
    std::vector<std::pair<uint64_t, double>> key(pool);  // (band, signed row)
    for (uint64_t q = 0; q < pool; ++q) {
      const double k = pix[q].rays > 0 ? 1.0 / pix[q].rays : 0.0;
      const uint64_t band = std::min<uint64_t>(bands - 1, static_cast<uint64_t>(pix[q].x_sum * k * double(bands) / double(img_w)));
      const double row = pix[q].y_sum * k + pix[q].x_sum * k / double(img_w);  // ties: left to right
      key[q] = {band, band % 2 == 0 ? row : -row};
    }
    std::stable_sort(order.begin(), order.end(), [&key](uint64_t a, uint64_t b) { return key[a] < key[b]; });
  }
  return plan;
}

nlohmann::json SampledModel::run(RaySource& source, const TraceHeader& header, const Config& given) {
  if (opt_.unit_rays == 0) throw UserError("sampled model: --unit-rays must be at least 1");
  if (opt_.order != "image" && opt_.order != "trace")
    throw UserError(fmt::format("sampled model: unknown sample order \"{}\" (image or trace)", opt_.order));
  const TraceInfo info = trace_info(header);
  const RegisterWidths widths = size_registers(info, given);
  const SlotChoice slot_choice = choose_slots(info, widths, given);
  const Config config = with_slots(given, slot_choice);
  std::unique_ptr<RayStore> own;
  const RayStore* store = store_;
  if (!store) {
    own = memory_ray_store(source);
    store = own.get();
  }
  const uint64_t n = store->size();
  const uint64_t U = opt_.unit_rays, W = opt_.warmup_rays, T = std::max<uint64_t>(1, opt_.tail_rays);
  const uint64_t F = opt_.warm_rays;
  const unsigned threads = thread_count(opt_.threads);
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  double worker_cpu = 0;  // CPU seconds of the threads measure_places started
  auto wall = [&t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  const uint64_t places = place_count(n, U);
  const uint64_t last = places - 1;
  // The bias probes' warm-up: twice the units' (and at least 256 rays more).
  const uint64_t W2 = std::max(2 * W, W + 256);
  // Rays a run simulates in detail, about: its warm-up, its rays, a tail of
  // T (a probe's lasts longer).
  auto detailed_rays = [&](const UnitRun& r) {
    const uint64_t b = r.place * U, e = r.place == last ? n : b + U;
    return (r.place == last ? n : std::min(n, e + T)) - (b >= r.warmup_rays ? b - r.warmup_rays : 0);
  };
  const SamplePlan plan = plan_sample(*store, header, opt_);
  const std::vector<uint64_t>& order = plan.order;
  const std::vector<RayStore::PlacePixels>& pix = plan.pixels;
  const uint64_t bands = plan.bands;
  const uint64_t pool = order.size();  // places the sample is drawn from
  // Stratified random sample: the pool is cut into `units` equal strata and
  // one place drawn at random in each (from the seed). Not a systematic
  // sample: rays come in pixel order, so cycles per event repeats with the
  // image rows, and evenly spaced places can fall on the same columns every
  // time. Doubling the count halves each stratum and keeps its place in the
  // half that holds it, drawing one in the other half, so a target error
  // only adds units.
  auto draw = [&](uint64_t level, uint64_t k, uint64_t lo, uint64_t hi) {
    const uint64_t r = mix64(mix64(opt_.seed ^ (level * 0x9e3779b97f4a7c15ull)) ^ k);
    return lo + r % (hi - lo);
  };
  uint64_t units = std::min<uint64_t>(std::max<uint32_t>(2, opt_.units), pool);
  std::vector<uint64_t> picks(units);
  for (uint64_t k = 0; k < units; ++k) picks[k] = draw(units, k, k * pool / units, (k + 1) * pool / units);

  std::map<uint64_t, UnitMeasure> sampled;  // rank in `order` -> its measure
  std::map<uint64_t, UnitMeasure> probed;   // rank -> its measure with the probes' warm-up W2
  UnitMeasure tail;                         // the last place, always measured (when there are two or more)
  uint64_t detailed = 0, warmed = 0;
  const double total_events = double(store->total_events());
  const double total_compressed = store->compressed_bytes_in(0, n);
  // Progress counts the rays of the places measured so far against those of
  // the places planned so far (a target error may plan more in a later round),
  // not against the whole trace, which the sample never covers.
  auto progress = [&](uint64_t units_before, uint64_t units_now, uint64_t units_planned) {
    if (run_.progress) run_.progress((units_before + units_now) * U, units_planned * U, wall());
  };
  double mean = 0, half = INFINITY, rel = INFINITY, sampling_half = INFINITY;
  double bias = 0, bias_half = 0;  // the edges' relative bias and the half-width of its 95% interval
  RegressionEstimate reg;
  bool exact = false;
  for (bool first_round = true;; first_round = false) {
    // The places this round adds, in rank order, each followed by its bias
    // probe where it has one (so that the probe reads the chunks its unit
    // just read); the last place in the first round; the probes of places
    // measured before. The probes are evenly spaced over the sample in rank
    // order, one in bias_probe_every and at least 4.
    std::vector<uint64_t> ranks;
    for (uint64_t p : picks)
      if (!sampled.count(p)) ranks.push_back(p);
    std::sort(ranks.begin(), ranks.end());
    ranks.erase(std::unique(ranks.begin(), ranks.end()), ranks.end());
    std::set<uint64_t> probe_set;
    if (opt_.bias_probe_every > 0) {
      std::vector<uint64_t> all;
      for (const auto& [r, m] : sampled) all.push_back(r);
      all.insert(all.end(), ranks.begin(), ranks.end());
      std::sort(all.begin(), all.end());
      const uint64_t m = all.size();
      const uint64_t k = std::min<uint64_t>(m, std::max<uint64_t>(4, (m + opt_.bias_probe_every - 1) / opt_.bias_probe_every));
      for (uint64_t i = 0; i < k; ++i)
        if (const uint64_t r = all[(2 * i + 1) * m / (2 * k)]; !probed.count(r)) probe_set.insert(r);
    }
    enum class Kind { Unit, Probe, Last };
    std::vector<UnitRun> todo;
    std::vector<std::pair<Kind, uint64_t>> what;  // per run: what it measures, and its rank
    for (uint64_t r : ranks) {
      todo.push_back({order[r], W, T});
      what.push_back({Kind::Unit, r});
      if (probe_set.erase(r)) {
        todo.push_back({order[r], W2, kMaxTail, true});
        what.push_back({Kind::Probe, r});
      }
    }
    if (first_round && places > 1) {
      todo.push_back({last, W, T});
      what.push_back({Kind::Last, last});
    }
    for (uint64_t r : probe_set) {
      todo.push_back({order[r], W2, kMaxTail});
      what.push_back({Kind::Probe, r});
    }
    // No false zero: a sample that would simulate as many rays in detail as
    // the trace holds is no cheaper than the cycle model, which is exact.
    uint64_t would = detailed;
    for (const UnitRun& r : todo) would += detailed_rays(r);
    if (would >= n) {
      exact = true;
      break;
    }
    const uint64_t before = sampled.size();
    const std::vector<UnitMeasure> got =
        measure_units(*store, header, config, opt_, todo, worker_cpu, [&](uint64_t d) { progress(before, d, before + todo.size()); });
    for (std::size_t i = 0; i < got.size(); ++i) {
      detailed += got[i].rays_detailed;
      warmed += got[i].rays_warmed;
      switch (what[i].first) {
        case Kind::Unit: sampled[what[i].second] = got[i]; break;
        case Kind::Probe: probed[what[i].second] = got[i]; break;
        case Kind::Last: tail = got[i]; break;
      }
    }
    // The regression estimate of the pool, plus the measured last place.
    std::vector<UnitMeasure> in_order;
    for (const auto& [r, m] : sampled) in_order.push_back(m);
    reg = regression_estimate(in_order, pool, total_events - tail.events,
                              total_compressed >= 0 ? total_compressed - tail.compressed_bytes : -1.0);
    const double total = tail.cycles + reg.total;
    // The bias of a unit's edges (its warm-up, its short tail), from the
    // probes: each measured as the sample's units are and with the probes'
    // warm-up W2 and a tail until its rays are done; r = sum(y - y_probe) /
    // sum(y_probe), a ratio estimator over the probes (the same rays
    // measured twice, so the difference is small and varies little). The
    // estimate is divided by 1 + r. Its standard error and the sample's are
    // independent: they add in variance, and the interval takes Student's t
    // at the Welch-Satterthwaite degrees of freedom of the sum. What bias is
    // left after W2 is not in the interval (README: the sampled model, for
    // what was measured).
    double se_bias = 0;  // of r
    bias = 0;
    if (probed.size() >= 2) {
      double sd = 0, sl = 0;
      for (const auto& [r, m] : probed) {
        sd += sampled.at(r).cycles - m.cycles;
        sl += m.cycles;
      }
      bias = sl > 0 ? sd / sl : 0.0;
      double ss = 0;
      for (const auto& [r, m] : probed) {
        const double e = sampled.at(r).cycles - m.cycles - bias * m.cycles;
        ss += e * e;
      }
      const double k = double(probed.size());
      se_bias = sl > 0 ? std::sqrt(ss / (k - 1) / k) / (sl / k) : INFINITY;
    }
    mean = total / (1 + bias) / double(n);
    const double se_s = reg.se / (1 + bias) / double(n), se_b = se_bias * mean;
    sampling_half = student_t975(reg.dof) * se_s;
    bias_half = probed.size() >= 2 ? student_t975(probed.size() - 1) * se_bias : 0.0;
    const double var = se_s * se_s + se_b * se_b;
    double dof = double(reg.dof);
    if (se_b > 0 && reg.dof > 0)
      dof = var * var / (se_s * se_s * se_s * se_s / double(reg.dof) +
                         se_b * se_b * se_b * se_b / double(probed.size() - 1));
    half = student_t975(static_cast<uint64_t>(std::max(0.0, std::floor(dof)))) * std::sqrt(var);
    rel = mean > 0 ? half / mean : INFINITY;
    if (opt_.target_error <= 0 || rel <= opt_.target_error) break;
    // More units: each stratum split into f, its place kept in the part
    // that holds it and one drawn in each other part, so the sample stays
    // one unit per stratum and what was measured is kept. f as if the
    // half-width fell as one over the root of the units, at least 2 and at
    // most 8 a round. It falls faster (finer strata follow the image more
    // closely, and t and the fit's degrees of freedom shrink): from 16 to
    // 128 units of 2048 rays as m^-0.8 on conference 6.3M and m^-0.6 on
    // dragon 3.7M, so this overshoots rather than adding rounds.
    const double need = (rel / opt_.target_error) * (rel / opt_.target_error);
    const uint64_t f = std::isfinite(need) ? std::clamp<uint64_t>(static_cast<uint64_t>(std::ceil(need)), 2, 8) : 2;
    if (units * f > pool) {
      picks.resize(pool);  // finer than one place a stratum: take them all
      for (uint64_t q = 0; q < pool; ++q) picks[q] = q;
      units = pool;
      continue;
    }
    std::vector<uint64_t> finer(units * f);
    for (uint64_t k = 0; k < units * f; ++k) {
      const uint64_t lo = k * pool / (units * f), hi = (k + 1) * pool / (units * f);
      const uint64_t old_pick = picks[k / f];
      finer[k] = old_pick >= lo && old_pick < hi ? old_pick : draw(units * f, k, lo, hi);
    }
    picks.swap(finer);
    units *= f;
  }
  nlohmann::json cycle;
  if (exact) {
    // The cycle model on every ray, on this thread.
    auto all = store->range(0, n);
    cycle = CycleModel(run_).run(*all, header, config);
    mean = cycle.at("cycles_per_ray").get<double>();
    half = 0;
    rel = 0;
    sampling_half = 0;
    bias = 0;
    bias_half = 0;
    detailed += n;
  }
  std::string note;
  if (exact)
    note = fmt::format("the sample would have simulated at least as many rays in detail as the trace holds ({}): "
                       "the cycle model ran on every ray instead, and its answer is exact",
                       n);
  else if (opt_.target_error > 0 && rel > opt_.target_error) note = "target error not reached";
  else if (sampled.size() < 8) note = "fewer than 8 units: the interval rests on a small sample";
  else if (probed.size() < 2)
    note = "no bias probes (--bias-probe-every 0): the interval leaves the warm-up's bias out";
  // CPU seconds: this thread's, and those of the threads measure_places started.
  const double cpu = thread_cpu_seconds() - cpu0 + worker_cpu;
  const double secs = wall();

  // The numbers a reader acts on, with units and help (the text printer
  // shows these); the sample's details follow in the JSON only.
  StatSet st;
  st.add("rays", n, "rays", "rays in the trace");
  st.add_real("cycles_per_ray", mean, "cycles/ray", exact ? "cycles / rays, from the cycle model on every ray"
                                                          : "estimated cycles / rays (throughput)");
  st.add_real("cycles", mean * double(n), "cycles", "estimated cycles of the whole trace");
  st.add_real("rays_per_cycle", mean > 0 ? 1.0 / mean : 0.0, "rays/cycle", "1 / cycles_per_ray");
  st.add_real("confidence", 0.95, "1", "confidence of the interval");
  st.add_real("half_width", half, "cycles/ray", "half-width of the 95% interval of cycles_per_ray");
  st.add_real("error_bound", rel, "1", "half_width / cycles_per_ray: the relative error the model promises at 95%");
  st.add("exact", exact ? 1 : 0, "1",
         "1: the sample would have covered the trace, so the cycle model ran on every ray (no sampling error)");
  st.add_real("sampling_half_width", sampling_half, "cycles/ray",
              "half-width of the 95% interval from the sample alone (regression residuals), without the bias's");
  st.add_real("warmup_bias.relative", bias, "1",
              "the units' bias from their edges (warm-up, short tail), relative, measured by the bias probes; the "
              "estimate is divided by 1 + this");
  st.add_real("warmup_bias.half_width", bias_half, "1",
              "half-width of the 95% interval of warmup_bias.relative (its variance is in half_width)");
  st.add("warmup_bias.probes", probed.size(), "units",
         "units run again with the probes' warm-up and a tail until their rays are done");
  st.add("warmup_bias.warmup_rays", opt_.bias_probe_every ? W2 : 0, "rays", "the probes' detailed warm-up");
  st.add("rays_detailed", detailed, "rays", "rays simulated in detail (warm-up, unit and tail rays, bias probes)");
  st.add("rays_warmed", warmed, "rays", "rays that only warmed the caches (functional warming)");
  st.add("units", exact ? 0 : sampled.size() + (places > 1 ? 1 : 0), "units",
         "units measured in detail, the last place included");
  st.add("threads", threads, "threads", "threads the units ran on (the result is the same for any number)");
  st.add_real("sim_seconds", cpu, "s", "CPU seconds of every thread that simulated, summed (what one core would spend)");
  st.add_real("sim_cpu_seconds", cpu, "s", "the same as sim_seconds");
  st.add_real("wall_seconds", secs, "s", "wall-clock seconds of the model's run");
  nlohmann::json j = stats_to_json(st);
  j["model"] = name();
  j["exact"] = exact;
  j["interval"] = {mean - half, mean + half};
  {
    // Every measured unit: where it lies, its cycles and its events (the
    // last place, always measured, is marked), for a reader who wants to
    // see the spread the interval comes from.
    nlohmann::json us = nlohmann::json::array();
    auto pixel = [&](uint64_t place) {
      const double k = pix[place].rays > 0 ? 1.0 / pix[place].rays : 0.0;
      return nlohmann::json::array({pix[place].x_sum * k, pix[place].y_sum * k});
    };
    if (!exact) {
      for (const auto& [rank, r] : sampled) {
        us.push_back({{"place", order[rank]}, {"stratum_rank", rank}, {"first_ray", order[rank] * U},
                      {"mean_pixel", pixel(order[rank])}, {"cycles", r.cycles}, {"events", r.events},
                      {"compressed_bytes", r.compressed_bytes}});
        if (probed.count(rank)) us.back()["cycles_probe_warmup"] = probed.at(rank).cycles;
      }
      if (places > 1)
        us.push_back({{"place", last}, {"first_ray", last * U}, {"mean_pixel", pixel(last)}, {"cycles", tail.cycles},
                      {"events", tail.events}, {"compressed_bytes", tail.compressed_bytes}, {"last", true}});
    }
    j["unit_samples"] = std::move(us);
  }
  j["estimator"] =
      exact ? "none: the cycle model on every ray"
            : "regression: each unit's cycles (its rays' latencies over the rays in flight, Little's law) fitted on "
              "an intercept and its events and compressed bytes (what the trace's index gives for every place), "
              "applied to the other places' totals (with fewer than 16 units: the ratio to events), plus the last "
              "place (with the final drain), always measured; one unit drawn at random in each stratum; divided by "
              "1 + the bias of the units' edges that the probes measured";
  if (!exact) {
    nlohmann::json aux = nlohmann::json::object();
    for (std::size_t a = 0; a < reg.auxiliaries.size(); ++a) aux[reg.auxiliaries[a]] = reg.slope[a];
    j["regression"] = {{"method", reg.method}, {"intercept_cycles_per_unit", reg.intercept}, {"cycles_per", aux},
                       {"dof", reg.dof}};
  }
  j["sample_order"] = opt_.order;
  j["sample_bands"] = bands;
  j["unit_rays"] = U;
  j["warmup_rays"] = W;
  j["tail_rays"] = T;
  j["warm_rays"] = F;
  j["target_error"] = opt_.target_error;
  j["seed"] = opt_.seed;
  if (!note.empty()) j["note"] = note;
  j["config"] = config.to_json();
  j["stat_units"] = stat_units_json(st);
  j["registers"] = widths.to_json();
  add_cost_report(j, info, widths, config, slot_choice, false);
  return j;
}


}  // namespace ts::rtl
