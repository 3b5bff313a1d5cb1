#include "rtl_model/model/sampled_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <memory>

#include "core/error.h"
#include "core/hash_view.h"  // mix64
#include "rtl_model/cost/cost.h"
#include "rtl_model/model/cycle_model.h"
#include "rtl_model/model/warm.h"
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

nlohmann::json SampledModel::run(RaySource& source, const TraceHeader& header, const Config& given) {
  if (opt_.unit_rays == 0) throw UserError("sampled model: --unit-rays must be at least 1");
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
  const uint64_t slots = config[P::unit_ray_slots];
  const uint64_t F = opt_.warm_rays;
  const bool sram = config.choice(P::hash_placement) == "sram";
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();

  // Places: a grid of units of U rays; place p covers rays [p*U, p*U+U), the
  // last one also the rays left over. Each unit is one detailed run over its
  // W warm-up rays, its U rays and T tail rays (so that its rays run to their
  // end among others, as they would in the whole run). Its cycles come from
  // Little's law: the slot table is full in steady state, so the cycles a
  // stretch of rays takes is the sum of their latencies over the slots,
  // y = sum(retire - dispatch) / unit.ray_slots. (The difference of two
  // runs' end times, W+U rays against W alone, is biased low: a long ray in
  // the warm-up ends both runs and hides the unit's work; dispatch-to-dispatch
  // intervals need a warm-up as long as the longest ray to see the slots it
  // holds.) The last place holds the final drain, when the table empties: it
  // is always measured, as a stratum of its own, by its dispatch times
  // (y = end - dispatch of its first ray), and the sample is drawn from the
  // other places.
  const uint64_t places = std::max<uint64_t>(1, n / U);
  struct UnitResult {
    double cycles = 0;  // y: the unit's cycles
    double events = 0;  // x: its events
  };
  // What the sample is planned from: where each place lies in the image
  // (from a version-2 trace's index, or the ray records), not its events.
  if (opt_.order != "image" && opt_.order != "trace")
    throw UserError(fmt::format("sampled model: unknown sample order \"{}\" (image or trace)", opt_.order));
  const uint64_t img_w = header.width, img_h = header.height;
  const bool by_image = opt_.order == "image" && img_w > 0 && img_h > 0;
  const std::vector<RayStore::PlacePixels> pix =
      by_image ? store->place_pixels(U, places, static_cast<uint32_t>(img_w)) : std::vector<RayStore::PlacePixels>(places);
  std::map<uint64_t, UnitResult> unit_cpr;  // rank in `order` -> result, the sampled places
  uint64_t detailed = 0;
  std::vector<RayTiming> timings;
  RunOptions cycle_opt;  // no progress lines per unit
  cycle_opt.ray_timings = &timings;
  uint64_t warmed = 0;
  const uint64_t last = places - 1;
  auto measure = [&](uint64_t place) -> UnitResult {
    const uint64_t b = place * U, e = place == last ? n : b + U;
    const uint64_t wb = b >= W ? b - W : 0;
    const uint64_t re = place == last ? n : std::min(n, e + T);
    // Functional warming: the F rays before the warm-up touch the caches.
    const uint64_t fb = wb >= F ? wb - F : 0;
    cycle_opt.before_run = [&](MemorySystem& mem, const AddressMap& am) {
      store->visit(fb, wb, [&](std::span<const Event> ev) { warm_ray(mem, am, sram, ev); });
    };
    warmed += wb - fb;
    auto all = store->range(wb, re);
    const uint64_t end = CycleModel(cycle_opt).run(*all, header, config).at("cycles").get<uint64_t>();
    if (timings.size() != re - wb) TS_PANIC("sampled model: the detailed run retired a different number of rays");
    detailed += re - wb;
    double y = 0;
    if (place == last) {
      y = double(end - std::min(end, timings[b - wb].dispatch));
    } else {
      uint64_t lat = 0;
      for (uint64_t i = b; i < e; ++i) lat += timings[i - wb].retire - timings[i - wb].dispatch;
      // Rays in flight, on average, while the unit's rays were loaded: the
      // slot count when the table stays full, fewer when loading is the
      // limit (short rays, more slots than rays to fill them).
      const uint64_t w0 = timings[b - wb].dispatch, w1 = timings[e - wb].dispatch;
      double occupancy = double(slots);
      if (w1 > w0) {
        uint64_t busy = 0;
        for (const RayTiming& r : timings)
          if (r.dispatch < w1 && r.retire > w0) busy += std::min(r.retire, w1) - std::max(r.dispatch, w0);
        occupancy = std::max(1.0, double(busy) / double(w1 - w0));
      }
      y = double(lat) / occupancy;
    }
    return {y, double(store->events_in(b, e))};
  };
  const UnitResult tail = places > 1 ? measure(last) : UnitResult{};
  const uint64_t pool = places > 1 ? last : 1;  // places the sample is drawn from
  // The pool's places in the order the strata cut. In trace order a
  // stratum is a stripe of rows, and when a place is narrower than a row it
  // mixes the image's columns, which cost differently. In image order the
  // image is cut into column bands as wide as a place (the median span of
  // the places' columns) and the places are taken band by band, down one
  // band and up the next: neighbouring places then lie one above the other,
  // and a stratum is a compact patch. With places a row wide or wider there
  // is one band, and image order is trace order.
  std::vector<uint64_t> order(pool);
  for (uint64_t q = 0; q < pool; ++q) order[q] = q;
  uint64_t bands = 1;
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
  const double total_events = double(store->total_events());
  double mean = 0, half = INFINITY, rel = INFINITY;
  bool whole = false;
  std::string note;
  for (;;) {
    for (uint64_t p : picks)
      if (!unit_cpr.count(p)) unit_cpr[p] = measure(order[p]);
    const uint64_t m = unit_cpr.size();
    double sy = 0, sx = 0;
    for (const auto& [p, r] : unit_cpr) {
      sy += r.cycles;
      sx += r.events;
    }
    // Ratio estimator over the sampled places, plus the measured last place.
    const double R = sx > 0 ? sy / sx : 0.0;                  // cycles per event
    const double rest_events = std::max(0.0, total_events - tail.events);
    mean = (tail.cycles + R * rest_events) / double(n);      // cycles per ray
    // One unit per stratum: the variance of the residuals y - R x from the
    // differences of neighbouring strata (Cochran 8.7), which a trend along
    // the trace does not inflate.
    double var = 0, prev = 0;
    bool first = true;
    for (const auto& [p, r] : unit_cpr) {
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
    whole = m >= pool;
    half = whole ? 0.0 : student_t975(m - 1) * se_R * rest_events / double(n);
    rel = mean > 0 ? half / mean : INFINITY;
    if (run_.progress) run_.progress(std::min(n, (m + 1) * U), n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (opt_.target_error <= 0 || rel <= opt_.target_error || whole) break;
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
  if (whole)
    note = "every unit of the trace was simulated in detail: no sampling error (each unit still starts from its "
           "warm-up rays, not from the whole run before it)";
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
  j["units"] = unit_cpr.size() + (places > 1 ? 1 : 0);
  {
    // Every measured unit: where it lies, its cycles and its events (the
    // last place, always measured, is marked), for a reader who wants to
    // see the spread the interval comes from.
    nlohmann::json us = nlohmann::json::array();
    auto pixel = [&](uint64_t place) {
      const double k = pix[place].rays > 0 ? 1.0 / pix[place].rays : 0.0;
      return nlohmann::json::array({pix[place].x_sum * k, pix[place].y_sum * k});
    };
    for (const auto& [rank, r] : unit_cpr)
      us.push_back({{"place", order[rank]}, {"stratum_rank", rank}, {"first_ray", order[rank] * U},
                    {"mean_pixel", pixel(order[rank])}, {"cycles", r.cycles}, {"events", r.events}});
    if (places > 1)
      us.push_back({{"place", last}, {"first_ray", last * U}, {"mean_pixel", pixel(last)}, {"cycles", tail.cycles},
                    {"events", tail.events}, {"last", true}});
    j["unit_samples"] = std::move(us);
  }
  j["estimator"] =
      "ratio to events: cycles per event on the sampled units (their latencies over the slots, Little's law) x the "
      "other places' events, plus the last place (with the final drain), always measured; one unit drawn at random "
      "in each stratum";
  j["sample_order"] = opt_.order;
  j["sample_bands"] = bands;
  j["unit_rays"] = U;
  j["warmup_rays"] = W;
  j["tail_rays"] = T;
  j["warm_rays"] = F;
  j["rays_warmed"] = warmed;
  j["target_error"] = opt_.target_error;
  j["seed"] = opt_.seed;
  if (!note.empty()) j["note"] = note;
  j["sim_seconds"] = secs;
  j["sim_cpu_seconds"] = cpu;
  j["config"] = config.to_json();
  j["registers"] = widths.to_json();
  add_cost_report(j, info, widths, config, slot_choice, false);
  return j;
}

}  // namespace ts::rtl
