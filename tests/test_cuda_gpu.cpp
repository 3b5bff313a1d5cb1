// GPU tests (label "gpu"): the CUDA kernels against the golden host capture
// on a real device. Every test skips, saying why, where trailsim was built
// without CUDA or no CUDA device is present; tests/test_cuda_body.cpp runs
// the same kernel bodies on the host and needs neither.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/error.h"
#include "cuda/compare.h"
#include "cuda/host_reference.h"
#include "golden/golden.h"
#include "rays/rays.h"
#include "test_util.h"
#include "traces/capture.h"
#include "traces/trace.h"
#ifdef TRAILSIM_HAVE_CUDA
#include "cuda/cuda_capture.h"
#endif

using namespace ts;

#ifndef TRAILSIM_HAVE_CUDA

TEST(CudaGpu, Skipped) { GTEST_SKIP() << "skipped: trailsim built without CUDA"; }

#else

namespace {

#define REQUIRE_GPU()                                                   \
  do {                                                                  \
    std::string why_;                                                   \
    if (!cuda_device_available(&why_))                                  \
      GTEST_SKIP() << "skipped: no CUDA device (" << why_ << ")";       \
  } while (0)

const test::Built& scene() { return test::built("default"); }

RayBatch batch_of(RayType type, uint32_t w, uint32_t h) {
  RayOptions opt;
  opt.width = w;
  opt.height = h;
  opt.seed = 11;
  const test::Built& b = scene();
  return make_rays(type, b.scene, b.bvh, b.view(), opt);
}

uint64_t differences(const CudaCaptureResult& g, const cuda::HostCapture& h, const std::string& what) {
  EXPECT_EQ(g.records.size(), h.records.size()) << what;
  EXPECT_EQ(g.offsets.size(), g.records.size() + 1) << what;
  uint64_t bad = 0;
  for (std::size_t i = 0; i < std::min(g.records.size(), h.records.size()); ++i) {
    const std::string d = cuda::compare_ray(g.records[i], g.events_of(i), h.records[i], h.events_of(i));
    if (!d.empty() && ++bad <= 3) ADD_FAILURE() << what << " ray " << i << ": " << d;
  }
  return bad;
}

}  // namespace

TEST(CudaGpu, CaptureEqualsHostForEveryMethodAndRayType) {
  REQUIRE_GPU();
  const SceneView v = scene().view();
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = batch_of(type, 96, 64);
    for (const MethodConfig& cfg : all_method_configs()) {
      if (cfg.method == Method::Hash && cfg.blocks != 0 && cfg.blocks != kAllBlocks &&
          cfg.blocks != (kBlockUncle | kBlockGrandUncle | kBlockPostponed))
        continue;  // three hash variants are enough here; gpu_check.sh runs the defaults at full size
      const std::string what = std::string(ray_type_name(type)) + " " + cfg.name();
      const CudaCaptureResult g = cuda_capture(v, batch, cfg, 1u << 22);
      EXPECT_EQ(differences(g, cuda::host_capture(v, batch, cfg), what), 0u) << what;
      const CudaDeviceInfo& d = g.device;
      for (const RayRecord& r : g.records) {
        EXPECT_LT(r.sm, d.sm_count) << what;
        EXPECT_GE(r.clock_end, r.clock_start) << what;
      }
    }
  }
}

TEST(CudaGpu, SmallBuffersRetryAndStillAgree) {
  REQUIRE_GPU();
  const SceneView v = scene().view();
  const RayBatch batch = batch_of(RayType::Primary, 64, 48);
  const MethodConfig cfg{Method::Restart, 0};
  CudaCaptureOptions opt;
  opt.initial_events_per_ray = 16;
  opt.max_buffer_bytes = 16 * 16 * 500;  // about 250 rays a pass at 16 events: many blocks
  const CudaCaptureResult g = cuda_capture(v, batch, cfg, opt);
  EXPECT_GT(g.stats.overflowed_rays, 0u);
  EXPECT_GT(g.stats.passes, 2u);
  EXPECT_EQ(differences(g, cuda::host_capture(v, batch, cfg), "small buffers"), 0u);
}

TEST(CudaGpu, RayBeyondTheLimitFailsWithTheCountNeeded) {
  REQUIRE_GPU();
  const SceneView v = scene().view();
  const RayBatch batch = batch_of(RayType::Primary, 32, 24);
  try {
    cuda_capture(v, batch, MethodConfig{Method::Restart, 0}, 12u);
    FAIL() << "no ray needs more than 12 events?";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), testing::HasSubstr("need more than --max-events-per-ray 12 events"));
    EXPECT_THAT(e.what(), testing::HasSubstr("the largest needs"));
  }
}

TEST(CudaGpu, TimingKernelFindsTheRecordedHits) {
  REQUIRE_GPU();
  const SceneView v = scene().view();
  for (RayType type : {RayType::Primary, RayType::Shadow}) {
    const RayBatch batch = batch_of(type, 64, 48);
    for (const MethodConfig& cfg : {MethodConfig{Method::Stack, 0}, MethodConfig{Method::Hash, kAllBlocks}}) {
      CudaTimingOptions opt;
      opt.min_seconds = 0.01;
      const CudaTiming t = cuda_time_rays(v, batch, cfg, opt);
      EXPECT_GT(t.rays_per_second, 0.0);
      EXPECT_GE(t.launches, opt.min_launches);
      const cuda::HostCapture h = cuda::host_capture(v, batch, cfg);
      ASSERT_EQ(t.hits.size(), h.records.size());
      for (std::size_t i = 0; i < t.hits.size(); ++i) {
        EXPECT_EQ(t.hits[i].prim, h.records[i].prim) << cfg.name() << " ray " << i;
        EXPECT_TRUE(cuda::same_bits(&t.hits[i].t, &h.records[i].t, sizeof(float))) << cfg.name() << " ray " << i;
      }
    }
  }
}

TEST(CudaGpu, TraceFileCarriesTheDeviceAndTheHostEvents) {
  REQUIRE_GPU();
  const test::Built& b = scene();
  const SceneView v = b.view();
  const RayBatch batch = batch_of(RayType::Diffuse, 48, 32);
  const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed | kBlockResume};
  const std::string path =
      (std::filesystem::temp_directory_path() / ("trailsim_test_cuda_gpu_" + std::to_string(::getpid()) + ".trace"))
          .string();
  CaptureOptions opt;
  opt.config = cfg;
  opt.chunk_rays = 200;
  const CaptureResult r = capture_cuda(v, batch, make_trace_header("default", b.bvh, &b.hash, cfg, batch), path, opt);
  EXPECT_EQ(r.rays, batch.rays.size());
  const TraceReader tr(path);
  EXPECT_EQ(tr.header().producer, "cuda");
  EXPECT_FALSE(tr.header().device_name.empty());
  EXPECT_GT(tr.header().sm_count, 0u);
  EXPECT_GT(tr.header().runtime_version, 0u);
  const cuda::HostCapture h = cuda::host_capture(v, batch, cfg);
  TraceChunk c;
  std::size_t i = 0, bad = 0;
  for (std::size_t k = 0; k < tr.chunk_count(); ++k) {
    tr.read_chunk(k, c);
    for (std::size_t j = 0; j < c.rays.size(); ++j, ++i) {
      const std::string d = cuda::compare_ray(c.rays[j], c.events_of(j), h.records[i], h.events_of(i));
      if (!d.empty() && ++bad <= 3) ADD_FAILURE() << "ray " << i << ": " << d;
    }
  }
  EXPECT_EQ(i, batch.rays.size());
  EXPECT_EQ(bad, 0u);
  std::filesystem::remove(path);
}

#endif
