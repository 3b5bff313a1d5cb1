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
#include <memory>

#include "core/error.h"
#include "core/hash_view.h"  // mix64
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
  uint64_t events_in(uint64_t b, uint64_t e) const override {
    e = std::min<uint64_t>(e, recs_.size());
    return b < e ? offsets_[e] - offsets_[b] : 0;
  }
  /// Nothing changes after construction, so every thread may read it:
  /// the fork only refers to it.
  std::unique_ptr<RayStore> fork() const override;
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

// A second name for a store that every thread may read at once.
class SharedStore final : public RayStore {
 public:
  explicit SharedStore(const RayStore& s) : s_(s) {}
  uint64_t size() const override { return s_.size(); }
  uint64_t total_events() const override { return s_.total_events(); }
  uint64_t events_in(uint64_t b, uint64_t e) const override { return s_.events_in(b, e); }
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

// One thread's detailed runs, one unit at a time. Each unit is one detailed
// run over its W warm-up rays, its U rays and T tail rays (so that its rays
// run to their end among others, as they would in the whole run), after the
// F rays before the warm-up have warmed the caches functionally. Its cycles
// come from Little's law: the cycles a stretch of rays takes is the sum of
// their latencies over the rays in flight, y = sum(retire - dispatch) /
// occupancy. (The difference of two runs' end times, W+U rays against W
// alone, is biased low: a long ray in the warm-up ends both runs and hides
// the unit's work; dispatch-to-dispatch intervals need a warm-up as long as
// the longest ray to see the slots it holds.) The last place holds the final
// drain, when the table empties: it is measured by its dispatch times, y =
// end - dispatch of its first ray.
class UnitRunner {
 public:
  UnitRunner(const RayStore& store, const TraceHeader& header, const Config& config, const SampleOptions& opt)
      : store_(store), header_(header), config_(config), opt_(opt),
        n_(store.size()), places_(place_count(n_, opt.unit_rays)),
        slots_(config[P::unit_ray_slots]), sram_(config.choice(P::hash_placement) == "sram") {
    cycle_opt_.ray_timings = &timings_;  // and no progress lines per unit
  }

  UnitMeasure measure(uint64_t place) {
    const uint64_t U = opt_.unit_rays, W = opt_.warmup_rays, T = std::max<uint64_t>(1, opt_.tail_rays),
                   F = opt_.warm_rays;
    const uint64_t last = places_ - 1;
    const uint64_t b = place * U, e = place == last ? n_ : b + U;
    const uint64_t wb = b >= W ? b - W : 0;
    const uint64_t re = place == last ? n_ : std::min(n_, e + T);
    // Functional warming: the F rays before the warm-up touch the caches.
    const uint64_t fb = wb >= F ? wb - F : 0;
    cycle_opt_.before_run = [&](MemorySystem& mem, const AddressMap& am) {
      store_.visit(fb, wb, [&](std::span<const Event> ev) { warm_ray(mem, am, sram_, ev); });
    };
    auto all = store_.range(wb, re);
    const uint64_t end = CycleModel(cycle_opt_).run(*all, header_, config_).at("cycles").get<uint64_t>();
    if (timings_.size() != re - wb) TS_PANIC("sampled model: the detailed run retired a different number of rays");
    UnitMeasure m;
    m.place = place;
    m.rays = e - b;
    m.rays_detailed = re - wb;
    m.rays_warmed = wb - fb;
    m.events = double(store_.events_in(b, e));
    if (place == last) {
      m.cycles = double(end - std::min(end, timings_[b - wb].dispatch));
      return m;
    }
    uint64_t lat = 0;
    for (uint64_t i = b; i < e; ++i) lat += timings_[i - wb].retire - timings_[i - wb].dispatch;
    // Rays in flight, on average, while the unit's rays were loaded: the
    // slot count when the table stays full, fewer when loading is the
    // limit (short rays, more slots than rays to fill them).
    const uint64_t w0 = timings_[b - wb].dispatch, w1 = timings_[e - wb].dispatch;
    double occupancy = double(slots_);
    if (w1 > w0) {
      uint64_t busy = 0;
      for (const RayTiming& r : timings_)
        if (r.dispatch < w1 && r.retire > w0) busy += std::min(r.retire, w1) - std::max(r.dispatch, w0);
      occupancy = std::max(1.0, double(busy) / double(w1 - w0));
    }
    m.cycles = double(lat) / occupancy;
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

unsigned thread_count(unsigned asked) {
  return asked ? asked : std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

std::vector<UnitMeasure> measure_places(const RayStore& store, const TraceHeader& header, const Config& config,
                                        const SampleOptions& opt, std::span<const uint64_t> places,
                                        double& cpu_seconds, const std::function<void(uint64_t)>& progress) {
  std::vector<UnitMeasure> out(places.size());
  const uint64_t count = place_count(store.size(), opt.unit_rays);
  for (uint64_t p : places)
    TS_ASSERT(p < count, fmt::format("place {} of a trace of {} places", p, count));
  const unsigned threads = static_cast<unsigned>(std::min<uint64_t>(thread_count(opt.threads), places.size()));
  // Units are handed out in the order given; each result goes to its own
  // index, so the output does not depend on which thread ran what. An error
  // stops the hand-out; the one of the lowest index is rethrown, which is
  // the same error whatever the thread count (every lower index was handed
  // out before it and runs to its end).
  std::atomic<uint64_t> next{0}, done{0};
  std::atomic<bool> stop{false};
  std::vector<std::exception_ptr> errors(places.size());
  std::vector<double> cpu(std::max(1u, threads), 0.0);
  auto work = [&](const RayStore& s, unsigned t, bool report) {
    const double c0 = thread_cpu_seconds();
    UnitRunner runner(s, header, config, opt);
    for (uint64_t i; !stop.load() && (i = next.fetch_add(1)) < places.size();) {
      try {
        out[i] = runner.measure(places[i]);
      } catch (...) {
        errors[i] = std::current_exception();
        stop = true;
      }
      const uint64_t d = done.fetch_add(1) + 1;
      if (report && progress) progress(d);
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

nlohmann::json SampledModel::run(RaySource& source, const TraceHeader& header, const Config& config) {
  if (opt_.unit_rays == 0) throw UserError("sampled model: --unit-rays must be at least 1");
  if (opt_.order != "image" && opt_.order != "trace")
    throw UserError(fmt::format("sampled model: unknown sample order \"{}\" (image or trace)", opt_.order));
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
  // Rays a place's detailed run simulates: its warm-up, its rays, its tail.
  auto detailed_rays = [&](uint64_t p) {
    const uint64_t b = p * U, e = p == last ? n : b + U;
    return (p == last ? n : std::min(n, e + T)) - (b >= W ? b - W : 0);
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
  UnitMeasure tail;                         // the last place, always measured (when there are two or more)
  uint64_t detailed = 0, warmed = 0;
  auto progress = [&](uint64_t units_before, uint64_t units_now) {
    if (run_.progress) run_.progress(std::min(n, (units_before + units_now) * U), n, wall());
  };
  double mean = 0, half = INFINITY, rel = INFINITY;
  bool exact = false;
  for (bool first_round = true;; first_round = false) {
    // The places this round adds, in rank order (the last place in the first).
    std::vector<uint64_t> ranks, todo;
    for (uint64_t p : picks)
      if (!sampled.count(p)) ranks.push_back(p);
    std::sort(ranks.begin(), ranks.end());
    ranks.erase(std::unique(ranks.begin(), ranks.end()), ranks.end());
    for (uint64_t r : ranks) todo.push_back(order[r]);
    if (first_round && places > 1) todo.push_back(last);
    // No false zero: a sample that would simulate as many rays in detail as
    // the trace holds is no cheaper than the cycle model, which is exact.
    uint64_t would = detailed;
    for (uint64_t p : todo) would += detailed_rays(p);
    if (would >= n) {
      exact = true;
      break;
    }
    const uint64_t before = sampled.size();
    const std::vector<UnitMeasure> got =
        measure_places(*store, header, config, opt_, todo, worker_cpu,
                       [&](uint64_t d) { progress(before, d); });
    for (std::size_t i = 0; i < got.size(); ++i) {
      detailed += got[i].rays_detailed;
      warmed += got[i].rays_warmed;
      if (i < ranks.size()) sampled[ranks[i]] = got[i];
      else tail = got[i];
    }
    const uint64_t m = sampled.size();
    double sy = 0, sx = 0;
    for (const auto& [p, r] : sampled) {
      sy += r.cycles;
      sx += r.events;
    }
    // Ratio estimator over the sampled places, plus the measured last place.
    const double total_events = double(store->total_events());
    const double R = sx > 0 ? sy / sx : 0.0;  // cycles per event
    const double rest_events = std::max(0.0, total_events - tail.events);
    mean = (tail.cycles + R * rest_events) / double(n);  // cycles per ray
    // One unit per stratum: the variance of the residuals y - R x from the
    // differences of neighbouring strata (Cochran 8.7), which a trend along
    // the trace does not inflate.
    double var = 0, prev = 0;
    bool first = true;
    for (const auto& [p, r] : sampled) {
      const double e = r.cycles - R * r.events;
      if (!first) var += (e - prev) * (e - prev);
      prev = e;
      first = false;
    }
    var = m > 1 ? var / (2.0 * double(m - 1)) : INFINITY;
    const double xbar = sx / double(m);
    // Finite population correction: the sample is part of `pool` places.
    const double fpc = pool > 1 ? std::max(0.0, 1.0 - double(m) / double(pool)) : 0.0;
    const double se_R = xbar > 0 ? std::sqrt(var * fpc / double(m)) / xbar : INFINITY;
    half = student_t975(m - 1) * se_R * rest_events / double(n);
    rel = mean > 0 ? half / mean : INFINITY;
    if (opt_.target_error <= 0 || rel <= opt_.target_error) break;
    if (units * 2 > pool) {
      picks.resize(pool);  // finer than one place a stratum: take them all
      for (uint64_t q = 0; q < pool; ++q) picks[q] = q;
      units = pool;
      continue;
    }
    std::vector<uint64_t> finer(units * 2);
    for (uint64_t k = 0; k < units * 2; ++k) {
      const uint64_t lo = k * pool / (units * 2), hi = (k + 1) * pool / (units * 2);
      const uint64_t old_pick = picks[k / 2];
      finer[k] = old_pick >= lo && old_pick < hi ? old_pick : draw(units * 2, k, lo, hi);
    }
    picks.swap(finer);
    units *= 2;
  }
  nlohmann::json cycle;
  if (exact) {
    // The cycle model on every ray, on this thread.
    auto all = store->range(0, n);
    cycle = CycleModel(run_).run(*all, header, config);
    mean = cycle.at("cycles_per_ray").get<double>();
    half = 0;
    rel = 0;
    detailed += n;
  }
  std::string note;
  if (exact)
    note = fmt::format("the sample would have simulated at least as many rays in detail as the trace holds ({}): "
                       "the cycle model ran on every ray instead, and its answer is exact",
                       n);
  else if (opt_.target_error > 0 && rel > opt_.target_error) note = "target error not reached";
  else if (sampled.size() < 8) note = "fewer than 8 units: the interval rests on a small sample";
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
  st.add("rays_detailed", detailed, "rays", "rays simulated in detail (warm-up, unit and tail rays)");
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
      for (const auto& [rank, r] : sampled)
        us.push_back({{"place", order[rank]}, {"stratum_rank", rank}, {"first_ray", order[rank] * U},
                      {"mean_pixel", pixel(order[rank])}, {"cycles", r.cycles}, {"events", r.events}});
      if (places > 1)
        us.push_back({{"place", last}, {"first_ray", last * U}, {"mean_pixel", pixel(last)}, {"cycles", tail.cycles},
                      {"events", tail.events}, {"last", true}});
    }
    j["unit_samples"] = std::move(us);
  }
  j["estimator"] =
      exact ? "none: the cycle model on every ray"
            : "ratio to events: cycles per event on the sampled units (their latencies over the slots, Little's law) x "
              "the other places' events, plus the last place (with the final drain), always measured; one unit drawn "
              "at random in each stratum";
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
  return j;
}


}  // namespace ts::rtl
