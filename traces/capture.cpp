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

namespace {

/// The header of `ray_count` rays of the batch `meta` describes (its type,
/// image, seed and not-generated count; its rays are not read).
TraceHeader header_of(const std::string& scene, const Bvh& bvh, const PerfectHash* hash, const MethodConfig& cfg,
                      const RayBatch& meta, uint64_t ray_count) {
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
  h.ray_type = ray_type_name(meta.type);
  h.ray_count = ray_count;
  h.seed = meta.seed;
  h.width = meta.width;
  h.height = meta.height;
  h.spp = meta.spp;
  h.not_generated = meta.not_generated;
  return h;
}

}  // namespace

TraceHeader make_trace_header(const std::string& scene, const Bvh& bvh, const PerfectHash* hash,
                              const MethodConfig& cfg, const RayBatch& batch) {
  return header_of(scene, bvh, hash, cfg, batch, batch.rays.size());
}

TraceHeader make_trace_header(const std::string& scene, const Bvh& bvh, const PerfectHash* hash,
                              const MethodConfig& cfg, const RayGenerator& gen, const RayGenerator::Count& count) {
  RayBatch meta = gen.empty_batch();
  meta.not_generated = count.not_generated;
  return header_of(scene, bvh, hash, cfg, meta, count.rays);
}

namespace {

/// The rays of one block with their events, in ray order.
struct RayBlock {
  std::vector<RayRecord> recs;
  std::vector<Event> events;
  uint64_t max_events = 0;
  uint64_t not_generated = 0;  ///< secondary rays the block's primaries did not make
  /// A ray with more events than allowed: its place in the block and count
  /// (the consumer names it by its place in the batch).
  bool too_many_events = false;
  std::size_t failed_ray = 0;
  uint64_t failed_events = 0;
  bool ready = false;
};

/// What a worker keeps from block to block: the event buffer of one ray and
/// (streamed capture) the rays of its block.
struct WorkerScratch {
  std::vector<Event> events;
  RayBatch rays;
};

/// Traces rays [begin, end) of `batch` into `out`.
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
        out.too_many_events = true;
        out.failed_ray = i - begin;
        out.failed_events = h.count;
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

/// The block driver of both captures: `blocks` blocks, each filled on a
/// worker by fill(b, scratch, out) and written in block order, at most
/// max(4, 2 threads) of them in flight. The header's ray count must equal
/// the rays the blocks hold (TraceWriter::finish checks).
template <class Fill>
CaptureResult capture_blocks(std::size_t blocks, const TraceHeader& header, const std::string& path,
                             const CaptureOptions& opt, Fill&& fill) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const unsigned threads = opt.threads ? opt.threads : std::max(1u, std::thread::hardware_concurrency());
  TraceWriter writer(path, header, opt.chunk_rays, opt.zstd_level);
  writer.set_threads(threads);

  const uint64_t n = header.ray_count;
  const std::size_t window = std::max<std::size_t>(4, 2 * std::size_t(threads));  // blocks in flight
  std::vector<RayBlock> ring(window);
  // Written blocks, kept for the next blocks to fill, so that a capture
  // allocates its block buffers once rather than once per block.
  std::vector<RayBlock> spare;
  std::mutex mu;
  std::condition_variable cv_ready, cv_space;
  std::size_t next = 0, consumed = 0;
  bool stop = false;

  auto worker = [&]() {
    WorkerScratch scratch;
    scratch.events.resize(std::max<uint32_t>(1, opt.initial_events_per_ray));
    for (;;) {
      std::size_t b;
      RayBlock local;
      {
        std::unique_lock lk(mu);
        cv_space.wait(lk, [&] { return stop || next >= blocks || next < consumed + window; });
        if (stop || next >= blocks) return;
        b = next++;
        if (!spare.empty()) {
          local = std::move(spare.back());
          spare.pop_back();
        }
      }
      local.recs.clear();
      local.events.clear();
      local.max_events = local.not_generated = 0;
      local.too_many_events = false;
      local.failed_ray = 0;
      local.failed_events = 0;
      fill(b, scratch, local);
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
  uint64_t written = 0, not_generated = 0;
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
      if (blk.too_many_events)
        throw UserError(fmt::format("ray {} needs {} events, more than --max-events-per-ray {}",
                                    written + blk.failed_ray, blk.failed_events, opt.max_events_per_ray));
      std::size_t off = 0;
      for (const RayRecord& r : blk.recs) {
        writer.add_ray(r, std::span<const Event>(blk.events.data() + off, r.event_count));
        off += r.event_count;
      }
      written += blk.recs.size();
      not_generated += blk.not_generated;
      res.events += blk.events.size();
      res.max_events_per_ray = std::max(res.max_events_per_ray, blk.max_events);
      blk.ready = false;
      {
        std::lock_guard lk(mu);
        spare.push_back(std::move(blk));
      }
      if (opt.progress && std::chrono::duration<double>(clock::now() - last).count() >= opt.progress_every_s) {
        last = clock::now();
        opt.progress(std::min(n, written), n);
      }
    }
    join();
    if (not_generated != header.not_generated)
      TS_PANIC(fmt::format("{}: the header says {} rays not generated, the blocks {}", path, header.not_generated,
                           not_generated));
    writer.finish();
  } catch (...) {
    join();
    throw;  // the writer's destructor removes the temporary file
  }
  res.rays = written;
  res.file_bytes = writer.bytes_written();
  res.seconds = std::chrono::duration<double>(clock::now() - t0).count();
  return res;
}

}  // namespace

CaptureResult capture_host(const SceneView& view, const RayBatch& batch, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt) {
  TS_ASSERT(header.ray_count == batch.rays.size(), "header ray count");
  const std::size_t n = batch.rays.size();
  const std::size_t per = std::max<uint32_t>(1, opt.block_rays);
  // Not-generated rays are the batch's, counted in the first block (there is
  // one even when the batch has no rays).
  return capture_blocks(std::max<std::size_t>(1, (n + per - 1) / per), header, path, opt,
                        [&](std::size_t b, WorkerScratch& scratch, RayBlock& out) {
                          if (b == 0) out.not_generated = batch.not_generated;
                          trace_block(view, batch, opt, b * per, std::min(n, (b + 1) * per), scratch.events, out);
                        });
}

CaptureResult capture_host(const SceneView& view, const RayGenerator& gen, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt) {
  TS_ASSERT(header.ray_type == ray_type_name(gen.type()), "header ray type");
  const uint64_t n = gen.primary_count();
  const uint64_t per = std::max<uint32_t>(1, opt.block_rays);
  return capture_blocks((n + per - 1) / per, header, path, opt,
                        [&](std::size_t b, WorkerScratch& scratch, RayBlock& out) {
                          RayBatch& rays = scratch.rays;  // reused: its vectors keep their capacity
                          rays.type = gen.type();
                          rays.rays.clear();
                          rays.pixel.clear();
                          rays.resume.clear();
                          rays.origin_prim.clear();
                          rays.not_generated = 0;
                          gen.append(b * per, std::min(n, (b + 1) * per), rays);
                          out.not_generated = rays.not_generated;
                          trace_block(view, rays, opt, 0, rays.rays.size(), scratch.events, out);
                        });
}

}  // namespace ts
