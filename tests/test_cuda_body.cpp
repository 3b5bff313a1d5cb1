// The CUDA kernels' per-ray bodies (cuda/kernel_body.h) and the capture
// driver (cuda/capture_driver.h) run on the host, no GPU needed: every event
// stream must equal the golden host capture (trace_one with RecordingHooks),
// overflow of the per-ray buffer must be detected and retried or refused,
// and the build's register report (regs.json) must list every kernel.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "cuda/capture_driver.h"
#include "cuda/compare.h"
#include "cuda/host_reference.h"
#include "cuda/kernel_body.h"
#include "cuda/kernel_names.h"
#include "golden/golden.h"
#include "rays/rays.h"
#include "test_util.h"
#include "traces/capture.h"
#include "traces/trace.h"
#ifdef TRAILSIM_HAVE_CUDA
#include "cuda/cuda_capture.h"
#endif

using namespace ts;
using ts::cuda::HostCapture;

namespace {

/// The built-in default scene; while the procedural scenes are not there,
/// the bunny from ../shared/scenes.
const test::Built* scene_or_null(std::string* which) {
  static const test::Built* b = nullptr;
  static std::string name;
  if (!b) {
    try {
      b = &test::built("default");
      name = "default";
    } catch (const UserError&) {
      if (std::filesystem::exists(test::shared_scene("bunny.glb"))) {
        b = &test::built(test::shared_scene("bunny.glb"));
        name = "bunny.glb";
      }
    }
  }
  if (which) *which = name;
  return b;
}

#define REQUIRE_SCENE(var)                                                                              \
  const test::Built* var = scene_or_null(nullptr);                                                      \
  if (!var) GTEST_SKIP() << "skipped: no 'default' procedural scene and no ../shared/scenes/bunny.glb"

RayBatch small_batch(const test::Built& b, RayType type, uint32_t w = 40, uint32_t h = 30) {
  RayOptions opt;
  opt.width = w;
  opt.height = h;
  opt.seed = 7;
  return make_rays(type, b.scene, b.bvh, b.view(), opt);
}

std::vector<MethodConfig> configs() {
  return {{Method::Stack, 0},
          {Method::Restart, 0},
          {Method::Parent, 0},
          {Method::Hash, 0},
          {Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed},
          {Method::Hash, kAllBlocks}};
}

/// record_slot<M> for a method known at run time (the kernels fix it at
/// compile time, one kernel each).
bool record_slot_any(Method m, const cuda::RecordArgs& a, uint32_t k) {
  switch (m) {
    case Method::Stack: return cuda::record_slot<Method::Stack>(a, k);
    case Method::Restart: return cuda::record_slot<Method::Restart>(a, k);
    case Method::Parent: return cuda::record_slot<Method::Parent>(a, k);
    case Method::Hash: return cuda::record_slot<Method::Hash>(a, k);
  }
  return false;
}

void time_slot_any(Method m, const cuda::TimingArgs& a, uint32_t i) {
  switch (m) {
    case Method::Stack: return cuda::time_slot<Method::Stack>(a, i);
    case Method::Restart: return cuda::time_slot<Method::Restart>(a, i);
    case Method::Parent: return cuda::time_slot<Method::Parent>(a, i);
    case Method::Hash: return cuda::time_slot<Method::Hash>(a, i);
  }
}

/// The GPU backend's passes, run on the host with the kernels' bodies: slots
/// of `cap` events, the recording body per slot, pack_offsets, the
/// compaction body per slot. `pass_rays_at_1024` bounds a pass as a memory
/// budget would (fewer rays for bigger buffers).
class HostBackend final : public cuda::RecordBackend {
 public:
  HostBackend(const SceneView& v, const RayBatch& b, const MethodConfig& cfg, uint64_t budget_events)
      : view_(v), batch_(b), cfg_(cfg), budget_(budget_events) {}
  uint32_t pass_capacity(uint32_t cap) override {
    return static_cast<uint32_t>(std::max<uint64_t>(1, budget_ / cap));
  }
  void record(std::span<const uint32_t> ids, uint32_t cap, cuda::PassOutput& out) override {
    const uint32_t n = static_cast<uint32_t>(ids.size());
    EXPECT_LE(n, pass_capacity(cap));
    std::vector<Event> slots(static_cast<std::size_t>(n) * cap);
    out.recs.resize(n);
    out.overflow.resize(n);
    cuda::RecordArgs a;
    a.scene = view_;
    a.rays = batch_.rays.data();
    a.pixel = batch_.pixel.data();
    a.resume = batch_.resume.empty() ? nullptr : batch_.resume.data();
    a.resume_count = static_cast<uint32_t>(batch_.resume.size());
    a.ids = ids.data();
    a.n = n;
    a.cap = cap;
    a.blocks = cfg_.blocks;
    a.any_hit = batch_.type == RayType::Shadow;
    a.slots = slots.data();
    a.recs = out.recs.data();
    a.overflow = out.overflow.data();
    out.overflowed = out.max_count = 0;
    for (uint32_t k = 0; k < n; ++k) {
      if (record_slot_any(cfg_.method, a, k)) {  // what the kernel's atomics do
        ++out.overflowed;
        out.max_count = std::max(out.max_count, out.recs[k].event_count);
      }
    }
    const std::vector<uint64_t> off = cuda::pack_offsets(out.recs, out.overflow);
    out.events.resize(off[n]);
    cuda::CompactArgs c;
    c.slots = slots.data();
    c.recs = out.recs.data();
    c.overflow = out.overflow.data();
    c.offsets = off.data();
    c.n = n;
    c.cap = cap;
    c.packed = out.events.data();
    for (uint32_t k = 0; k < n; ++k) cuda::compact_slot(c, k, 0, 1);
    ++passes_;
  }
  int passes_ = 0;

 private:
  const SceneView& view_;
  const RayBatch& batch_;
  MethodConfig cfg_;
  uint64_t budget_;
};

/// Runs the driver over the host backend and collects the rays in order.
HostCapture drive(HostBackend& be, std::size_t rays, const cuda::DriverOptions& opt, cuda::DriverStats* st) {
  HostCapture c;
  c.offsets.push_back(0);
  uint64_t expect_first = 0;
  *st = cuda::run_capture(be, rays, opt,
                          [&](uint64_t first, std::span<const RayRecord> recs, std::span<const Event> ev,
                              std::span<const uint64_t> off) {
                            EXPECT_EQ(first, expect_first) << "blocks come in ray order";
                            EXPECT_EQ(off.size(), recs.size() + 1);
                            EXPECT_EQ(off.back(), ev.size());
                            expect_first += recs.size();
                            const uint64_t base = c.events.size();
                            c.records.insert(c.records.end(), recs.begin(), recs.end());
                            c.events.insert(c.events.end(), ev.begin(), ev.end());
                            for (std::size_t k = 1; k < off.size(); ++k) c.offsets.push_back(base + off[k]);
                          });
  return c;
}

/// Number of rays of `a` that differ from `b`; adds the first few to the
/// failure message.
uint64_t count_differences(const HostCapture& a, const HostCapture& b, const std::string& what) {
  EXPECT_EQ(a.records.size(), b.records.size()) << what;
  uint64_t bad = 0;
  for (std::size_t i = 0; i < std::min(a.records.size(), b.records.size()); ++i) {
    const std::string d = cuda::compare_ray(a.records[i], a.events_of(i), b.records[i], b.events_of(i));
    if (d.empty()) continue;
    if (++bad <= 3) ADD_FAILURE() << what << " ray " << i << ": " << d;
  }
  return bad;
}

}  // namespace

TEST(CudaBody, RecordingBodyEqualsGoldenCaptureForEveryMethodAndRayType) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = small_batch(*b, type);
    ASSERT_FALSE(batch.rays.empty());
    for (const MethodConfig& cfg : configs()) {
      const std::string what = std::string(ray_type_name(type)) + " " + cfg.name();
      const HostCapture gold = cuda::host_capture(v, batch, cfg, 2);
      // The kernel's body, slot k = ray k, with room for every event.
      uint32_t most = 0;
      for (const RayRecord& r : gold.records) most = std::max(most, r.event_count);
      const uint32_t cap = most + 1;
      const uint32_t n = static_cast<uint32_t>(batch.rays.size());
      std::vector<Event> slots(static_cast<std::size_t>(n) * cap);
      std::vector<RayRecord> recs(n);
      std::vector<uint8_t> over(n, 7);
      cuda::RecordArgs a;
      a.scene = v;
      a.rays = batch.rays.data();
      a.pixel = batch.pixel.data();
      a.resume = batch.resume.empty() ? nullptr : batch.resume.data();
      a.resume_count = static_cast<uint32_t>(batch.resume.size());
      a.n = n;
      a.cap = cap;
      a.blocks = cfg.blocks;
      a.any_hit = type == RayType::Shadow;
      a.slots = slots.data();
      a.recs = recs.data();
      a.overflow = over.data();
      for (uint32_t k = 0; k < n; ++k) EXPECT_FALSE(record_slot_any(cfg.method, a, k)) << what;
      HostCapture body;
      body.offsets.push_back(0);
      for (uint32_t k = 0; k < n; ++k) {
        EXPECT_EQ(over[k], 0) << what;
        EXPECT_EQ(recs[k].sm, 0u);
        EXPECT_EQ(recs[k].clock_start, 0u);
        EXPECT_EQ(recs[k].clock_end, 0u);
        body.records.push_back(recs[k]);
        body.events.insert(body.events.end(), slots.begin() + std::size_t(k) * cap,
                           slots.begin() + std::size_t(k) * cap + recs[k].event_count);
        body.offsets.push_back(body.events.size());
      }
      EXPECT_EQ(count_differences(body, gold, what), 0u) << what;
    }
  }
}

TEST(CudaBody, ResumeBlockStartsSecondaryRaysInTheirPrimaryLeaf) {
  // The resume block is the one place where the kernel picks a start other
  // than the root: check the rule matches trace_one's and that it matters.
  REQUIRE_SCENE(b);
  const RayBatch batch = small_batch(*b, RayType::Diffuse);
  ASSERT_FALSE(batch.resume.empty());
  const MethodConfig with{Method::Hash, kAllBlocks}, without{Method::Hash, kAllBlocks & ~kBlockResume};
  std::size_t started_in_leaf = 0;
  for (uint32_t i = 0; i < batch.rays.size(); ++i) {
    const ResumePoint* s = cuda::ray_start(with.method, with.blocks, batch.resume.data(),
                                           static_cast<uint32_t>(batch.resume.size()), i);
    ASSERT_EQ(s, &batch.resume[i]);
    EXPECT_EQ(cuda::ray_start(without.method, without.blocks, batch.resume.data(),
                              static_cast<uint32_t>(batch.resume.size()), i),
              nullptr);
    EXPECT_EQ(cuda::ray_start(Method::Stack, kAllBlocks, batch.resume.data(),
                              static_cast<uint32_t>(batch.resume.size()), i),
              nullptr);
    if (s->valid) ++started_in_leaf;
  }
  EXPECT_GT(started_in_leaf, 0u);
}

TEST(CudaBody, TinyBufferOverflowIsDetectedAndCounted) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  const RayBatch batch = small_batch(*b, RayType::Primary, 24, 16);
  const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed};
  const HostCapture gold = cuda::host_capture(v, batch, cfg, 1);
  constexpr uint32_t kCap = 8, kGuard = 4;
  const Event sentinel{0xee, 0xee, 0xeeee, -12345, 0xdeadbeefull};
  uint32_t overflowed = 0;
  for (uint32_t i = 0; i < batch.rays.size(); ++i) {
    std::vector<Event> buf(kCap + kGuard, sentinel);
    RayRecord rec;
    const bool over = cuda::capture_one_ray(v, batch.rays[i], cuda::ray_params(cfg.method, cfg.blocks, false), nullptr,
                                            buf.data(), kCap, &rec);
    const uint32_t need = gold.records[i].event_count;
    EXPECT_EQ(rec.event_count, need) << "ray " << i << ": the count goes on past the buffer";
    EXPECT_EQ(over, need > kCap) << "ray " << i;
    const auto g = gold.events_of(i);
    for (uint32_t e = 0; e < std::min(need, kCap); ++e) EXPECT_TRUE(cuda::same_event(buf[e], g[e])) << "ray " << i;
    for (uint32_t e = kCap; e < kCap + kGuard; ++e)
      EXPECT_TRUE(cuda::same_event(buf[e], sentinel)) << "ray " << i << " wrote past its buffer";
    if (over) ++overflowed;
  }
  EXPECT_GT(overflowed, 0u) << "no ray needs more than 8 events: the test does not test overflow";
}

TEST(CudaBody, DriverRetriesOverflowedRaysWithABiggerBuffer) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  for (const MethodConfig& cfg : {MethodConfig{Method::Restart, 0}, MethodConfig{Method::Hash, kAllBlocks}}) {
    for (RayType type : {RayType::Primary, RayType::Diffuse}) {
      const RayBatch batch = small_batch(*b, type);
      const HostCapture gold = cuda::host_capture(v, batch, cfg, 2);
      uint32_t most = 0;
      for (const RayRecord& r : gold.records) most = std::max(most, r.event_count);
      // 16 slots first, a budget of 16 * 37 events per pass: many blocks,
      // many retries, in smaller passes as the buffer grows.
      HostBackend be(v, batch, cfg, 16 * 37);
      cuda::DriverOptions opt;
      opt.initial_events_per_ray = 16;
      opt.max_events_per_ray = 1u << 20;
      cuda::DriverStats st;
      const HostCapture got = drive(be, batch.rays.size(), opt, &st);
      const std::string what = std::string(ray_type_name(type)) + " " + cfg.name();
      EXPECT_EQ(count_differences(got, gold, what), 0u) << what;
      EXPECT_GT(st.overflowed_rays, 0u) << what;
      EXPECT_EQ(st.max_events, most) << what;
      EXPECT_GE(st.largest_cap, most) << what;
      EXPECT_EQ(st.passes, static_cast<uint32_t>(be.passes_)) << what;
      EXPECT_GT(st.passes, (batch.rays.size() + 36) / 37) << what;
    }
  }
}

TEST(CudaBody, DriverRefusesRaysBeyondTheLimitWithTheCountNeeded) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  const RayBatch batch = small_batch(*b, RayType::Primary, 24, 16);
  const MethodConfig cfg{Method::Restart, 0};
  const HostCapture gold = cuda::host_capture(v, batch, cfg, 1);
  uint32_t most = 0, beyond = 0;
  for (const RayRecord& r : gold.records) {
    most = std::max(most, r.event_count);
    if (r.event_count > 20) ++beyond;
  }
  ASSERT_GT(beyond, 0u);
  HostBackend be(v, batch, cfg, 1u << 20);  // one block holds every ray
  cuda::DriverOptions opt;
  opt.initial_events_per_ray = 8;
  opt.max_events_per_ray = 20;
  cuda::DriverStats st;
  try {
    drive(be, batch.rays.size(), opt, &st);
    FAIL() << "a ray needing " << most << " events passed a limit of 20";
  } catch (const UserError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, testing::HasSubstr(std::to_string(beyond) + " of rays 0.."));
    EXPECT_THAT(m, testing::HasSubstr("more than --max-events-per-ray 20 events"));
    EXPECT_THAT(m, testing::HasSubstr("the largest needs " + std::to_string(most)));
  }
}

TEST(CudaBody, DriverHandlesAnEmptyBatchAndOneRayPasses) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  const RayBatch batch = small_batch(*b, RayType::Shadow, 8, 6);
  const MethodConfig cfg{Method::Parent, 0};
  cuda::DriverStats st;
  HostBackend empty(v, batch, cfg, 64);
  const HostCapture none = drive(empty, 0, {}, &st);
  EXPECT_TRUE(none.records.empty());
  EXPECT_EQ(st.passes, 0u);
  // A budget below one buffer still makes progress, one ray per pass.
  HostBackend tiny(v, batch, cfg, 1);
  cuda::DriverOptions opt;
  opt.initial_events_per_ray = 4;
  const HostCapture got = drive(tiny, batch.rays.size(), opt, &st);
  EXPECT_EQ(count_differences(got, cuda::host_capture(v, batch, cfg, 1), "one ray per pass"), 0u);
}

TEST(CudaBody, TimingBodyFindsTheSameHits) {
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = small_batch(*b, type);
    for (const MethodConfig& cfg : configs()) {
      const HostCapture gold = cuda::host_capture(v, batch, cfg, 2);
      std::vector<cuda::TimedHit> hits(batch.rays.size());
      cuda::TimingArgs a;
      a.scene = v;
      a.rays = batch.rays.data();
      a.resume = batch.resume.empty() ? nullptr : batch.resume.data();
      a.resume_count = static_cast<uint32_t>(batch.resume.size());
      a.n = static_cast<uint32_t>(batch.rays.size());
      a.blocks = cfg.blocks;
      a.any_hit = type == RayType::Shadow;
      a.hits = hits.data();
      for (uint32_t i = 0; i < a.n; ++i) time_slot_any(cfg.method, a, i);
      for (uint32_t i = 0; i < a.n; ++i) {
        EXPECT_EQ(hits[i].prim, gold.records[i].prim) << cfg.name() << " ray " << i;
        EXPECT_TRUE(cuda::same_bits(&hits[i].t, &gold.records[i].t, sizeof(float))) << cfg.name() << " ray " << i;
      }
    }
  }
}

TEST(CudaBody, BodyEqualsTheHostTraceFile) {
  // End to end on the host side: what `trailsim capture --device cpu` writes
  // (capture_host, TraceWriter, TraceReader) is what the kernel body records.
  REQUIRE_SCENE(b);
  const SceneView v = b->view();
  const RayBatch batch = small_batch(*b, RayType::Diffuse);
  const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed | kBlockResume};
  const std::string path =
      (std::filesystem::temp_directory_path() / ("trailsim_test_cuda_body_" + std::to_string(::getpid()) + ".trace"))
          .string();
  TraceHeader h = make_trace_header("test", b->bvh, &b->hash, cfg, batch);
  CaptureOptions opt;
  opt.config = cfg;
  opt.chunk_rays = 100;
  opt.threads = 2;
  capture_host(v, batch, h, path, opt);
  HostBackend be(v, batch, cfg, 1u << 16);
  cuda::DriverStats st;
  const HostCapture body = drive(be, batch.rays.size(), {}, &st);
  const TraceReader r(path);
  TraceChunk c;
  std::size_t i = 0, bad = 0;
  for (std::size_t k = 0; k < r.chunk_count(); ++k) {
    r.read_chunk(k, c);
    for (std::size_t j = 0; j < c.rays.size(); ++j, ++i) {
      ASSERT_LT(i, body.records.size());
      const std::string d = cuda::compare_ray(body.records[i], body.events_of(i), c.rays[j], c.events_of(j));
      if (!d.empty() && ++bad <= 3) ADD_FAILURE() << "ray " << i << ": " << d;
    }
  }
  EXPECT_EQ(i, batch.rays.size());
  EXPECT_EQ(bad, 0u);
  std::filesystem::remove(path);
}

TEST(CudaRegs, ReportListsEveryKernelWithARegisterCount) {
#ifndef TRAILSIM_HAVE_CUDA
  GTEST_SKIP() << "skipped: trailsim built without CUDA, so there is no regs.json";
#else
  const std::string path = TRAILSIM_REGS_JSON;
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " missing: building trailsim_cuda writes it";
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("format"), "trailsim-regs");
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("threads_per_block"), cuda::kRayBlockThreads);
  const auto& archs = j.at("architectures");
  ASSERT_FALSE(archs.empty()) << "no architecture was compiled";
  for (const auto& arch : archs) {
    for (const cuda::KernelName& k : cuda::kKernels) {
      const nlohmann::json* found = nullptr;
      for (const auto& e : j.at("kernels"))
        if (e.at("name") == k.symbol && e.at("arch") == arch) found = &e;
      ASSERT_NE(found, nullptr) << k.symbol << " for " << arch << " is not in " << path;
      const nlohmann::json& e = *found;
      EXPECT_GT(e.at("registers").get<int>(), 0) << k.symbol;
      EXPECT_LE(e.at("registers").get<int>(), 255) << k.symbol;
      EXPECT_EQ(e.at("method"), k.method) << k.symbol;
      EXPECT_EQ(e.at("kind"), k.kind) << k.symbol;
      EXPECT_GE(e.at("spill_store_bytes").get<int>(), 0);
      EXPECT_GE(e.at("spill_load_bytes").get<int>(), 0);
      // The stack method keeps a 64-entry node stack per thread; the recording
      // kernel also keeps each entry's key and level (for the trace), the
      // timing kernel (NullHooks, no keys tracked) only the references.
      if (std::string(k.method) == "stack") {
        const bool recording = std::string(k.kind) == "recording";
        const int want = int(kStackEntries * (sizeof(NodeRef) + (recording ? sizeof(uint64_t) + sizeof(uint16_t) : 0)));
        EXPECT_GE(e.at("stack_frame_bytes").get<int>(), want) << k.symbol;
      }
    }
  }
  EXPECT_EQ(j.at("kernels").size(), archs.size() * cuda::kKernels.size());
#endif
}

TEST(CudaRegs, RegsCommandPrintsKernelsAndStateBits) {
  if (!std::filesystem::exists(TRAILSIM_BINARY)) GTEST_SKIP() << "skipped: " << TRAILSIM_BINARY << " not built";
  std::string which;
  if (!scene_or_null(&which)) GTEST_SKIP() << "skipped: no scene";
  const std::string scene = which == "default" ? "default" : test::shared_scene(which);
  const std::string cmd = std::string(TRAILSIM_BINARY) + " regs '" + scene + "' --json 2>/dev/null";
  std::FILE* f = ::popen(cmd.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.append(buf, n);
  const int status = ::pclose(f);
#ifndef TRAILSIM_HAVE_CUDA
  EXPECT_NE(status, 0) << "regs without CUDA must fail with a clear error";
#else
  ASSERT_EQ(status, 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("regs").at("kernels").size(), j.at("regs").at("architectures").size() * cuda::kKernels.size());
  const auto& st = j.at("state");
  ASSERT_EQ(st.size(), 4u);
  const uint32_t depth = j.at("depth");
  for (const auto& s : st) {
    EXPECT_GT(s.at("total_bits").get<uint32_t>(), 0u);
    if (s.at("method") == "hash" || s.at("method") == "restart") {
      EXPECT_EQ(s.at("bits").at("key"), depth + 1);
    }
    if (s.at("method") != "stack") {
      EXPECT_EQ(s.at("bits").at("trail"), depth);
    }
  }
#endif
}

#ifdef TRAILSIM_HAVE_CUDA
TEST(CudaDevice, AvailabilityGivesAReasonWhenThereIsNoDevice) {
  std::string why = "unchanged";
  const bool ok = cuda_device_available(&why);
  const bool nodes = std::filesystem::exists("/dev/nvidiactl") || std::filesystem::exists("/dev/nvidia0") ||
                     std::filesystem::exists("/dev/dxg");
  if (!nodes) {
    EXPECT_FALSE(ok) << "no /dev/nvidia* device nodes, yet a CUDA device is reported";
  }
  if (ok) {
    EXPECT_TRUE(why.empty());
    const CudaDeviceInfo d = cuda_device_info();
    EXPECT_FALSE(d.name.empty());
    EXPECT_GT(d.sm_count, 0u);
  } else {
    std::cout << "cuda_device_available: false: " << why << "\n";
    EXPECT_FALSE(why.empty());
    EXPECT_NE(why, "unchanged");
    EXPECT_EQ(cuda_capture_available(nullptr), false);
    // Every entry point refuses in words, not with a crash.
    const test::Built* b = scene_or_null(nullptr);
    if (b) {
      const RayBatch batch = small_batch(*b, RayType::Primary, 4, 4);
      try {
        cuda_capture(b->view(), batch, MethodConfig{Method::Stack, 0}, 1024u);
        ADD_FAILURE() << "cuda_capture ran without a device";
      } catch (const UserError& e) {
        EXPECT_THAT(e.what(), testing::HasSubstr("no GPU capture possible"));
      }
    }
  }
}
#endif
