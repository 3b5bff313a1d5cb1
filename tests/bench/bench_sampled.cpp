// bench_sampled: the sampled model's speed on one trace at several thread
// counts (wall-clock and summed CPU seconds, best of --repeat runs each), and
// a check that every count gives the same answer. Not a test: it prints a
// table, and one JSON object with --json. Exit 1 when two thread counts
// disagree.
//
//   bench_sampled TRACE [--threads 1,2,...] [--repeat R] [--json]
//                 [--units N] [--unit-rays U] [--warmup-rays W] [--warm-rays F] [--tail-rays T]
//                 [--target-error E] [--sample-seed S]
//   bench_sampled TRACE --places-out FILE.csv [--threads N] [--unit-rays U ...]
//
// --places-out measures every place of the trace as the sampled model
// measures a unit and writes one CSV row per place: where it lies (its rank
// in image order and mean pixel), its cycles and events, its events by kind,
// and its share of the compressed chunk bytes. Those rows are the study
// behind the sampled model's estimator: with every place measured, any
// sample can be drawn again offline (a unit's measure depends only on its
// place and the options).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/common.h"
#include "core/error.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/sampled_model.h"
#include "traces/trace.h"

namespace {

[[noreturn]] void usage(const char* why, int code) {
  if (code) std::fprintf(stderr, "bench_sampled: error: %s\n", why);
  std::fprintf(code ? stderr : stdout,
               "usage: bench_sampled TRACE [--threads 1,2,...] [--repeat R] [--json]\n"
               "                     [--units N] [--unit-rays U] [--warmup-rays W] [--warm-rays F] [--tail-rays T]\n"
               "                     [--target-error E] [--sample-seed S]\n"
               "       bench_sampled TRACE --places-out FILE.csv [--threads N] [--unit-rays U ...]\n"
               "  --threads: thread counts to time (default 1 and all cores, %u here)\n"
               "  --places-out: measure every place and write a CSV row per place (the estimator study)\n",
               std::max(1u, std::thread::hardware_concurrency()));
  std::exit(code);
}

// Every place measured, one row each, for the estimator study.
int places_out(const ts::TraceReader& reader, ts::rtl::SampleOptions opt, const std::string& path) {
  using namespace ts;
  auto store = rtl::trace_ray_store(reader);
  const rtl::SamplePlan plan = rtl::plan_sample(*store, reader.header(), opt);
  std::vector<uint64_t> rank_of(plan.places, ~0ull);
  for (uint64_t r = 0; r < plan.order.size(); ++r) rank_of[plan.order[r]] = r;
  std::vector<uint64_t> all(plan.places);
  for (uint64_t p = 0; p < plan.places; ++p) all[p] = p;
  double cpu = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<rtl::UnitMeasure> m =
      rtl::measure_places(*store, reader.header(), rtl::Config(), opt, all, cpu, [&](uint64_t d) {
        if (d % 64 == 0) progress_line(fmt::format("bench_sampled: {} / {} places", d, plan.places));
      });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
         "restart_fetch,parent_step,stack_op,tmask_cull,compressed_bytes\n";
  for (uint64_t p = 0; p < plan.places; ++p) {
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
    csv << fmt::format(",{:.1f}\n", comp[p]);
  }
  write_file_atomic(path, csv.str());
  std::fprintf(stderr, "bench_sampled: %llu places measured in %.1f s wall (%.1f s CPU of the other threads) -> %s\n",
               static_cast<unsigned long long>(plan.places), wall, cpu, path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ts;
  std::string trace, places_csv;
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
    if (!places_csv.empty()) {
      opt.threads = thread_counts.back();
      return places_out(reader, opt, places_csv);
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
