#pragma once
// The trace file: a header, then chunks of rays with their event streams,
// each chunk zstd-compressed and checksummed, then a chunk index for seeking.
// The format is written down in traces/FORMAT.md; this is its one reader and
// one writer.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/ray.h"
#include "traces/event.h"

namespace ts {

/// The version this trailsim writes. Version 2 added, per chunk in the
/// index, where its rays lie in the image (FORMAT.md); version 1 files are
/// still read (their chunks say nothing of the image).
inline constexpr uint32_t kTraceVersion = 2;
inline constexpr uint32_t kTraceOldestVersion = 1;

/// Everything a reader needs to know about how a trace was taken. Stored as
/// a JSON object inside the binary header (FORMAT.md).
struct TraceHeader {
  uint32_t version = kTraceVersion;
  // Producer.
  std::string producer = "cpu";  ///< "cpu" or "cuda"
  std::string device_name;       ///< cuda: device name
  uint32_t sm_count = 0;         ///< cuda
  uint32_t clock_khz = 0;        ///< cuda
  uint32_t driver_version = 0, runtime_version = 0;  ///< cuda
  std::string trailsim_version;
  // What it was taken on.
  std::string scene;
  uint64_t bvh_fingerprint = 0;   ///< fingerprint(bvh): nodes, leaves, triangles
  uint64_t hash_fingerprint = 0;  ///< FNV-1a of D and T (0 without a map)
  uint32_t depth = 0;
  uint32_t inner_nodes = 0, leaves = 0, triangles = 0;  ///< array sizes, for addresses
  uint32_t hash_d_size = 0, hash_t_size = 0, hash_d_entry_bits = 0, hash_t_entry_bits = 0;
  std::string hash_scheme;  ///< "chd" or "plain"; empty without a map
  uint64_t hash_seed = 0;   ///< chd: the seed of the map's hash
  std::string bvh_quality;
  uint32_t max_leaf_size = 0;
  // What was traced.
  std::string method;  ///< stack, restart, parent, hash
  uint32_t blocks = 0; ///< Block bits
  std::string ray_type;  ///< primary, shadow, diffuse
  uint64_t ray_count = 0;
  uint64_t seed = 0;
  uint32_t width = 0, height = 0, spp = 0;
  uint64_t not_generated = 0;

  nlohmann::json to_json() const;
  /// Throws UserError naming the missing or bad field.
  static TraceHeader from_json(const nlohmann::json& j);
};

/// One ray as stored: the ray, its result, its event count, and (GPU) timing.
struct RayRecord {
  Ray ray;               // 32 bytes
  float t, u, v;         // 12 bytes: result (t = tmax when missed)
  uint32_t prim;         //  4 bytes: kNoHit when missed
  uint32_t status;       //  4 bytes: TraversalStatus
  uint32_t pixel;        //  4 bytes: y * width + x
  uint32_t event_count;  //  4 bytes
  uint32_t sm;           //  4 bytes: cuda: SM it ran on
  uint64_t clock_start;  //  8 bytes: cuda: clock64() at start
  uint64_t clock_end;    //  8 bytes: cuda: clock64() at end
};
static_assert(sizeof(RayRecord) == 80);
static_assert(std::is_trivially_copyable_v<RayRecord>);

/// Writes a trace to a temporary file beside `path` and renames it into place
/// in finish(); destroyed without finish(), it removes the temporary file, so
/// a failed capture leaves nothing under `path`.
class TraceWriter {
 public:
  TraceWriter(const std::string& path, const TraceHeader& header, uint32_t rays_per_chunk = 1024,
              int zstd_level = 3);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;
  /// rec.event_count must equal events.size().
  void add_ray(const RayRecord& rec, std::span<const Event> events);
  /// Flushes, writes the index and renames into place. The header's
  /// ray_count must equal the rays added.
  void finish();
  uint64_t bytes_written() const;
  /// Chunks compressed at once on worker threads (default 1: on the calling
  /// thread). The file is the same byte for byte whatever the number.
  void set_threads(unsigned threads);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The rays of one chunk with their events: the events of ray i are
/// events[offsets[i] .. offsets[i+1]).
struct TraceChunk {
  uint64_t first_ray = 0;
  std::vector<RayRecord> rays;
  std::vector<Event> events;
  std::vector<uint64_t> offsets;  ///< rays.size() + 1 entries
  std::span<const Event> events_of(std::size_t i) const {
    return {events.data() + offsets[i], events.data() + offsets[i + 1]};
  }
};

struct TraceChunkInfo {
  uint64_t file_offset = 0;
  uint64_t first_ray = 0;
  uint32_t ray_count = 0;
  uint64_t event_count = 0;
  uint64_t raw_bytes = 0, compressed_bytes = 0;
  /// Version 2 on: where the chunk's rays lie in the image (columns and rows
  /// of their pixels, with the header's width; all 0 when it is 0), so that a
  /// sample can be planned without reading the chunks.
  bool has_pixels = false;
  uint32_t x_min = 0, x_max = 0;          ///< smallest and largest pixel column
  uint64_t x_sum = 0, y_sum = 0;          ///< sums of the pixel columns and rows
};

/// The image part of a chunk's index entry, from its ray records (what the
/// writer stores and the reader checks).
void chunk_pixel_stats(std::span<const RayRecord> rays, uint32_t width, TraceChunkInfo& info);

/// Reads a trace. Every problem (wrong magic, version or byte order, a
/// truncated or corrupt chunk, a bad checksum) throws UserError naming the
/// file and the byte offset where it went wrong; nothing is read past a bad
/// checksum.
class TraceReader {
 public:
  explicit TraceReader(const std::string& path);
  ~TraceReader();
  const TraceHeader& header() const;
  std::size_t chunk_count() const;
  const TraceChunkInfo& chunk_info(std::size_t i) const;
  /// Decompresses and checks chunk i (seek: any order).
  void read_chunk(std::size_t i, TraceChunk& out) const;
  /// The ray records of chunk i only (they come first in its payload): the
  /// frame is decompressed only as far as they go, so this costs a small
  /// part of read_chunk. The chunk's checksum covers bytes not read here and
  /// is not checked; the records are checked against the index (their event
  /// counts must add up to the chunk's). For planning a sample; read_chunk
  /// checks the chunks whose events are used.
  void read_chunk_rays(std::size_t i, std::vector<RayRecord>& out) const;
  uint64_t file_bytes() const;
  uint64_t raw_bytes() const;  ///< sum of the chunks' uncompressed sizes
  uint64_t event_count() const;  ///< sum of the chunks' event counts
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Refuses a trace taken on other arrays than the ones given (UserError with
/// both fingerprints in hex).
void check_fingerprint(const TraceHeader& h, uint64_t bvh_fingerprint, uint64_t hash_fingerprint,
                       const std::string& path);

}  // namespace ts
