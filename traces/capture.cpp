#include "traces/capture.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "core/error.h"
#include "golden/stats.h"
#include "traces/event.h"

namespace ts {

uint64_t hash_fingerprint(const PerfectHash& h) {
  uint64_t f = fnv1a(h.d.data(), h.d.size() * sizeof(h.d[0]));
  return fnv1a(h.t.data(), h.t.size() * sizeof(h.t[0]), f);
}

TraceHeader make_trace_header(const std::string& scene, const Bvh& bvh, const PerfectHash* hash,
                              const MethodConfig& cfg, const RayBatch& batch) {
  TraceHeader h;
  h.producer = "cpu";
#ifdef TRAILSIM_VERSION
  h.trailsim_version = TRAILSIM_VERSION;
#endif
  h.scene = scene;
  h.bvh_fingerprint = fingerprint(bvh);
  h.depth = bvh.depth;
  h.inner_nodes = static_cast<uint32_t>(bvh.nodes.size());
  h.leaves = static_cast<uint32_t>(bvh.leaves.size());
  h.triangles = static_cast<uint32_t>(bvh.tris.size());
  if (hash) {
    h.hash_fingerprint = hash_fingerprint(*hash);
    h.hash_d_size = static_cast<uint32_t>(hash->d.size());
    h.hash_t_size = static_cast<uint32_t>(hash->t.size());
    h.hash_d_entry_bits = hash->d_entry_bits;
    h.hash_t_entry_bits = hash->t_entry_bits;
    h.hash_scheme = hash_scheme_name(hash->scheme);
    h.hash_seed = hash->seed;
  }
  h.bvh_quality = quality_name(bvh.options.quality);
  h.max_leaf_size = bvh.options.max_leaf_size;
  h.method = method_name(cfg.method);
  h.blocks = cfg.method == Method::Hash ? cfg.blocks : 0;
  h.ray_type = ray_type_name(batch.type);
  h.ray_count = batch.rays.size();
  h.seed = batch.seed;
  h.width = batch.width;
  h.height = batch.height;
  h.spp = batch.spp;
  h.not_generated = batch.not_generated;
  return h;
}

namespace {

/// The rays of one block with their events, in ray order.
struct RayBlock {
  std::vector<RayRecord> recs;
  std::vector<Event> events;
  uint64_t max_events = 0;
  std::string error;
  bool ready = false;
};

constexpr std::size_t kBlockRays = 1024;

void trace_block(const SceneView& view, const RayBatch& batch, const CaptureOptions& opt, std::size_t begin,
                 std::size_t end, std::vector<Event>& scratch, RayBlock& out) {
  out.recs.resize(end - begin);
  out.events.clear();
  for (std::size_t i = begin; i < end; ++i) {
    RecordingHooks h;
    Hit hit;
    for (;;) {
      h.out = scratch.data();
      h.capacity = static_cast<uint32_t>(scratch.size());
      h.count = 0;
      hit = trace_one(view, batch, i, opt.config, h);
      if (h.count > opt.max_events_per_ray) {
        out.error = fmt::format("ray {} needs {} events, more than --max-events-per-ray {}", i, h.count,
                                opt.max_events_per_ray);
        return;
      }
      if (!h.overflow()) break;
      scratch.resize(std::max<std::size_t>(h.count, scratch.size() * 2));
    }
    RayRecord& r = out.recs[i - begin];
    r = RayRecord{};
    r.ray = batch.rays[i];
    r.t = hit.t;
    r.u = hit.u;
    r.v = hit.v;
    r.prim = hit.prim;
    r.status = hit.status;
    r.pixel = i < batch.pixel.size() ? batch.pixel[i] : 0;
    r.event_count = h.count;
    out.max_events = std::max<uint64_t>(out.max_events, h.count);
    out.events.insert(out.events.end(), scratch.begin(), scratch.begin() + h.count);
  }
}

}  // namespace

CaptureResult capture_host(const SceneView& view, const RayBatch& batch, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  TS_ASSERT(header.ray_count == batch.rays.size(), "header ray count");
  const unsigned threads = opt.threads ? opt.threads : std::max(1u, std::thread::hardware_concurrency());
  TraceWriter writer(path, header, opt.chunk_rays, opt.zstd_level);
  writer.set_threads(threads);

  const std::size_t n = batch.rays.size();
  const std::size_t blocks = (n + kBlockRays - 1) / kBlockRays;
  const std::size_t window = std::max<std::size_t>(4, 2 * std::size_t(threads));  // blocks in flight
  std::vector<RayBlock> ring(window);
  std::mutex mu;
  std::condition_variable cv_ready, cv_space;
  std::size_t next = 0, consumed = 0;
  bool stop = false;

  auto worker = [&]() {
    std::vector<Event> scratch(std::max<uint32_t>(1, opt.initial_events_per_ray));
    for (;;) {
      std::size_t b;
      {
        std::unique_lock lk(mu);
        cv_space.wait(lk, [&] { return stop || next >= blocks || next < consumed + window; });
        if (stop || next >= blocks) return;
        b = next++;
      }
      RayBlock local;
      trace_block(view, batch, opt, b * kBlockRays, std::min(n, (b + 1) * kBlockRays), scratch, local);
      local.ready = true;
      {
        std::lock_guard lk(mu);
        ring[b % window] = std::move(local);
      }
      cv_ready.notify_all();
    }
  };
  std::vector<std::thread> pool;
  const unsigned workers = static_cast<unsigned>(std::min<std::size_t>(threads, std::max<std::size_t>(1, blocks)));
  for (unsigned t = 0; t < workers; ++t) pool.emplace_back(worker);
  auto join = [&]() {
    {
      std::lock_guard lk(mu);
      stop = true;
    }
    cv_space.notify_all();
    for (auto& t : pool)
      if (t.joinable()) t.join();
  };

  CaptureResult res;
  auto last = clock::now();
  try {
    for (std::size_t b = 0; b < blocks; ++b) {
      RayBlock blk;
      {
        std::unique_lock lk(mu);
        cv_ready.wait(lk, [&] { return ring[b % window].ready; });
        blk = std::move(ring[b % window]);
        ring[b % window] = RayBlock{};
        ++consumed;
      }
      cv_space.notify_all();
      if (!blk.error.empty()) throw UserError(blk.error);
      std::size_t off = 0;
      for (const RayRecord& r : blk.recs) {
        writer.add_ray(r, std::span<const Event>(blk.events.data() + off, r.event_count));
        off += r.event_count;
      }
      res.events += blk.events.size();
      res.max_events_per_ray = std::max(res.max_events_per_ray, blk.max_events);
      if (opt.progress && std::chrono::duration<double>(clock::now() - last).count() >= opt.progress_every_s) {
        last = clock::now();
        opt.progress(std::min(n, (b + 1) * kBlockRays), n);
      }
    }
    join();
    writer.finish();
  } catch (...) {
    join();
    throw;  // the writer's destructor removes the temporary file
  }
  res.rays = n;
  res.file_bytes = writer.bytes_written();
  res.seconds = std::chrono::duration<double>(clock::now() - t0).count();
  return res;
}

}  // namespace ts
