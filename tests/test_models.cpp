// The three models of the unit behind `trailsim replay --model`: functional
// counts equal the cycle model's, the sampled model's interval covers the
// cycle model's answer, and --target-error stops below its target.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli/heatmap.h"
#include "rtl_model/config/config.h"
#include "rtl_model/model/sampled_model.h"
#include "traces/trace.h"
#include "test_util.h"

namespace {

std::string run(const std::string& args) {
  const std::string cmd = std::string(TRAILSIM_BINARY) + " " + args + " 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p.get())) > 0) out.append(buf, n);
  return out;
}

nlohmann::json replay(const std::string& trace, const std::string& extra) {
  return nlohmann::json::parse(run("replay " + trace + " --json --quiet " + extra));
}

// The captures of this file, removed when the tests end.
struct Captures {
  std::map<std::string, std::string> paths;
  ~Captures() {
    for (const auto& [key, path] : paths) std::filesystem::remove(path);
  }
};

// One capture per (method, rays), shared by the tests of this file.
const std::string& trace(const std::string& method, const std::string& rays, const std::string& size) {
  static Captures captures;
  auto& made = captures.paths;
  const std::string key = method + "-" + rays + "-" + size;
  auto& path = made[key];
  if (path.empty()) {
    path = (std::filesystem::temp_directory_path() /
            ("trailsim_models_" + std::to_string(::getpid()) + "_" + key + ".trace"))
               .string();
    const std::string wh = size == "small"  ? "--width 48 --height 36"
                           : size == "wide" ? "--width 256 --height 48"
                                            : "--width 128 --height 96";
    const std::string blocks = method == "hash" ? "--blocks uncle,grand_uncle,postponed" : "";
    // "conference": a real scene, from inside the room, 160x120.
    const std::string scene = size == "conference" ? std::string(TRAILSIM_SHARED_SCENES) +
                                                         "/conference.glb --camera 0,300,0,1000,200,300,0,1,0,60"
                                                   : "default";
    const std::string res = size == "conference" ? "--width 160 --height 120" : wh;
    run("capture " + scene + " --rays " + rays + " --method " + method + " " + blocks + " " + res + " -o " + path);
  }
  return path;
}

TEST(Models, FunctionalCountsEqualCycleCounts) {
  for (const char* method : {"stack", "restart", "parent", "hash"}) {
    for (const char* rays : {"primary", "diffuse"}) {
      const std::string t = trace(method, rays, "small");
      const auto c = replay(t, "--model cycle");
      const auto f = replay(t, "--model functional");
      EXPECT_EQ(f["rays"], c["rays"]);
      EXPECT_EQ(f["lookups"], c["lookups"]) << method << " " << rays;
      EXPECT_EQ(f["backtracks"], c["backtracks"]) << method << " " << rays;
      for (const char* k : {"node_fetches", "leaves", "node_visits", "box_tests", "descends"})
        EXPECT_EQ(f["traversal"][k], c["traversal"][k]) << method << " " << rays << " " << k;
      EXPECT_EQ(f["state_bits_per_ray"], c["state_bits_per_ray"]) << method;
      // Only the timing differs, and it must be a real number of cycles.
      EXPECT_GT(f["cycles"].get<double>(), 0.0);
    }
  }
}

TEST(Models, SampledIntervalCoversTheCycleModelOn19Of20Seeds) {
  const std::string t = trace("hash", "diffuse", "large");
  const double truth = replay(t, "--model cycle")["cycles_per_ray"].get<double>();
  int covered = 0;
  for (int seed = 1; seed <= 20; ++seed) {
    const auto s = replay(t, "--model sampled --units 16 --unit-rays 128 --warmup-rays 64 --sample-seed " +
                                 std::to_string(seed));
    const double lo = s["interval"][0].get<double>(), hi = s["interval"][1].get<double>();
    if (lo <= truth && truth <= hi) ++covered;
    EXPECT_EQ(s["model"], "sampled");
    EXPECT_GT(s["rays_detailed"].get<double>(), 0.0);
  }
  EXPECT_GE(covered, 19) << "cycle model: " << truth << " cycles/ray";
}

// The same on a real scene, with the sampled model's defaults for warming
// (functional and detailed) and units of 128 rays.
TEST(Models, SampledIntervalCoversTheCycleModelOn19Of20SeedsOnConference) {
  if (!std::filesystem::exists(std::string(TRAILSIM_SHARED_SCENES) + "/conference.glb"))
    GTEST_SKIP() << "skipped: " << TRAILSIM_SHARED_SCENES << "/conference.glb is not there";
  const std::string t = trace("hash", "diffuse", "conference");
  const double truth = replay(t, "--model cycle")["cycles_per_ray"].get<double>();
  for (const std::string order : {"image", "trace"}) {
    int covered = 0;
    double worst = 0;
    for (int seed = 1; seed <= 20; ++seed) {
      const auto s = replay(t, "--model sampled --units 16 --unit-rays 128 --sample-order " + order + " --sample-seed " +
                                   std::to_string(seed));
      const double lo = s["interval"][0].get<double>(), hi = s["interval"][1].get<double>();
      if (lo <= truth && truth <= hi) ++covered;
      worst = std::max(worst, std::abs(s["cycles_per_ray"].get<double>() / truth - 1));
      EXPECT_LT(s["rays_detailed"].get<double>(), s["rays"].get<double>()) << "the sample must be a sample";
      EXPECT_EQ(s["sample_order"], order);
      EXPECT_GE(s["sample_bands"].get<int>(), 1);
      EXPECT_EQ(s["unit_samples"].size(), s["units"].get<size_t>());
    }
    EXPECT_GE(covered, 19) << order << " order; cycle model: " << truth << " cycles/ray; largest error " << worst;
  }
}

// Image order on a primary trace 256 pixels wide with places of 64 rays
// (a quarter row each): four column bands, taken down the first, up the
// second, and so on, so that neighbouring strata lie one above the other.
TEST(Models, ImageOrderTakesColumnBandsInTurn) {
  const ts::TraceReader reader(trace("stack", "primary", "wide"));
  const auto store = ts::rtl::trace_ray_store(reader);
  ts::rtl::SampleOptions opt;
  opt.unit_rays = 64;
  const ts::rtl::SamplePlan plan = ts::rtl::plan_sample(*store, reader.header(), opt);
  ASSERT_EQ(plan.bands, 4u);
  ASSERT_EQ(plan.places, 256u * 48 / 64);
  ASSERT_EQ(plan.order.size(), plan.places - 1) << "every place but the last, which is always measured";
  auto pixel = [&](uint64_t rank) {
    const auto& p = plan.pixels[plan.order[rank]];
    return std::pair<double, double>{p.x_sum / p.rays, p.y_sum / p.rays};
  };
  for (std::size_t i = 0; i < plan.order.size(); ++i) {
    const int band = static_cast<int>(pixel(i).first / 64);
    EXPECT_EQ(band, static_cast<int>(i * 4 / plan.places)) << "rank " << i;
    if (i > 0 && band == static_cast<int>(pixel(i - 1).first / 64)) {
      const double dy = pixel(i).second - pixel(i - 1).second;
      EXPECT_EQ(dy, band % 2 == 0 ? 1.0 : -1.0) << "rank " << i << ": down even bands, up odd ones";
    }
  }
}

// The JSON of a sampled run less what may differ between runs of the same
// sample: timings and the thread count.
nlohmann::json answer(nlohmann::json j) {
  for (const char* k : {"sim_seconds", "sim_cpu_seconds", "wall_seconds", "threads"}) j.erase(k);
  return j;
}

// The same inputs and seed give the same answer, whatever the thread count,
// and a unit measures the same wherever and with whatever it is drawn: each
// is its own detailed run, so a sample in image order and one in trace
// order agree on the places they share.
TEST(Models, SampledIsTheSameForAnyThreadCountAndAUnitForAnySample) {
  const std::string t = trace("hash", "diffuse", "large");
  const std::string args = "--model sampled --units 8 --unit-rays 64 --warmup-rays 32 --sample-seed 3";
  const auto a = replay(t, args);
  ASSERT_EQ(a["exact"], false);
  EXPECT_EQ(a["threads"], 1);
  EXPECT_GT(a["wall_seconds"].get<double>(), 0.0);
  EXPECT_GT(a["sim_seconds"].get<double>(), 0.0);
  EXPECT_EQ(answer(replay(t, args)), answer(a));
  for (const char* threads : {"2", "3", "0"}) {
    const auto b = replay(t, args + " --threads " + threads);
    EXPECT_EQ(answer(b), answer(a)) << threads << " threads";
    EXPECT_GE(b["threads"].get<int>(), 1);
  }
  const ts::TraceReader reader(t);
  const auto store = ts::rtl::trace_ray_store(reader);
  ts::rtl::SampleOptions opt;
  opt.unit_rays = 64;
  opt.warmup_rays = 32;
  const uint64_t last = ts::rtl::place_count(store->size(), 64) - 1;
  ASSERT_GT(last, 90u);
  const std::vector<uint64_t> one = {5, 90, 17, last}, other = {last, 3, 17};
  double cpu = 0;
  opt.threads = 1;
  const auto m1 = ts::rtl::measure_places(*store, reader.header(), ts::rtl::Config(), opt, one, cpu);
  opt.threads = 3;
  const auto m2 = ts::rtl::measure_places(*store, reader.header(), ts::rtl::Config(), opt, other, cpu);
  ASSERT_EQ(m1.size(), 4u);
  ASSERT_EQ(m2.size(), 3u);
  for (std::size_t i = 0; i < one.size(); ++i) EXPECT_EQ(m1[i].place, one[i]);
  EXPECT_EQ(m1[2].cycles, m2[2].cycles);
  EXPECT_EQ(m1[2].events, m2[2].events);
  EXPECT_EQ(m1[3].cycles, m2[0].cycles);
  EXPECT_GT(m1[0].cycles, 0.0);
  EXPECT_EQ(m1[3].rays, store->size() - last * 64) << "the last place takes the rays left over";
}

// No false zero: a sample that would simulate as many rays as the trace
// holds runs the cycle model on every ray instead, and says so, in the JSON
// and in the text.
TEST(Models, SampledRunsTheCycleModelWhenTheSampleWouldCoverTheTrace) {
  const std::string t = trace("hash", "diffuse", "large");
  const auto c = replay(t, "--model cycle");
  for (const std::string args : {"--units 100000 --unit-rays 64", "--units 16 --target-error 0.0001 --unit-rays 64"}) {
    const auto s = replay(t, "--model sampled " + args);
    EXPECT_EQ(s["exact"], true) << args;
    EXPECT_EQ(s["cycles_per_ray"].get<double>(), c["cycles_per_ray"].get<double>()) << args;
    EXPECT_EQ(s["error_bound"].get<double>(), 0.0);
    EXPECT_NE(s.value("note", "").find("the cycle model ran on every ray"), std::string::npos) << s.dump();
  }
  const std::string text = run("replay " + t + " --quiet --model sampled --units 100000 --unit-rays 64");
  EXPECT_NE(text.find("the cycle model ran on every ray"), std::string::npos) << text;
  // A sample that leaves rays out is no such run.
  EXPECT_EQ(replay(t, "--model sampled --units 4 --unit-rays 64 --warmup-rays 32")["exact"], false);
}

// --heatmap: the OpenEXR file holds the three channels, and each channel
// adds up to the replay's own totals.
TEST(Models, HeatMapChannelsAddUpToTheReplayTotals) {
  const std::string t = trace("hash", "primary", "small");
  const std::string exr = (std::filesystem::temp_directory_path() /
                           ("trailsim_heat_" + std::to_string(::getpid()) + ".exr"))
                              .string();
  for (const char* model : {"cycle", "functional"}) {
    const auto j = replay(t, std::string("--model ") + model + " --heatmap " + exr);
    ASSERT_TRUE(j.contains("heatmap")) << model;
    const ts::ExrImage img = ts::read_exr(exr);
    EXPECT_EQ(img.width, 48u);
    EXPECT_EQ(img.height, 36u);
    std::map<std::string, double> sum;
    for (std::size_t c = 0; c < img.names.size(); ++c)
      for (float v : img.planes[c]) sum[img.names[c]] += v;
    ASSERT_EQ(sum.size(), 3u);
    EXPECT_DOUBLE_EQ(sum["nodes"], j["traversal"]["node_visits"].get<double>()) << model;
    EXPECT_DOUBLE_EQ(sum["hash_lookups"], j["lookups"]["hash"].get<double>()) << model;
    if (std::string(model) == "cycle") {  // every ray's latency, load to retire
      EXPECT_NEAR(sum["cycles"], j["ray_latency"]["mean"].get<double>() * j["rays"].get<double>(), 1.0);
    }
    EXPECT_GT(sum["cycles"], 0.0);
    EXPECT_TRUE(std::filesystem::exists(exr + ".f32.json"));
    EXPECT_EQ(std::filesystem::file_size(exr + ".f32"), 48u * 36u * 3u * sizeof(float));
  }
  // The sampled model has no per-ray answer: refused, and nothing written.
  std::filesystem::remove(exr);
  const int rc = std::system((std::string(TRAILSIM_BINARY) + " replay " + t + " --model sampled --quiet --heatmap " +
                              exr + " >/dev/null 2>&1")
                                 .c_str());
  EXPECT_NE(rc, 0);
  EXPECT_FALSE(std::filesystem::exists(exr));
  std::filesystem::remove(exr + ".f32");
  std::filesystem::remove(exr + ".f32.json");
}

// The issue's own case: conference diffuse 256x192 with the automatic
// camera (11,797 rays) and a target error of 2% used to simulate every unit
// and claim a bound of 0 while reading 2.0% off. Now it is the cycle model.
TEST(Models, SampledOnTheWholeConferenceTraceIsTheCycleModel) {
  if (!std::filesystem::exists(std::string(TRAILSIM_SHARED_SCENES) + "/conference.glb"))
    GTEST_SKIP() << "skipped: " << TRAILSIM_SHARED_SCENES << "/conference.glb is not there";
  const std::string t = (std::filesystem::temp_directory_path() /
                         ("trailsim_models_" + std::to_string(::getpid()) + "_conf256.trace"))
                            .string();
  run("capture " + std::string(TRAILSIM_SHARED_SCENES) + "/conference.glb --rays diffuse --method hash -o " + t);
  const auto c = replay(t, "--model cycle");
  const auto s = replay(t, "--model sampled --target-error 0.02");
  std::filesystem::remove(t);
  ASSERT_EQ(c["rays"], 11797);
  EXPECT_EQ(s["exact"], true);
  EXPECT_EQ(s["cycles_per_ray"].get<double>(), c["cycles_per_ray"].get<double>());
}

// The bias of a unit's edges is in the interval: with no detailed warm-up
// at all, every unit starts in an empty table and reads high (+15% on this
// trace); the bias probes measure that and the interval still holds the
// cycle model's answer. Without the probes it does not, which is what the
// probes are for.
TEST(Models, BiasProbesKeepTheIntervalHonestWithoutWarmUp) {
  if (!std::filesystem::exists(std::string(TRAILSIM_SHARED_SCENES) + "/conference.glb"))
    GTEST_SKIP() << "skipped: " << TRAILSIM_SHARED_SCENES << "/conference.glb is not there";
  const std::string t = trace("hash", "diffuse", "conference");
  const double truth = replay(t, "--model cycle")["cycles_per_ray"].get<double>();
  int with = 0, without = 0;
  double bias = 0;
  for (int seed = 1; seed <= 20; ++seed) {
    const std::string args = "--model sampled --units 16 --unit-rays 128 --warmup-rays 0 --sample-seed " +
                             std::to_string(seed);
    const auto a = replay(t, args);
    const auto b = replay(t, args + " --bias-probe-every 0");
    with += a["interval"][0].get<double>() <= truth && truth <= a["interval"][1].get<double>();
    without += b["interval"][0].get<double>() <= truth && truth <= b["interval"][1].get<double>();
    EXPECT_EQ(a["warmup_bias"]["probes"], 4);
    EXPECT_EQ(b["warmup_bias"]["probes"], 0);
    EXPECT_NE(b.value("note", "").find("leaves the warm-up's bias out"), std::string::npos);
    bias += a["warmup_bias"]["relative"].get<double>() / 20;
  }
  EXPECT_GT(bias, 0.02) << "units without warm-up start in an empty table and read high";
  EXPECT_GE(with, 18) << "with the probes; cycle model " << truth << " cycles/ray";
  EXPECT_LT(without, 18) << "without the probes the bias should show";
}

// The regression estimator on made-up units: an exact linear relation is
// recovered exactly, an auxiliary that is a multiple of another is left out,
// and with fewer than 16 units it is the ratio to events.
TEST(Models, RegressionEstimateOnKnownUnits) {
  std::vector<ts::rtl::UnitMeasure> u;
  double pool_x = 0, pool_c = 0;
  const uint64_t pool = 200;
  for (uint64_t p = 0; p < pool; ++p) {
    const double x = 1000 + 37.0 * double((p * 7919) % 101), c = 500 + 11.0 * double((p * 104729) % 53);
    pool_x += x;
    pool_c += c;
    if (p % 10 == 3) {
      ts::rtl::UnitMeasure m;
      m.place = p;
      m.events = x;
      m.compressed_bytes = c;
      m.cycles = 100 + 0.5 * x + 2 * c;
      u.push_back(m);
    }
  }
  ASSERT_EQ(u.size(), 20u);
  const auto r = ts::rtl::regression_estimate(u, pool, pool_x, pool_c);
  EXPECT_EQ(r.method, "regression");
  ASSERT_EQ(r.auxiliaries, (std::vector<std::string>{"events", "compressed_bytes"}));
  EXPECT_NEAR(r.total, 100.0 * pool + 0.5 * pool_x + 2 * pool_c, 1e-6 * r.total);
  EXPECT_NEAR(r.slope[0], 0.5, 1e-9);
  EXPECT_NEAR(r.slope[1], 2.0, 1e-9);
  EXPECT_NEAR(r.intercept, 100.0, 1e-6);
  EXPECT_LT(r.se, 1e-6 * r.total);
  EXPECT_EQ(r.dof, 17u);
  // Noise in y shows in the standard error.
  auto noisy = u;
  for (std::size_t i = 0; i < noisy.size(); ++i) noisy[i].cycles += (i % 2 ? 50.0 : -50.0);
  EXPECT_GT(ts::rtl::regression_estimate(noisy, pool, pool_x, pool_c).se, 100.0);
  // Compressed bytes a multiple of the events: one slope.
  auto collinear = u;
  for (auto& m : collinear) m.compressed_bytes = 3 * m.events;
  const auto rc = ts::rtl::regression_estimate(collinear, pool, pool_x, 3 * pool_x);
  EXPECT_EQ(rc.auxiliaries, std::vector<std::string>{"events"});
  // No compressed bytes (rays in memory): the events alone.
  EXPECT_EQ(ts::rtl::regression_estimate(u, pool, pool_x, -1).auxiliaries, std::vector<std::string>{"events"});
  // Few units: the ratio of cycles to events.
  const std::vector<ts::rtl::UnitMeasure> few(u.begin(), u.begin() + 8);
  const auto rr = ts::rtl::regression_estimate(few, pool, pool_x, pool_c);
  EXPECT_EQ(rr.method, "ratio");
  double sy = 0, sx = 0;
  for (const auto& m : few) {
    sy += m.cycles;
    sx += m.events;
  }
  EXPECT_NEAR(rr.total, sy / sx * pool_x, 1e-9 * rr.total);
  EXPECT_EQ(rr.dof, 7u);
}

TEST(Models, TargetErrorStopsBelowItsTarget) {
  const std::string t = trace("hash", "diffuse", "large");
  for (double target : {0.2, 0.05}) {
    const auto s = replay(t, "--model sampled --units 4 --unit-rays 64 --warmup-rays 32 --target-error " +
                                 std::to_string(target));
    EXPECT_LE(s["error_bound"].get<double>(), target) << s.dump();
  }
}

}  // namespace
