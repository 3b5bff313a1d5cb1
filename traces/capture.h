#pragma once
// Host capture: every ray of a batch through the traversal core with
// RecordingHooks, written as a trace (FORMAT.md). Traversal runs on worker
// threads in blocks of rays (made on the worker, from a RayGenerator, or
// taken from a batch made whole); blocks are written in ray order and chunks
// are compressed independently, so the file depends neither on the number of
// threads nor on the block size. `trailsim capture` and bench_traces call this; the CUDA capture
// fills the same header (make_trace_header) and the same writer.
#include <cstdint>
#include <functional>
#include <string>

#include "bvh/bvh.h"
#include "core/traverse.h"
#include "golden/golden.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "traces/trace.h"

namespace ts {

/// FNV-1a over D, then T (the hash part of a trace fingerprint).
uint64_t hash_fingerprint(const PerfectHash& hash);

/// The header of a trace of `batch` traced with `cfg` on `bvh` (and `hash`,
/// null when the tree has none); producer "cpu". `scene` is the spec as the
/// user gave it.
TraceHeader make_trace_header(const std::string& scene, const Bvh& bvh, const PerfectHash* hash,
                              const MethodConfig& cfg, const RayBatch& batch);
/// The same for the batch `gen` makes, whose counts are `count` (gen.count()).
TraceHeader make_trace_header(const std::string& scene, const Bvh& bvh, const PerfectHash* hash,
                              const MethodConfig& cfg, const RayGenerator& gen, const RayGenerator::Count& count);

struct CaptureOptions {
  MethodConfig config;
  uint32_t chunk_rays = 1024;               ///< rays per trace chunk (the unit of seeking: the sampled model reads only the chunks its units lie in)
  uint32_t max_events_per_ray = 1u << 22;   ///< a ray needing more is refused (UserError)
  uint32_t initial_events_per_ray = 4096;   ///< first size of each thread's event buffer (grown on overflow)
  unsigned threads = 0;                     ///< traversal and compression threads; 0: all cores
  /// Rays of a batch (or primary rays of a generator, whose secondary rays
  /// are made with them) that a worker traces at a time. Up to
  /// max(4, 2 threads) blocks are in flight, so memory does not grow with the
  /// batch; the file is the same byte for byte whatever the size.
  uint32_t block_rays = 256;
  int zstd_level = 3;
  /// Called on the calling thread about every `progress_every_s` seconds with
  /// rays done and total; may be empty.
  std::function<void(uint64_t done, uint64_t total)> progress;
  double progress_every_s = 3.0;
};

struct CaptureResult {
  uint64_t rays = 0;
  uint64_t events = 0;
  uint64_t file_bytes = 0;
  uint64_t max_events_per_ray = 0;  ///< most events any one ray produced
  double seconds = 0;               ///< traversal, recording, compression and writing
};

/// Captures `batch` into the trace `path` (written atomically: nothing is
/// left under `path` when it fails). Throws UserError on a ray with more than
/// max_events_per_ray events and on write failures.
CaptureResult capture_host(const SceneView& view, const RayBatch& batch, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt);

/// Captures the batch `gen` makes, its rays made block by block on the
/// workers (opt.block_rays primaries a block), so memory stays bounded for a
/// batch of any length. The file is byte for byte the one capture_host writes
/// for make_rays' batch with the same arguments. `header` must come from
/// make_trace_header(..., gen, gen.count(...)).
CaptureResult capture_host(const SceneView& view, const RayGenerator& gen, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt);

}  // namespace ts
