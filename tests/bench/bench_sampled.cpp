// bench_sampled: the sampled model's speed on one trace at several thread
// counts (wall-clock and summed CPU seconds, best of --repeat runs each), and
// a check that every count gives the same answer. Not a test: it prints a
// table, and one JSON object with --json. Exit 1 when two thread counts
// disagree.
//
//   bench_sampled TRACE [--threads 1,2,...] [--repeat R] [--json]
//                 [--units N] [--unit-rays U] [--warmup-rays W] [--warm-rays F] [--tail-rays T]
//                 [--target-error E] [--sample-seed S]
//   bench_sampled TRACE --places-out FILE.csv [--full | --full-only] [--every K] [--threads N] [--unit-rays U ...]
//   bench_sampled TRACE --seeds S [--truth CYCLE.json] [--threads N] [--units N ...]
//
// --seeds runs the sampled model with sample seeds 1..S and says, seed by
// seed, its error against the cycle model (its replay --json in --truth, or
// run here), the bound it claimed and whether its interval holds the answer:
// the coverage of the interval, and the CPU speed-up against the cycle model.
//
// --places-out measures every place of the trace as the sampled model
// measures a unit and writes one CSV row per place: where it lies (its rank
// in image order and mean pixel), its cycles and events, its events by kind,
// and its share of the compressed chunk bytes; with --full also its cycles
// in the cycle model's run of the whole trace (the same Little's law over
// the same rays), so that the warm-up's bias shows place by place
// (--full-only: that alone, the places' own runs left out, cycles 0;
// --every K: only every K-th place, and the last). Those rows are the study
// behind the sampled model's estimator: with every place measured, any
// sample can be drawn again offline (a unit's measure depends only on its
// place and the options).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/common.h"
#include "core/error.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/cycle_model.h"
#include "rtl_model/model/sampled_model.h"
#include "traces/trace.h"

namespace {

[[noreturn]] void usage(const char* why, int code) {
  if (code) std::fprintf(stderr, "bench_sampled: error: %s\n", why);
  std::fprintf(code ? stderr : stdout,
               "usage: bench_sampled TRACE [--threads 1,2,...] [--repeat R] [--json]\n"
               "                     [--units N] [--unit-rays U] [--warmup-rays W] [--warm-rays F] [--tail-rays T]\n"
               "                     [--target-error E] [--sample-seed S] [--bias-probe-every K]\n"
               "       bench_sampled TRACE --places-out FILE.csv [--full | --full-only] [--every K] [--threads N]\n"
               "                     [--unit-rays U ...]\n"
               "       bench_sampled TRACE --seeds S [--truth CYCLE.json] [--threads N] [--units N ...]\n"
               "  --threads: thread counts to time (default 1 and all cores, %u here)\n"
               "  --places-out: measure every place and write a CSV row per place (the estimator study)\n"
               "  --full: also run the cycle model on the whole trace and give each place's cycles in it\n"
               "  --full-only: only that (no place's own run)\n"
               "  --every K: only every K-th place (and the last)\n"
               "  --seeds: coverage of the interval over sample seeds 1..S, against the cycle model\n"
               "  other options as trailsim replay's for the sampled model (and --bias-probe-every)\n",
               std::max(1u, std::thread::hardware_concurrency()));
  std::exit(code);
}

// Every place measured, one row each, for the estimator study.
int places_out(const ts::TraceReader& reader, ts::rtl::SampleOptions opt, const std::string& path, bool full,
               bool measure, uint64_t every) {
  using namespace ts;
  auto store = rtl::trace_ray_store(reader);
  const rtl::SamplePlan plan = rtl::plan_sample(*store, reader.header(), opt);
  std::vector<uint64_t> rank_of(plan.places, ~0ull);
  for (uint64_t r = 0; r < plan.order.size(); ++r) rank_of[plan.order[r]] = r;
  std::vector<uint64_t> all;  // every `every`-th place, and the last
  for (uint64_t p = 0; p < plan.places; ++p)
    if (p % every == 0 || p + 1 == plan.places) all.push_back(p);
  double cpu = 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<rtl::UnitMeasure> m(plan.places);
  if (measure) {
    const auto got = rtl::measure_places(*store, reader.header(), rtl::Config(), opt, all, cpu, [&](uint64_t d) {
      if (d % 64 == 0) progress_line(fmt::format("bench_sampled: {} / {} places", d, all.size()));
    });
    for (const auto& g : got) m[g.place] = g;
  } else
    for (uint64_t p = 0; p < plan.places; ++p) {
      m[p].rays = (p + 1 == plan.places ? reader.header().ray_count : (p + 1) * opt.unit_rays) - p * opt.unit_rays;
      m[p].events = double(store->events_in(p * opt.unit_rays, p * opt.unit_rays + m[p].rays));
    }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // --full: each place's cycles in the whole run, by the same Little's law
  // over the same rays (rays are loaded in order, so those in flight during
  // a place's loads are among the 8192 before it).
  std::vector<double> in_full;
  double full_cycles = 0;
  if (full) {
    std::vector<rtl::RayTiming> t;
    rtl::RunOptions ro;
    ro.ray_timings = &t;
    auto all = store->range(0, reader.header().ray_count);
    full_cycles = double(rtl::CycleModel(ro).run(*all, reader.header(), rtl::Config()).at("cycles").get<uint64_t>());
    const uint64_t slots = rtl::Config()[rtl::P::unit_ray_slots], U = opt.unit_rays;
    for (uint64_t p = 0; p < plan.places; ++p) {
      const uint64_t b = p * U;
      if (p + 1 == plan.places) {
        in_full.push_back(full_cycles - double(t[b].dispatch));
        continue;
      }
      const uint64_t lo = b >= 8192 ? b - 8192 : 0;
      in_full.push_back(rtl::little_cycles(std::span<const rtl::RayTiming>(t).subspan(lo, b + U + 1 - lo), b - lo,
                                           b + U - lo, slots));
    }
  }
  // Each place's share of the compressed bytes of the chunks it lies in (in
  // proportion to its rays in each), and its events by kind.
  const uint64_t n = reader.header().ray_count, U = opt.unit_rays;
  std::vector<double> comp(plan.places, 0.0);
  for (std::size_t i = 0; i < reader.chunk_count(); ++i) {
    const TraceChunkInfo& c = reader.chunk_info(i);
    for (uint64_t r = c.first_ray; r < c.first_ray + c.ray_count;) {
      const uint64_t p = std::min(plan.places - 1, r / U);
      const uint64_t pe = p == plan.places - 1 ? n : (p + 1) * U;
      const uint64_t hi = std::min<uint64_t>(pe, c.first_ray + c.ray_count);
      comp[p] += double(c.compressed_bytes) * double(hi - r) / double(c.ray_count);
      r = hi;
    }
  }
  std::ostringstream csv;
  csv << "place,rank,mean_x,mean_y,rays,events,cycles,node_fetch,box_test,descend,leaf,tri_test,backtrack,hash_read,"
         "restart_fetch,parent_step,stack_op,tmask_cull,compressed_bytes,cycles_in_full_run\n";
  for (uint64_t p : all) {
    std::array<uint64_t, kEventKindMax + 1> kinds{};
    const uint64_t b = p * U, e = p == plan.places - 1 ? n : b + U;
    store->visit(b, e, [&](std::span<const Event> ev) {
      for (const Event& x : ev) ++kinds[x.kind <= kEventKindMax ? x.kind : 0];
    });
    const auto& px = plan.pixels[p];
    const double k = px.rays > 0 ? 1.0 / px.rays : 0.0;
    csv << fmt::format("{},{},{:.3f},{:.3f},{},{},{:.6f}", p, rank_of[p] == ~0ull ? -1 : int64_t(rank_of[p]),
                       px.x_sum * k, px.y_sum * k, m[p].rays, m[p].events, m[p].cycles);
    for (uint8_t kind = 1; kind <= kEventKindMax; ++kind) csv << "," << kinds[kind];
    csv << fmt::format(",{:.1f},{:.6f}\n", comp[p], full ? in_full[p] : 0.0);
  }
  write_file_atomic(path, csv.str());
  std::fprintf(stderr, "bench_sampled: %zu of %llu places measured in %.1f s wall (%.1f s CPU of the other threads) -> %s\n",
               measure ? all.size() : std::size_t{0}, static_cast<unsigned long long>(plan.places), wall, cpu,
               path.c_str());
  if (full) {
    double sum = 0;
    for (double v : in_full) sum += v;
    std::fprintf(stderr, "bench_sampled: whole run %.0f cycles; its places by Little's law add up to %.0f (%+.4f%%)\n",
                 full_cycles, sum, 100.0 * (sum / full_cycles - 1));
  }
  return 0;
}

// The sampled model with sample seeds 1..seeds against the cycle model's
// answer (from `truth_json`, a replay --json of the cycle model, or run
// here): each seed's error and claimed bound, and how many intervals hold it.
int coverage(const ts::TraceReader& reader, ts::rtl::SampleOptions opt, int seeds, const std::string& truth_json,
             bool json) {
  using namespace ts;
  auto store = rtl::trace_ray_store(reader);
  nlohmann::json truth;
  if (!truth_json.empty()) {
    std::ifstream f(truth_json);
    if (!f) throw UserError(fmt::format("{}: cannot read", truth_json));
    truth = nlohmann::json::parse(f, nullptr, false);
    if (truth.is_discarded() || !truth.contains("cycles_per_ray") || truth.value("model", "") != "cycle")
      throw UserError(fmt::format("{}: not the JSON of a cycle-model replay", truth_json));
  } else {
    auto all = store->range(0, reader.header().ray_count);
    truth = rtl::CycleModel().run(*all, reader.header(), rtl::Config());
  }
  const double want = truth["cycles_per_ray"].get<double>();
  const double cycle_cpu = truth.value("sim_cpu_seconds", 0.0);
  int covered = 0;
  double worst = 0, bound_sum = 0, bound_max = 0, cpu_sum = 0;
  nlohmann::json rows = nlohmann::json::array();
  if (!json)
    std::printf("cycle model: %.6f cycles/ray, %.2f s CPU\n%6s %14s %9s %9s %8s %8s %s\n", want, cycle_cpu, "seed",
                "cycles/ray", "error", "bound", "cpu s", "speed-up", "holds");
  for (int seed = 1; seed <= seeds; ++seed) {
    opt.seed = static_cast<uint64_t>(seed);
    rtl::SampledModel model(rtl::RunOptions{}, opt, store.get());
    rtl::MemoryRaySource unused;
    const nlohmann::json r = model.run(unused, reader.header(), rtl::Config());
    const double est = r["cycles_per_ray"].get<double>(), err = est / want - 1, bound = r["error_bound"].get<double>();
    const bool holds = r["interval"][0].get<double>() <= want && want <= r["interval"][1].get<double>();
    covered += holds;
    worst = std::max(worst, std::abs(err));
    bound_sum += bound;
    bound_max = std::max(bound_max, bound);
    const double cpu = r["sim_seconds"].get<double>();
    cpu_sum += cpu;
    rows.push_back({{"seed", seed}, {"cycles_per_ray", est}, {"error", err}, {"error_bound", bound}, {"holds", holds},
                    {"cpu_seconds", cpu}, {"units", r["units"]}, {"rays_detailed", r["rays_detailed"]},
                    {"warmup_bias", r["warmup_bias"]}});
    if (!json)
      std::printf("%6d %14.6f %+8.3f%% %8.3f%% %8.3f %7.1fx %s\n", seed, est, 100 * err, 100 * bound, cpu,
                  cycle_cpu > 0 ? cycle_cpu / cpu : 0.0, holds ? "yes" : "NO");
  }
  const double cpu_mean = cpu_sum / seeds;
  if (json)
    std::cout << nlohmann::json{{"trace", reader.path()}, {"cycle_cycles_per_ray", want}, {"cycle_cpu_seconds", cycle_cpu},
                                {"seeds", seeds}, {"covered", covered}, {"largest_error", worst},
                                {"mean_error_bound", bound_sum / seeds}, {"largest_error_bound", bound_max},
                                {"mean_cpu_seconds", cpu_mean}, {"runs", rows}}
                     .dump(2)
              << "\n";
  else
    std::printf("the interval holds the cycle model's answer in %d of %d seeds; largest error %.3f%%, claimed bound "
                "%.3f%% on average, %.3f%% at most; %.3f s CPU on average (%.1fx the cycle model)\n",
                covered, seeds, 100 * worst, 100 * bound_sum / seeds, 100 * bound_max, cpu_mean,
                cycle_cpu > 0 ? cycle_cpu / cpu_mean : 0.0);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ts;
  std::string trace, places_csv, truth_json;
  int seeds = 0;
  bool full = false, full_only = false;
  uint64_t every = 1;
  std::vector<unsigned> thread_counts = {1, std::max(1u, std::thread::hardware_concurrency())};
  int repeat = 3;
  bool json = false;
  rtl::SampleOptions opt;
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) usage(fmt::format("{} needs a value", argv[i]).c_str(), 2);
    return argv[++i];
  };
  auto number = [&](const std::string& flag, const std::string& v, unsigned long lo, unsigned long hi) {
    char* end = nullptr;
    const unsigned long n = std::strtoul(v.c_str(), &end, 10);
    if (v.empty() || *end || n < lo || n > hi)
      usage(fmt::format("{} wants a whole number from {} to {}, got '{}'", flag, lo, hi, v).c_str(), 2);
    return n;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto u32 = [&](unsigned long lo, unsigned long hi) {
      const std::string v = value(i);
      return static_cast<uint32_t>(number(a, v, lo, hi));
    };
    if (a == "--json") {
      json = true;
    } else if (a == "--threads") {
      thread_counts.clear();
      std::stringstream ss(value(i));
      for (std::string t; std::getline(ss, t, ',');) thread_counts.push_back(static_cast<unsigned>(number(a, t, 1, 4096)));
    } else if (a == "--repeat") {
      repeat = static_cast<int>(u32(1, 1000));
    } else if (a == "--units") {
      opt.units = u32(2, 1u << 24);
    } else if (a == "--unit-rays") {
      opt.unit_rays = u32(1, 1u << 24);
    } else if (a == "--warmup-rays") {
      opt.warmup_rays = u32(0, 1u << 24);
    } else if (a == "--warm-rays") {
      opt.warm_rays = u32(0, 1u << 24);
    } else if (a == "--tail-rays") {
      opt.tail_rays = u32(1, 1u << 24);
    } else if (a == "--sample-seed") {
      opt.seed = u32(0, 0xffffffffu);
    } else if (a == "--target-error") {
      const std::string v = value(i);
      char* end = nullptr;
      opt.target_error = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !(opt.target_error >= 0 && opt.target_error <= 1))
        usage(fmt::format("--target-error wants a number from 0 to 1, got '{}'", v).c_str(), 2);
    } else if (a == "--seeds") {
      seeds = static_cast<int>(u32(1, 100000));
    } else if (a == "--truth") {
      truth_json = value(i);
    } else if (a == "--bias-probe-every") {
      opt.bias_probe_every = u32(0, 1u << 24);
    } else if (a == "--full") {
      full = true;
    } else if (a == "--every") {
      every = u32(1, 1u << 24);
    } else if (a == "--full-only") {
      full_only = true;
    } else if (a == "--places-out") {
      places_csv = value(i);
    } else if (a == "-h" || a == "--help") {
      usage("", 0);
    } else if (!a.empty() && a[0] == '-') {
      usage(fmt::format("unknown option {}", a).c_str(), 2);
    } else if (trace.empty()) {
      trace = a;
    } else {
      usage(fmt::format("one trace only, got '{}' too", a).c_str(), 2);
    }
  }
  if (trace.empty()) usage("no trace given", 2);
  try {
    const TraceReader reader(trace);
    if (seeds > 0) {
      opt.threads = thread_counts.back();
      return coverage(reader, opt, seeds, truth_json, json);
    }
    if (!places_csv.empty()) {
      opt.threads = thread_counts.back();
      return places_out(reader, opt, places_csv, full || full_only, !full_only, every);
    }
    auto store = rtl::trace_ray_store(reader);
    nlohmann::json rows = nlohmann::json::array();
    nlohmann::json first;
    bool same = true;
    if (!json)
      std::printf("trace %s: %llu rays; %u units of %u rays%s\n%8s %10s %10s %10s %14s %s\n", trace.c_str(),
                  static_cast<unsigned long long>(reader.header().ray_count), opt.units, opt.unit_rays,
                  opt.target_error > 0 ? fmt::format(", target error {}", opt.target_error).c_str() : "", "threads",
                  "wall s", "cpu s", "speed-up", "cycles/ray", "error bound");
    double wall1 = 0;
    for (unsigned t : thread_counts) {
      opt.threads = t;
      nlohmann::json best;
      for (int k = 0; k < repeat; ++k) {
        rtl::SampledModel model(rtl::RunOptions{}, opt, store.get());
        rtl::MemoryRaySource unused;
        nlohmann::json r = model.run(unused, reader.header(), rtl::Config());
        if (k == 0 || r["wall_seconds"].get<double>() < best["wall_seconds"].get<double>()) best = std::move(r);
      }
      nlohmann::json result = best;  // the answer, less what may differ: timings and the thread count
      for (const char* k : {"sim_seconds", "sim_cpu_seconds", "wall_seconds", "threads"}) result.erase(k);
      if (first.is_null()) first = result;
      else if (result != first) same = false;
      const double wall = best["wall_seconds"].get<double>();
      if (wall1 == 0) wall1 = wall;
      rows.push_back({{"threads", t}, {"wall_seconds", wall}, {"cpu_seconds", best["sim_seconds"]},
                      {"wall_speedup_vs_first", wall1 / wall}, {"cycles_per_ray", best["cycles_per_ray"]},
                      {"error_bound", best["error_bound"]}, {"units", best["units"]}});
      if (!json)
        std::printf("%8u %10.3f %10.3f %9.2fx %14.6f %.4f\n", t, wall, best["sim_seconds"].get<double>(), wall1 / wall,
                    best["cycles_per_ray"].get<double>(), best["error_bound"].get<double>());
    }
    if (json)
      std::cout << nlohmann::json{{"trace", trace}, {"rays", reader.header().ray_count}, {"runs", rows},
                                  {"same_result_for_every_thread_count", same}}
                       .dump(2)
                << "\n";
    else
      std::printf("%s\n", same ? "every thread count gave the same result"
                               : "DIFFERENT RESULTS between thread counts (a bug: they must be the same)");
    return same ? 0 : 1;
  } catch (const UserError& e) {
    std::fprintf(stderr, "bench_sampled: error: %s\n", e.what());
    return 2;
  }
}
