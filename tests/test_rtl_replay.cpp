// The unit model over a trace file: the TraceReader-backed ray source gives
// the same results as the rays in memory, and `trailsim replay` / `trailsim
// config` do what their help says.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "golden/stats.h"
#include "rtl_model/source/trace_source.h"
#include "test_rtl_util.h"
#include "traces/trace.h"

namespace ts::rtl::test {
namespace {

namespace fs = std::filesystem;

// A toy tree's rays written as a trace file; removed when the test ends.
struct TraceFile {
  fs::path path;
  std::unique_ptr<Workload> w;
  ~TraceFile() {
    std::error_code ec;
    fs::remove(path, ec);
  }
};

std::unique_ptr<TraceFile> write_trace(Method m, uint32_t blocks, int rays, uint32_t rays_per_chunk) {
  static const Toy t = [] {
    uint32_t x = 0;
    return build(complete(4, false, &x));
  }();
  std::vector<Ray> rs;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  for (int i = 0; i < rays; ++i) {
    Ray r = x_ray();
    r.org.y = u(rng);
    r.org.z = u(rng);
    rs.push_back(r);
  }
  auto f = std::make_unique<TraceFile>();
  f->w = record(t, m, blocks, rs);
  f->path = fs::temp_directory_path() / fmt::format("trailsim_rtl_{}_{}.trace", ::getpid(), method_name(m));
  f->w->header.ray_count = static_cast<uint64_t>(rays);
  f->w->header.producer = "cpu";
  TraceWriter wr(f->path.string(), f->w->header, rays_per_chunk, 1);
  for (std::size_t i = 0; i < f->w->source.size(); ++i) wr.add_ray(f->w->source.record(i), f->w->source.events_of(i));
  wr.finish();
  return f;
}

nlohmann::json without_host(nlohmann::json j) {
  for (const char* k : {"sim_seconds", "sim_cpu_seconds", "node_visits_per_second", "host"}) j.erase(k);
  return j;
}

TEST(RtlReplay, TraceFileSourceGivesTheSameResultsAsMemory) {
  for (Method m : {Method::Hash, Method::Stack}) {
    // Chunks of 8 rays: 32 ray slots hold rays of several chunks at once, so
    // the source's chunk buffer is decoded into again while slots hold rays
    // of the chunks before (their events must be the slots' own).
    auto f = write_trace(m, kBlockPostponed | kBlockUncle, 300, 8);
    const TraceReader reader(f->path.string());
    ASSERT_GT(reader.chunk_count(), 1u);
    TraceRaySource src(reader);
    EXPECT_EQ(src.size_hint(), 300u);
    const nlohmann::json from_file = make_model("cycle")->run(src, reader.header(), Config());
    // The in-memory run knows the triangle -> primitive map; results agree anyway.
    const nlohmann::json from_memory = run_cycle(*f->w, Config());
    SCOPED_TRACE(method_name(m));
    EXPECT_EQ(json_diff(without_host(from_file), without_host(from_memory)), "");
    EXPECT_EQ(from_file["rays"].get<uint64_t>(), 300u);

    TraceRaySource first(reader, 70);
    const nlohmann::json part = make_model("cycle")->run(first, reader.header(), Config());
    EXPECT_EQ(part["rays"].get<uint64_t>(), 70u);
  }
}

// Runs the trailsim program; returns its exit status and stdout (stderr in err).
int run_cli(const std::string& args, std::string* out, std::string* err) {
  const fs::path o = fs::temp_directory_path() / fmt::format("trailsim_rtl_cli_{}.out", ::getpid());
  const fs::path e = fs::temp_directory_path() / fmt::format("trailsim_rtl_cli_{}.err", ::getpid());
  const std::string cmd = fmt::format("'{}' {} > '{}' 2> '{}'", TRAILSIM_BINARY, args, o.string(), e.string());
  const int rc = std::system(cmd.c_str());
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  *out = slurp(o);
  *err = slurp(e);
  fs::remove(o);
  fs::remove(e);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

#define TS_REQUIRE_BINARY()                                                                    \
  do {                                                                                         \
    if (!fs::exists(TRAILSIM_BINARY)) GTEST_SKIP() << "the trailsim program is not built yet"; \
  } while (0)

TEST(RtlReplay, ConfigCommandPrintsAndChecks) {
  TS_REQUIRE_BINARY();
  std::string out, err;
  ASSERT_EQ(run_cli("config --defaults", &out, &err), 0) << err;
  EXPECT_EQ(nlohmann::json::parse(out), default_config_json());
  ASSERT_EQ(run_cli("config --describe", &out, &err), 0) << err;
  EXPECT_NE(out.find("memory.latency"), std::string::npos);
  EXPECT_NE(out.find("cycles"), std::string::npos);

  const fs::path bad = fs::temp_directory_path() / fmt::format("trailsim_rtl_bad_{}.json", ::getpid());
  {
    std::ofstream(bad) << R"({"box": {"latency": 0}})";
  }
  EXPECT_EQ(run_cli("config --check '" + bad.string() + "'", &out, &err), 2);
  EXPECT_NE(err.find("'box.latency' = 0 is out of range"), std::string::npos) << err;
  fs::remove(bad);
}

TEST(RtlReplay, ReplayCommandPrintsTheStatistics) {
  TS_REQUIRE_BINARY();
  auto f = write_trace(Method::Hash, kBlockPostponed | kBlockUncle | kBlockGrandUncle, 100, 32);
  std::string out, err;
  ASSERT_EQ(run_cli("replay '" + f->path.string() + "' --model cycle --json --quiet --rays 40", &out, &err), 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  for (const char* k : {"model", "rays", "cycles", "cycles_per_ray", "rays_per_cycle", "units", "lookups", "backtracks",
                        "memory", "state_bits_per_ray", "sim_seconds", "node_visits_per_second", "config", "registers",
                        "trace"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["model"], "cycle");
  EXPECT_EQ(j["rays"].get<uint64_t>(), 40u);
  for (const char* k : {"hash", "postponed", "uncle", "grand_uncle", "restart_nodes", "parent_steps"})
    EXPECT_TRUE(j["lookups"].contains(k)) << k;
  for (const char* k : {"0", "1", "2", "3+"}) EXPECT_TRUE(j["backtracks"].contains(k)) << k;
  for (const char* k : {"nodes", "leaves", "triangles", "hash", "stack"}) {
    EXPECT_TRUE(j["memory"][k].contains("bytes")) << k;
    EXPECT_TRUE(j["memory"][k].contains("hit_rate")) << k;
  }
  EXPECT_TRUE(j["units"]["box_test"].contains("busy_cycles"));
  EXPECT_TRUE(j["units"]["dispatcher"]["stalls"].contains("slots_full"));

  // Text output, a config override and the refusals.
  ASSERT_EQ(run_cli("replay '" + f->path.string() + "' --quiet --set memory.latency=400 --set hash.placement=sram", &out,
                    &err),
            0)
      << err;
  EXPECT_NE(out.find("cycles_per_ray"), std::string::npos);
  EXPECT_NE(out.find("registers.trail"), std::string::npos);
  EXPECT_EQ(run_cli("replay '" + f->path.string() + "' --quiet --set box.latncy=3", &out, &err), 2);
  EXPECT_NE(err.find("did you mean 'box.latency'"), std::string::npos) << err;
  EXPECT_NE(run_cli("replay '" + f->path.string() + "' --model no-such-model", &out, &err), 0);
}

}  // namespace
}  // namespace ts::rtl::test
