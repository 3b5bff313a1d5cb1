// The GPU capture and timing: device memory, uploads, the CUDA backend of the
// capture driver, and the trace writer glue. Compiled by the host compiler
// against the CUDA runtime API; the kernels are in kernels.cu.
#include "cuda/cuda_capture.h"

#include <cuda_runtime_api.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <thread>

#include "core/error.h"
#include "cuda/cuda_check.h"
#include "cuda/kernels.h"
#include "golden/stats.h"

namespace ts {
namespace {

using cuda::PassOutput;

/// Device memory for n elements of T, grown on demand, freed on destruction.
template <class T>
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer() {
    if (p_) (void)cudaFree(p_);  // no throw from a destructor; a failing free has nothing left to save
  }
  /// Room for at least n elements (old contents are not kept).
  void reserve(std::size_t n) {
    if (n <= n_) return;
    if (p_) CUDA_CHECK(cudaFree(p_));
    p_ = nullptr;
    n_ = 0;
    void* p = nullptr;
    CUDA_CHECK(cudaMalloc(&p, n * sizeof(T)));
    p_ = static_cast<T*>(p);
    n_ = n;
  }
  void upload(const T* src, std::size_t n) {
    reserve(n);
    if (n) CUDA_CHECK(cudaMemcpy(p_, src, n * sizeof(T), cudaMemcpyHostToDevice));
  }
  void download(T* dst, std::size_t n) const {
    TS_ASSERT(n <= n_, "download beyond the buffer");
    if (n) CUDA_CHECK(cudaMemcpy(dst, p_, n * sizeof(T), cudaMemcpyDeviceToHost));
  }
  void zero(std::size_t n) {
    reserve(n);
    if (n) CUDA_CHECK(cudaMemset(p_, 0, n * sizeof(T)));
  }
  T* get() const { return p_; }

 private:
  T* p_ = nullptr;
  std::size_t n_ = 0;
};

/// A pair of CUDA events timing what runs between start() and stop().
class EventTimer {
 public:
  EventTimer() {
    CUDA_CHECK(cudaEventCreate(&a_));
    CUDA_CHECK(cudaEventCreate(&b_));
  }
  ~EventTimer() {
    (void)cudaEventDestroy(a_);
    (void)cudaEventDestroy(b_);
  }
  EventTimer(const EventTimer&) = delete;
  EventTimer& operator=(const EventTimer&) = delete;
  void start() { CUDA_CHECK(cudaEventRecord(a_, nullptr)); }
  /// Waits for the work and returns its milliseconds.
  float stop() {
    CUDA_CHECK(cudaEventRecord(b_, nullptr));
    CUDA_CHECK(cudaEventSynchronize(b_));
    float ms = 0;
    CUDA_CHECK(cudaEventElapsedTime(&ms, a_, b_));
    return ms;
  }

 private:
  cudaEvent_t a_ = nullptr, b_ = nullptr;
};

/// Picks the device and refuses early, in words, when it cannot run.
CudaDeviceInfo open_device(int device) {
  std::string why;
  if (!cuda_device_available(&why, device)) throw UserError(fmt::format("no GPU capture possible: {}", why));
  CUDA_CHECK(cudaSetDevice(device));
  return cuda_device_info(device);
}

void check_method(const SceneView& v, const MethodConfig& cfg) {
  if (v.root == kNoRef) throw UserError("the scene view has no root: nothing to trace");
  if (cfg.method == Method::Hash && (v.hash.t == nullptr || v.hash.t_size == 0 || v.hash.d_size == 0))
    throw UserError("method hash needs the perfect hash map, and this tree has none");
  if (cfg.method == Method::Parent && v.node_count > 0 && v.node_parent == nullptr)
    throw UserError("method parent needs the parent links, and the scene view has none");
}

/// The BVH arrays (nodes, leaves, triangles, parent links, hash D and T) in
/// device memory, and a SceneView of them.
class DeviceScene {
 public:
  explicit DeviceScene(const SceneView& h) {
    nodes_.upload(h.nodes, h.nodes ? h.node_count : 0);
    leaves_.upload(h.leaves, h.leaves ? h.leaf_count : 0);
    tris_.upload(h.tris, h.tris ? h.tri_count : 0);
    node_parent_.upload(h.node_parent, h.node_parent ? h.node_count : 0);
    leaf_parent_.upload(h.leaf_parent, h.leaf_parent ? h.leaf_count : 0);
    hash_d_.upload(h.hash.d, h.hash.d ? h.hash.d_size : 0);
    hash_t_.upload(h.hash.t, h.hash.t ? h.hash.t_size : 0);
    view_ = h;
    view_.nodes = h.nodes ? nodes_.get() : nullptr;
    view_.leaves = h.leaves ? leaves_.get() : nullptr;
    view_.tris = h.tris ? tris_.get() : nullptr;
    view_.node_parent = h.node_parent ? node_parent_.get() : nullptr;
    view_.leaf_parent = h.leaf_parent ? leaf_parent_.get() : nullptr;
    view_.hash.d = h.hash.d ? hash_d_.get() : nullptr;
    view_.hash.t = h.hash.t ? hash_t_.get() : nullptr;
  }
  const SceneView& view() const { return view_; }

 private:
  DeviceBuffer<Node> nodes_;
  DeviceBuffer<Leaf> leaves_;
  DeviceBuffer<Tri> tris_;
  DeviceBuffer<NodeRef> node_parent_, leaf_parent_;
  DeviceBuffer<uint32_t> hash_d_;
  DeviceBuffer<NodeRef> hash_t_;
  SceneView view_;
};

/// The batch's rays, pixels and resume points in device memory.
class DeviceRays {
 public:
  explicit DeviceRays(const RayBatch& b) {
    rays_.upload(b.rays.data(), b.rays.size());
    pixel_.upload(b.pixel.data(), b.pixel.size());
    resume_.upload(b.resume.data(), b.resume.size());
    n_ = static_cast<uint32_t>(b.rays.size());
    has_pixel_ = b.pixel.size() >= b.rays.size() && !b.rays.empty();
    resume_count_ = static_cast<uint32_t>(b.resume.size());
  }
  const Ray* rays() const { return rays_.get(); }
  const uint32_t* pixel() const { return has_pixel_ ? pixel_.get() : nullptr; }
  const ResumePoint* resume() const { return resume_count_ ? resume_.get() : nullptr; }
  uint32_t resume_count() const { return resume_count_; }
  uint32_t size() const { return n_; }

 private:
  DeviceBuffer<Ray> rays_;
  DeviceBuffer<uint32_t> pixel_;
  DeviceBuffer<ResumePoint> resume_;
  uint32_t n_ = 0, resume_count_ = 0;
  bool has_pixel_ = false;
};

uint32_t checked_ray_count(const RayBatch& b) {
  if (b.rays.size() > std::numeric_limits<uint32_t>::max())
    throw UserError(fmt::format("{} rays: the GPU takes at most {} rays per batch", b.rays.size(),
                                std::numeric_limits<uint32_t>::max()));
  return static_cast<uint32_t>(b.rays.size());
}

/// The recording passes on the GPU: slots of `cap` events per ray, the
/// recording kernel, then the compaction kernel packing the events of the
/// rays that fit, then the copies back.
class CudaBackend final : public cuda::RecordBackend {
 public:
  CudaBackend(const DeviceScene& scene, const DeviceRays& rays, const MethodConfig& cfg, bool any_hit,
              uint64_t budget_bytes)
      : scene_(scene), rays_(rays), cfg_(cfg), any_hit_(any_hit), budget_(budget_bytes) {}

  uint32_t pass_capacity(uint32_t cap) override {
    // Slots and the packed copy (at most as large), a record, a flag, an id
    // and an offset per ray.
    const uint64_t per_ray = 2ull * cap * sizeof(Event) + sizeof(RayRecord) + 1 + 4 + 8;
    const uint64_t n = std::max<uint64_t>(1, budget_ / per_ray);
    return static_cast<uint32_t>(std::min<uint64_t>({n, rays_.size() ? rays_.size() : 1u,
                                                     std::numeric_limits<uint32_t>::max()}));
  }

  void record(std::span<const uint32_t> ids, uint32_t cap, PassOutput& out) override {
    const uint32_t n = static_cast<uint32_t>(ids.size());
    ids_.upload(ids.data(), n);
    slots_.reserve(static_cast<std::size_t>(n) * cap);
    recs_.reserve(n);
    overflow_.reserve(n);
    stats_.zero(1);

    cuda::RecordArgs a;
    a.scene = scene_.view();
    a.rays = rays_.rays();
    a.pixel = rays_.pixel();
    a.resume = rays_.resume();
    a.resume_count = rays_.resume_count();
    a.ids = ids_.get();
    a.n = n;
    a.cap = cap;
    a.blocks = cfg_.blocks;
    a.any_hit = any_hit_;
    a.slots = slots_.get();
    a.recs = recs_.get();
    a.overflow = overflow_.get();
    timer_.start();
    cuda::launch_record(cfg_.method, a, stats_.get(), nullptr);
    kernel_ms_ += timer_.stop();

    out.recs.resize(n);
    out.overflow.resize(n);
    recs_.download(out.recs.data(), n);
    overflow_.download(out.overflow.data(), n);
    cuda::PassStats ps{};
    stats_.download(&ps, 1);
    out.overflowed = ps.overflowed;
    out.max_count = ps.max_count;

    const std::vector<uint64_t> off = cuda::pack_offsets(out.recs, out.overflow);
    out.events.resize(off[n]);
    if (off[n] == 0) return;
    offsets_.upload(off.data(), off.size());
    packed_.reserve(off[n]);
    cuda::CompactArgs c;
    c.slots = slots_.get();
    c.recs = recs_.get();
    c.overflow = overflow_.get();
    c.offsets = offsets_.get();
    c.n = n;
    c.cap = cap;
    c.packed = packed_.get();
    timer_.start();
    cuda::launch_compact(c, nullptr);
    kernel_ms_ += timer_.stop();
    packed_.download(out.events.data(), off[n]);
  }

  double kernel_ms() const { return kernel_ms_; }

 private:
  const DeviceScene& scene_;
  const DeviceRays& rays_;
  MethodConfig cfg_;
  bool any_hit_;
  uint64_t budget_;
  DeviceBuffer<uint32_t> ids_;
  DeviceBuffer<Event> slots_, packed_;
  DeviceBuffer<RayRecord> recs_;
  DeviceBuffer<uint8_t> overflow_;
  DeviceBuffer<uint64_t> offsets_;
  DeviceBuffer<cuda::PassStats> stats_;
  EventTimer timer_;
  double kernel_ms_ = 0;
};

uint64_t slot_budget(const CudaCaptureOptions& opt) {
  if (opt.max_buffer_bytes) return opt.max_buffer_bytes;
  std::size_t free_b = 0, total_b = 0;
  CUDA_CHECK(cudaMemGetInfo(&free_b, &total_b));
  return std::min<uint64_t>(free_b / 4, 2ull << 30);
}

}  // namespace

bool cuda_device_available(std::string* why, int device) {
  auto no = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    (void)cudaGetLastError();
    if (e == cudaErrorInsufficientDriver) {
      int rt = 0;
      (void)cudaRuntimeGetVersion(&rt);
      return no(fmt::format("no CUDA driver, or one older than this build's CUDA runtime {}.{} ({}: {})", rt / 1000,
                            (rt % 1000) / 10, cudaGetErrorName(e), cudaGetErrorString(e)));
    }
    return no(fmt::format("no CUDA device ({}: {})", cudaGetErrorName(e), cudaGetErrorString(e)));
  }
  if (count == 0) return no("no CUDA device");
  if (device < 0 || device >= count)
    return no(fmt::format("CUDA device {} does not exist ({} device(s), numbered from 0)", device, count));
  int cur = 0;
  if (cudaGetDevice(&cur) != cudaSuccess) cur = 0;
  if (cudaSetDevice(device) != cudaSuccess) {
    const cudaError_t se = cudaGetLastError();
    return no(fmt::format("CUDA device {} cannot be used: {}", device, cudaGetErrorString(se)));
  }
  const std::string img = cuda::kernel_image_error();
  (void)cudaSetDevice(cur);
  if (!img.empty()) {
    int major = 0, minor = 0;
    (void)cudaDeviceGetAttribute(&major, cudaDevAttrComputeCapabilityMajor, device);
    (void)cudaDeviceGetAttribute(&minor, cudaDevAttrComputeCapabilityMinor, device);
    return no(fmt::format("this build has no kernels for CUDA device {} (compute capability {}.{}): {}; rebuild with "
                          "-DTRAILSIM_CUDA_ARCHITECTURES={}{}",
                          device, major, minor, img, major, minor));
  }
  if (why) why->clear();
  return true;
}

bool cuda_capture_available(std::string* why) { return cuda_device_available(why, 0); }

CudaDeviceInfo cuda_device_info(int device) {
  int count = 0;
  CUDA_CHECK(cudaGetDeviceCount(&count));
  if (device < 0 || device >= count) throw UserError(fmt::format("CUDA device {} does not exist", device));
  cudaDeviceProp p;
  CUDA_CHECK(cudaGetDeviceProperties(&p, device));
  CudaDeviceInfo d;
  d.device = device;
  d.name = p.name;
  d.sm_count = static_cast<uint32_t>(p.multiProcessorCount);
  int clock = 0;
  CUDA_CHECK(cudaDeviceGetAttribute(&clock, cudaDevAttrClockRate, device));
  d.clock_khz = static_cast<uint32_t>(clock);
  d.compute_capability = static_cast<uint32_t>(p.major * 10 + p.minor);
  d.global_memory_bytes = p.totalGlobalMem;
  int drv = 0, rt = 0;
  CUDA_CHECK(cudaDriverGetVersion(&drv));
  CUDA_CHECK(cudaRuntimeGetVersion(&rt));
  d.driver_version = static_cast<uint32_t>(drv);
  d.runtime_version = static_cast<uint32_t>(rt);
  return d;
}

void fill_cuda_header(TraceHeader& h, const CudaDeviceInfo& info) {
  h.producer = "cuda";
  h.device_name = info.name;
  h.sm_count = info.sm_count;
  h.clock_khz = info.clock_khz;
  h.driver_version = info.driver_version;
  h.runtime_version = info.runtime_version;
}

CudaCaptureStats cuda_capture_blocks(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                                     const CudaCaptureOptions& opt, const cuda::BlockSink& sink,
                                     CudaDeviceInfo* info) {
  const auto t0 = std::chrono::steady_clock::now();
  check_method(view, cfg);
  checked_ray_count(batch);
  const CudaDeviceInfo dev = open_device(opt.device);
  if (info) *info = dev;
  const DeviceScene scene(view);
  const DeviceRays rays(batch);
  CudaBackend backend(scene, rays, cfg, batch.type == RayType::Shadow, slot_budget(opt));
  cuda::DriverOptions dopt;
  dopt.initial_events_per_ray = opt.initial_events_per_ray;
  dopt.max_events_per_ray = opt.max_events_per_ray;
  CudaCaptureStats st;
  const cuda::DriverStats ds =
      cuda::run_capture(backend, batch.rays.size(), dopt,
                        [&](uint64_t first, std::span<const RayRecord> recs, std::span<const Event> events,
                            std::span<const uint64_t> offsets) {
                          st.events += events.size();
                          sink(first, recs, events, offsets);
                        });
  st.rays = batch.rays.size();
  st.passes = ds.passes;
  st.overflowed_rays = ds.overflowed_rays;
  st.max_events = ds.max_events;
  st.largest_buffer = ds.largest_cap;
  st.kernel_ms = backend.kernel_ms();
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

CudaCaptureResult cuda_capture(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                               const CudaCaptureOptions& opt) {
  CudaCaptureResult r;
  r.records.reserve(batch.rays.size());
  r.offsets.reserve(batch.rays.size() + 1);
  r.offsets.push_back(0);
  r.stats = cuda_capture_blocks(
      view, batch, cfg, opt,
      [&](uint64_t, std::span<const RayRecord> recs, std::span<const Event> events, std::span<const uint64_t> off) {
        const uint64_t base = r.events.size();
        r.records.insert(r.records.end(), recs.begin(), recs.end());
        r.events.insert(r.events.end(), events.begin(), events.end());
        for (std::size_t k = 1; k < off.size(); ++k) r.offsets.push_back(base + off[k]);
      },
      &r.device);
  return r;
}

CudaCaptureResult cuda_capture(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                               uint32_t max_events_per_ray) {
  CudaCaptureOptions opt;
  opt.max_events_per_ray = max_events_per_ray;
  return cuda_capture(view, batch, cfg, opt);
}

CaptureResult capture_cuda(const SceneView& view, const RayBatch& batch, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt, int device) {
  const auto t0 = std::chrono::steady_clock::now();
  TS_ASSERT(header.ray_count == batch.rays.size(), "header ray count");
  TraceHeader h = header;
  fill_cuda_header(h, open_device(device));
  TraceWriter writer(path, h, opt.chunk_rays, opt.zstd_level);
  writer.set_threads(opt.threads ? opt.threads : std::max(1u, std::thread::hardware_concurrency()));
  CudaCaptureOptions copt;
  copt.device = device;
  copt.max_events_per_ray = opt.max_events_per_ray;
  CaptureResult res;
  auto last = std::chrono::steady_clock::now();
  const uint64_t n = batch.rays.size();
  const CudaCaptureStats st = cuda_capture_blocks(
      view, batch, opt.config, copt,
      [&](uint64_t first, std::span<const RayRecord> recs, std::span<const Event> events,
          std::span<const uint64_t> off) {
        for (std::size_t k = 0; k < recs.size(); ++k)
          writer.add_ray(recs[k], events.subspan(off[k], off[k + 1] - off[k]));
        if (opt.progress && std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() >=
                                opt.progress_every_s) {
          last = std::chrono::steady_clock::now();
          opt.progress(first + recs.size(), n);
        }
      });
  writer.finish();
  res.rays = st.rays;
  res.events = st.events;
  res.file_bytes = writer.bytes_written();
  res.max_events_per_ray = st.max_events;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

CudaTiming cuda_time_rays(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                          const CudaTimingOptions& opt) {
  check_method(view, cfg);
  const uint32_t n = checked_ray_count(batch);
  CudaTiming t;
  t.device = open_device(opt.device);
  t.rays = n;
  if (n == 0) return t;
  const DeviceScene scene(view);
  const DeviceRays rays(batch);
  DeviceBuffer<cuda::TimedHit> hits;
  hits.reserve(n);
  cuda::TimingArgs a;
  a.scene = scene.view();
  a.rays = rays.rays();
  a.resume = rays.resume();
  a.resume_count = rays.resume_count();
  a.n = n;
  a.blocks = cfg.blocks;
  a.any_hit = batch.type == RayType::Shadow;
  a.hits = hits.get();
  EventTimer timer;
  timer.start();
  cuda::launch_time(cfg.method, a, nullptr);  // warm-up: caches, clocks, lazy module loading
  (void)timer.stop();
  double ms = 0, best_ms = 0;
  const uint32_t max_launches = std::max(opt.max_launches, std::max<uint32_t>(1, opt.min_launches));
  while (t.launches < max_launches && (t.launches < opt.min_launches || ms < opt.min_seconds * 1e3)) {
    timer.start();
    cuda::launch_time(cfg.method, a, nullptr);
    const double one = timer.stop();
    best_ms = t.launches == 0 ? one : std::min(best_ms, one);
    ms += one;
    ++t.launches;
  }
  t.kernel_seconds = ms / 1e3;
  t.rays_per_second = t.kernel_seconds > 0 ? double(n) * t.launches / t.kernel_seconds : 0.0;
  t.best_launch_seconds = best_ms / 1e3;
  t.best_rays_per_second = best_ms > 0 ? double(n) / t.best_launch_seconds : 0.0;
  t.hits.resize(n);
  hits.download(t.hits.data(), n);
  return t;
}

double cuda_rays_per_second(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg) {
  return cuda_time_rays(view, batch, cfg).rays_per_second;
}

}  // namespace ts
