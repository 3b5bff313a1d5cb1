// The trace file's one writer and one reader. Layout: traces/FORMAT.md.
#include "traces/trace.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>

#include "core/error.h"

namespace ts {

namespace {

using nlohmann::json;

constexpr char kMagic[8] = {'T', 'R', 'L', 'S', 'I', 'M', 'T', 'R'};
constexpr char kEndMagic[8] = {'T', 'R', 'L', 'S', 'I', 'M', 'E', 'N'};
constexpr char kChunkMagic[4] = {'C', 'H', 'N', 'K'};
constexpr char kIndexMagic[4] = {'I', 'N', 'D', 'X'};
constexpr uint32_t kByteOrderMark = 0x01020304u;
constexpr uint32_t kByteOrderSwapped = 0x04030201u;

constexpr uint64_t kPreambleFixed = 20;     // magic, version, byte-order mark, header length
constexpr uint64_t kChunkHeaderBytes = 44;  // CHNK, first_ray, ray_count, event_count, raw, compressed, crc
constexpr uint64_t kIndexEntryBytesV1 = 44;  // offset, first_ray, ray_count, event_count, raw, compressed
constexpr uint64_t kIndexEntryBytes = 68;    // version 2: then x_min, x_max, x_sum, y_sum
constexpr uint64_t kIndexFixed = 16;        // INDX, count, crc
constexpr uint64_t kFooterBytes = 16;       // index offset, TRLSIMEN
constexpr uint64_t kMaxHeaderBytes = 16ull << 20;
/// No chunk may decode to more than this; the writer starts a new chunk long
/// before (kChunkFlushBytes), so only a single ray of > 1 GiB events reaches it
/// (and is refused).
constexpr uint64_t kMaxChunkRawBytes = 1ull << 30;
constexpr uint64_t kChunkFlushBytes = 64ull << 20;

uint32_t crc_of(const void* data, std::size_t n) {
  return static_cast<uint32_t>(crc32_z(0, static_cast<const Bytef*>(data), n));
}

template <class T>
void put(std::string& s, T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  const std::size_t at = s.size();
  s.resize(at + sizeof(T));
  std::memcpy(s.data() + at, &v, sizeof(T));
}

template <class T>
T get(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

std::string printable(const unsigned char* p, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    if (p[i] >= 32 && p[i] < 127 && p[i] != '"' && p[i] != '\\')
      s += static_cast<char>(p[i]);
    else
      s += fmt::format("\\x{:02x}", p[i]);
  }
  return s;
}

std::string hex64(uint64_t v) { return fmt::format("{:016x}", v); }

uint64_t parse_hex64(const std::string& s, const char* field) {
  if (s.empty() || s.size() > 16) throw UserError(fmt::format("header field '{}' must be 1 to 16 hex digits, got \"{}\"", field, s));
  uint64_t v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
    else throw UserError(fmt::format("header field '{}' must be hex digits, got \"{}\"", field, s));
    v = v << 4 | static_cast<uint64_t>(d);
  }
  return v;
}

// Every header field once: name and member, for to_json and from_json alike.
template <class F>
void for_each_field(TraceHeader& h, F&& f) {
  f("version", h.version);
  f("producer", h.producer);
  f("device_name", h.device_name);
  f("sm_count", h.sm_count);
  f("clock_khz", h.clock_khz);
  f("driver_version", h.driver_version);
  f("runtime_version", h.runtime_version);
  f("trailsim_version", h.trailsim_version);
  f("scene", h.scene);
  f("bvh_fingerprint", h.bvh_fingerprint);
  f("hash_fingerprint", h.hash_fingerprint);
  f("depth", h.depth);
  f("inner_nodes", h.inner_nodes);
  f("leaves", h.leaves);
  f("triangles", h.triangles);
  f("hash_d_size", h.hash_d_size);
  f("hash_t_size", h.hash_t_size);
  f("hash_d_entry_bits", h.hash_d_entry_bits);
  f("hash_t_entry_bits", h.hash_t_entry_bits);
  f("hash_scheme", h.hash_scheme);
  f("hash_seed", h.hash_seed);
  f("bvh_quality", h.bvh_quality);
  f("max_leaf_size", h.max_leaf_size);
  f("method", h.method);
  f("blocks", h.blocks);
  f("ray_type", h.ray_type);
  f("ray_count", h.ray_count);
  f("seed", h.seed);
  f("width", h.width);
  f("height", h.height);
  f("spp", h.spp);
  f("not_generated", h.not_generated);
}

bool is_fingerprint(const char* name) {
  return std::strcmp(name, "bvh_fingerprint") == 0 || std::strcmp(name, "hash_fingerprint") == 0;
}

}  // namespace

// ---------------------------------------------------------------- header JSON

json TraceHeader::to_json() const {
  json j = json::object();
  TraceHeader copy = *this;
  for_each_field(copy, [&](const char* name, auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, uint64_t>) {
      if (is_fingerprint(name)) {
        j[name] = hex64(v);
        return;
      }
    }
    j[name] = v;
  });
  return j;
}

TraceHeader TraceHeader::from_json(const json& j) {
  if (!j.is_object()) throw UserError(fmt::format("the trace header must be a JSON object, got {}", j.type_name()));
  TraceHeader h;
  std::vector<std::string> missing, known;
  for_each_field(h, [&](const char* name, auto&) {
    known.emplace_back(name);
    if (!j.contains(name)) missing.emplace_back(name);
  });
  if (!missing.empty())
    throw UserError(fmt::format("the trace header lacks field{} {}", missing.size() > 1 ? "s" : "",
                                fmt::join(missing, ", ")));
  std::vector<std::string> unknown;
  for (const auto& [k, v] : j.items())
    if (std::find(known.begin(), known.end(), k) == known.end()) unknown.push_back(k);
  if (!unknown.empty())
    throw UserError(fmt::format("the trace header has unknown field{} {} (written by a newer trailsim?)",
                                unknown.size() > 1 ? "s" : "", fmt::join(unknown, ", ")));
  for_each_field(h, [&](const char* name, auto& v) {
    using T = std::decay_t<decltype(v)>;
    const json& x = j.at(name);
    if constexpr (std::is_same_v<T, std::string>) {
      if (!x.is_string()) throw UserError(fmt::format("trace header field '{}' must be a string, got {}", name, x.dump()));
      v = x.get<std::string>();
    } else {
      if (is_fingerprint(name)) {
        if (!x.is_string())
          throw UserError(fmt::format("trace header field '{}' must be a hex string, got {}", name, x.dump()));
        v = static_cast<T>(parse_hex64(x.get<std::string>(), name));
        return;
      }
      if (!x.is_number_unsigned() && !(x.is_number_integer() && x.get<int64_t>() >= 0))
        throw UserError(fmt::format("trace header field '{}' must be an unsigned integer, got {}", name, x.dump()));
      const uint64_t u = x.get<uint64_t>();
      if (u > std::numeric_limits<T>::max())
        throw UserError(fmt::format("trace header field '{}' = {} is out of range (at most {})", name, u,
                                    std::numeric_limits<T>::max()));
      v = static_cast<T>(u);
    }
  });
  return h;
}

void check_fingerprint(const TraceHeader& h, uint64_t bvh_fingerprint, uint64_t hash_fingerprint,
                       const std::string& path) {
  std::vector<std::string> bad;
  if (h.bvh_fingerprint != bvh_fingerprint)
    bad.push_back(fmt::format("BVH fingerprint {} in the trace, {} here", hex64(h.bvh_fingerprint), hex64(bvh_fingerprint)));
  if (h.hash_fingerprint != hash_fingerprint)
    bad.push_back(
        fmt::format("hash fingerprint {} in the trace, {} here", hex64(h.hash_fingerprint), hex64(hash_fingerprint)));
  if (!bad.empty())
    throw UserError(fmt::format(
        "{}: the trace was taken on another BVH/hash (rebuild with the same scene and options; the trace says "
        "scene {}, quality {}, leaf size {}): {}",
        path, h.scene, h.bvh_quality, h.max_leaf_size, fmt::join(bad, "; ")));
}

// --------------------------------------------------------------------- writer

void chunk_pixel_stats(std::span<const RayRecord> rays, uint32_t width, TraceChunkInfo& info) {
  info.has_pixels = true;
  info.x_min = info.x_max = 0;
  info.x_sum = info.y_sum = 0;
  if (width == 0 || rays.empty()) return;
  uint32_t lo = UINT32_MAX, hi = 0;
  for (const RayRecord& r : rays) {
    const uint32_t x = r.pixel % width;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
    info.x_sum += x;
    info.y_sum += r.pixel / width;
  }
  info.x_min = lo;
  info.x_max = hi;
}

namespace {

/// The uncompressed payload of a chunk: RayRecord[rays] then Event[events],
/// as they lie in memory, into `s` (its capacity reused). (Measured on
/// conference, diffuse: zstd finds the events that neighbouring rays repeat
/// better in this layout than in one split by field, 70 against 95 bytes per
/// ray.)
void encode_chunk_payload(const std::vector<RayRecord>& rays, const std::vector<Event>& events, std::string& s) {
  s.clear();
  s.reserve(rays.size() * sizeof(RayRecord) + events.size() * sizeof(Event));
  s.append(reinterpret_cast<const char*>(rays.data()), rays.size() * sizeof(RayRecord));
  s.append(reinterpret_cast<const char*>(events.data()), events.size() * sizeof(Event));
}

struct PendingChunk {
  TraceChunkInfo info;
  std::string compressed;
  uint32_t crc = 0;
};

struct FreeCCtx {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};

/// What compress_payload keeps from chunk to chunk, so that a long capture
/// does not allocate a chunk's worth per chunk: the output buffer and the
/// context (ZSTD_compress makes one per call, 1.3 MB at level 3 by
/// ZSTD_estimateCCtxSize in zstd 1.5.4; with the same level,
/// ZSTD_compressCCtx writes the same frame).
struct CompressScratch {
  std::unique_ptr<char[]> out;
  std::size_t out_size = 0;
  std::unique_ptr<ZSTD_CCtx, FreeCCtx> cctx;
};

/// The index entry of a chunk as far as its rays give it (not its place in
/// the file, nor its compressed size), and its payload into `payload` (its
/// capacity reused).
void encode_chunk(uint64_t first_ray, const std::vector<RayRecord>& rays, const std::vector<Event>& events,
                  uint32_t width, TraceChunkInfo& info, std::string& payload) {
  info = TraceChunkInfo{};
  chunk_pixel_stats(rays, width, info);
  info.first_ray = first_ray;
  info.ray_count = static_cast<uint32_t>(rays.size());
  info.event_count = events.size();
  encode_chunk_payload(rays, events, payload);
  info.raw_bytes = payload.size();
}

/// Compresses a chunk's payload into c.compressed (its capacity reused) and
/// fills the rest of c. Pure: the same payload gives the same bytes.
void compress_payload(const std::string& raw, int level, CompressScratch& scratch, PendingChunk& c) {
  // Uninitialised: the bound is about the raw size, the frame far smaller.
  const std::size_t bound = ZSTD_compressBound(raw.size());
  if (scratch.out_size < bound) {
    scratch.out.reset(new char[bound]);
    scratch.out_size = bound;
  }
  if (!scratch.cctx) {
    scratch.cctx.reset(ZSTD_createCCtx());
    if (!scratch.cctx) throw std::bad_alloc();
  }
  const std::size_t n = ZSTD_compressCCtx(scratch.cctx.get(), scratch.out.get(), bound, raw.data(), raw.size(), level);
  if (ZSTD_isError(n)) TS_PANIC(fmt::format("ZSTD_compress failed: {}", ZSTD_getErrorName(n)));
  c.compressed.assign(scratch.out.get(), n);
  c.info.compressed_bytes = n;
  c.crc = crc_of(c.compressed.data(), n);
}

}  // namespace

struct TraceWriter::Impl {
  std::string path, tmp;
  TraceHeader header;
  uint32_t rays_per_chunk;
  int level;
  unsigned threads = 1;
  std::FILE* f = nullptr;
  uint64_t offset = 0;  // bytes written so far
  uint64_t rays_added = 0;
  bool finished = false;
  // The chunk being filled.
  uint64_t chunk_first = 0;
  std::vector<RayRecord> rays;
  std::vector<Event> events;
  std::vector<TraceChunkInfo> index;  // of the chunks written
  // Compression on the calling thread (threads <= 1).
  CompressScratch scratch;
  std::string payload;
  PendingChunk pending;

  // Chunks being compressed, in file order, by `threads` compressor threads
  // that live as long as the writer, each with its own CompressScratch; a
  // written chunk's job (payload and frame buffers) is kept for a later
  // chunk. So a capture of any length allocates no chunk buffers once its
  // largest chunk has been seen (a thread per chunk, as std::async gave,
  // could keep nothing from one chunk to the next).
  struct Job {
    std::string payload;
    PendingChunk out;
    std::exception_ptr error;
    bool done = false;
  };
  std::deque<std::unique_ptr<Job>> jobs;  // in file order, done or not
  std::deque<Job*> todo;                  // not started yet
  std::vector<std::unique_ptr<Job>> spare;  // written: their buffers are reused
  std::vector<std::thread> pool;
  std::mutex mu;
  std::condition_variable cv_todo, cv_done;
  bool closing = false;

  void compressor() {
    CompressScratch own;
    for (;;) {
      Job* j;
      {
        std::unique_lock lk(mu);
        cv_todo.wait(lk, [&] { return closing || !todo.empty(); });
        if (closing) return;
        j = todo.front();
        todo.pop_front();
      }
      std::exception_ptr err;
      try {
        compress_payload(j->payload, level, own, j->out);
      } catch (...) {
        err = std::current_exception();
      }
      {
        std::lock_guard lk(mu);
        j->error = err;
        j->done = true;
      }
      cv_done.notify_all();
    }
  }

  /// Stops the compressor threads; jobs not started stay in `jobs` undone
  /// (only after drain(0), or when the writer is abandoned).
  void stop_pool() {
    {
      std::lock_guard lk(mu);
      closing = true;
    }
    cv_todo.notify_all();
    for (std::thread& t : pool) t.join();
    pool.clear();
    todo.clear();
    closing = false;
  }

  void write(const void* data, std::size_t n) {
    if (n && std::fwrite(data, 1, n, f) != n)
      throw UserError(fmt::format("{}: write failed at byte {} (disk full?): {}", path, offset, std::strerror(errno)));
    offset += n;
  }
  void write(const std::string& s) { write(s.data(), s.size()); }

  void write_chunk(PendingChunk& c) {
    c.info.file_offset = offset;
    std::string h;
    h.append(kChunkMagic, 4);
    put<uint64_t>(h, c.info.first_ray);
    put<uint32_t>(h, c.info.ray_count);
    put<uint64_t>(h, c.info.event_count);
    put<uint64_t>(h, c.info.raw_bytes);
    put<uint64_t>(h, c.info.compressed_bytes);
    put<uint32_t>(h, c.crc);
    TS_ASSERT(h.size() == kChunkHeaderBytes, "chunk header size");
    write(h);
    write(c.compressed);
    index.push_back(c.info);
  }

  void drain(std::size_t keep) {
    while (jobs.size() > keep) {
      Job& j = *jobs.front();
      {
        std::unique_lock lk(mu);
        cv_done.wait(lk, [&] { return j.done; });
      }
      if (j.error) std::rethrow_exception(j.error);
      write_chunk(j.out);
      spare.push_back(std::move(jobs.front()));
      jobs.pop_front();
    }
  }

  void flush_chunk() {
    if (rays.empty()) return;
    const uint64_t raw = rays.size() * sizeof(RayRecord) + events.size() * sizeof(Event);
    if (raw > kMaxChunkRawBytes)
      throw UserError(fmt::format("{}: ray {} has {} events, more than a trace chunk holds ({} bytes at most)", path,
                                  chunk_first, events.size(), kMaxChunkRawBytes));
    const uint64_t count = rays.size();
    if (threads <= 1) {
      encode_chunk(chunk_first, rays, events, header.width, pending.info, payload);
      compress_payload(payload, level, scratch, pending);
      write_chunk(pending);
    } else {
      drain(threads - 1);
      std::unique_ptr<Job> j;
      if (spare.empty()) {
        j = std::make_unique<Job>();
      } else {
        j = std::move(spare.back());
        spare.pop_back();
      }
      j->done = false;
      j->error = nullptr;
      encode_chunk(chunk_first, rays, events, header.width, j->out.info, j->payload);
      Job* raw_job = j.get();
      {
        std::lock_guard lk(mu);
        jobs.push_back(std::move(j));
        todo.push_back(raw_job);
      }
      cv_todo.notify_one();
    }
    chunk_first += count;
    rays.clear();
    events.clear();
  }
};

TraceWriter::TraceWriter(const std::string& path, const TraceHeader& header, uint32_t rays_per_chunk,
                         int zstd_level)
    : impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  Impl& m = *impl_;
  m.path = path;
  m.header = header;
  m.rays_per_chunk = std::max<uint32_t>(1, rays_per_chunk);
  m.level = zstd_level;
  if (zstd_level < ZSTD_minCLevel() || zstd_level > ZSTD_maxCLevel())
    throw UserError(fmt::format("zstd level {} out of range [{}, {}]", zstd_level, ZSTD_minCLevel(), ZSTD_maxCLevel()));
  // A header read from an older trace is written as this writer's version.
  m.header.version = kTraceVersion;
  const fs::path target(path);
  if (target.filename().empty()) throw UserError(fmt::format("{}: not a file name", path));
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  m.tmp = (dir / fmt::format(".{}.tmp{}", target.filename().string(), ::getpid())).string();
  m.f = std::fopen(m.tmp.c_str(), "wb");
  if (!m.f) {
    const int e = errno;
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw UserError(fmt::format("{}: cannot write the trace: folder {} does not exist", path, dir.string()));
    throw UserError(fmt::format("{}: cannot write the trace (temporary file {}): {}", path, m.tmp, std::strerror(e)));
  }
  const std::string hj = m.header.to_json().dump();
  std::string pre;
  pre.append(kMagic, 8);
  put<uint32_t>(pre, kTraceVersion);
  put<uint32_t>(pre, kByteOrderMark);
  put<uint32_t>(pre, static_cast<uint32_t>(hj.size()));
  pre += hj;
  put<uint32_t>(pre, crc_of(hj.data(), hj.size()));
  m.write(pre);
}

TraceWriter::~TraceWriter() {
  if (!impl_) return;
  Impl& m = *impl_;
  m.stop_pool();  // jobs running finish, the others are dropped
  if (m.f) std::fclose(m.f);
  if (!m.finished) std::remove(m.tmp.c_str());
}

void TraceWriter::set_threads(unsigned threads) {
  Impl& m = *impl_;
  m.drain(0);
  m.stop_pool();
  m.threads = std::max(1u, threads);
  if (m.threads > 1)
    for (unsigned t = 0; t < m.threads; ++t) m.pool.emplace_back([&m] { m.compressor(); });
}

void TraceWriter::add_ray(const RayRecord& rec, std::span<const Event> events) {
  Impl& m = *impl_;
  TS_ASSERT(!m.finished, "add_ray after finish");
  TS_ASSERT(rec.event_count == events.size(),
            fmt::format("ray {}: event_count {} but {} events given", m.rays_added, rec.event_count, events.size()));
  if (!m.rays.empty() &&
      (m.rays.size() + 1) * sizeof(RayRecord) + (m.events.size() + events.size()) * sizeof(Event) > kChunkFlushBytes)
    m.flush_chunk();
  m.rays.push_back(rec);
  m.events.insert(m.events.end(), events.begin(), events.end());
  ++m.rays_added;
  if (m.rays.size() >= m.rays_per_chunk) m.flush_chunk();
}

void TraceWriter::finish() {
  namespace fs = std::filesystem;
  Impl& m = *impl_;
  TS_ASSERT(!m.finished, "finish called twice");
  if (m.rays_added != m.header.ray_count)
    TS_PANIC(fmt::format("{}: the header says {} rays, {} were added", m.path, m.header.ray_count, m.rays_added));
  m.flush_chunk();
  m.drain(0);
  const uint64_t index_offset = m.offset;
  std::string idx;
  idx.append(kIndexMagic, 4);
  put<uint64_t>(idx, m.index.size());
  for (const TraceChunkInfo& c : m.index) {
    put<uint64_t>(idx, c.file_offset);
    put<uint64_t>(idx, c.first_ray);
    put<uint32_t>(idx, c.ray_count);
    put<uint64_t>(idx, c.event_count);
    put<uint64_t>(idx, c.raw_bytes);
    put<uint64_t>(idx, c.compressed_bytes);
    put<uint32_t>(idx, c.x_min);
    put<uint32_t>(idx, c.x_max);
    put<uint64_t>(idx, c.x_sum);
    put<uint64_t>(idx, c.y_sum);
  }
  put<uint32_t>(idx, crc_of(idx.data(), idx.size()));
  put<uint64_t>(idx, index_offset);
  idx.append(kEndMagic, 8);
  m.write(idx);
  const bool flushed = std::fflush(m.f) == 0 && ::fsync(::fileno(m.f)) == 0;
  const bool closed = std::fclose(m.f) == 0;
  m.f = nullptr;
  if (!flushed || !closed) throw UserError(fmt::format("{}: write failed (disk full?): {}", m.path, std::strerror(errno)));
  std::error_code ec;
  fs::rename(m.tmp, m.path, ec);
  if (ec) throw UserError(fmt::format("{}: cannot move the finished trace into place: {}", m.path, ec.message()));
  m.finished = true;
}

uint64_t TraceWriter::bytes_written() const { return impl_->offset; }

// --------------------------------------------------------------------- reader

struct TraceReader::Impl {
  std::string path;
  int fd = -1;
  uint64_t size = 0;
  uint64_t header_end = 0;
  uint64_t index_offset = 0;
  TraceHeader header;
  uint32_t version = kTraceVersion;
  uint64_t entry_bytes = kIndexEntryBytes;  // of this file's version
  std::vector<TraceChunkInfo> chunks;
  uint64_t raw = 0, events = 0;

  [[noreturn]] void fail(uint64_t at, const std::string& what) const {
    throw UserError(fmt::format("{}: byte {}: {}", path, at, what));
  }
  [[noreturn]] void truncated(const std::string& what) const {
    throw UserError(fmt::format("{}: truncated at byte {} {}", path, size, what));
  }

  /// read_at into a buffer the caller keeps (resized to n).
  void read_into(uint64_t at, uint64_t n, std::vector<unsigned char>& buf) const {
    if (at > size || n > size - at) TS_PANIC("read_at past the end; sizes must be checked first");
    if (buf.size() < n) buf.resize(n);
    uint64_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd, buf.data() + done, n - done, static_cast<off_t>(at + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0)
        throw UserError(fmt::format("{}: byte {}: read failed: {}", path, at + done,
                                    r < 0 ? std::strerror(errno) : "file shrank while being read"));
      done += static_cast<uint64_t>(r);
    }
  }

  std::vector<unsigned char> read_at(uint64_t at, uint64_t n) const {
    std::vector<unsigned char> buf;
    read_into(at, n, buf);
    return buf;
  }

  /// The footer is missing or wrong: walk the chunks to say where the file
  /// ends and what it should have held there.
  [[noreturn]] void diagnose_end() const {
    uint64_t pos = header_end, rays = 0;
    for (std::size_t k = 0;; ++k) {
      if (pos == size)
        truncated(fmt::format("after {} complete chunk{} ({} of {} rays); the index and footer are missing (the capture "
                              "did not finish)",
                              k, k == 1 ? "" : "s", rays, header.ray_count));
      if (size - pos < 4)
        truncated(fmt::format("of expected at least {}: inside the header of chunk {} (at byte {})", pos + kChunkHeaderBytes,
                              k, pos));
      const auto m = read_at(pos, 4);
      if (std::memcmp(m.data(), kChunkMagic, 4) == 0) {
        if (size - pos < kChunkHeaderBytes)
          truncated(fmt::format("of expected at least {}: inside the header of chunk {} (at byte {})",
                                pos + kChunkHeaderBytes, k, pos));
        const auto h = read_at(pos, kChunkHeaderBytes);
        const uint64_t comp = get<uint64_t>(h.data() + 32);
        if (comp > size)
          truncated(fmt::format("or corrupt: chunk {} at byte {} claims {} compressed bytes", k, pos, comp));
        const uint64_t end = pos + kChunkHeaderBytes + comp;
        if (end > size) truncated(fmt::format("of expected {}: inside chunk {} (at byte {})", end, k, pos));
        rays += get<uint32_t>(h.data() + 12);
        pos = end;
      } else if (std::memcmp(m.data(), kIndexMagic, 4) == 0) {
        if (size - pos < 12)
          truncated(fmt::format("of expected at least {}: inside the index (at byte {})", pos + kIndexFixed + kFooterBytes, pos));
        uint64_t expect = 0;
        {
          const auto h = read_at(pos, 12);
          const uint64_t n = get<uint64_t>(h.data() + 4);
          if (n <= size / entry_bytes) expect = pos + kIndexFixed + n * entry_bytes + kFooterBytes;
        }
        if (expect == size) fail(size - 8, fmt::format("bad footer magic \"{}\", expected \"TRLSIMEN\" (corrupt file)",
                                                       printable(read_at(size - 8, 8).data(), 8)));
        if (expect > size)
          truncated(fmt::format("of expected {}: inside the {} (at byte {})", expect,
                                size < expect - kFooterBytes ? "index" : "footer", size < expect - kFooterBytes ? pos : expect - kFooterBytes));
        truncated(fmt::format("or corrupt: the index at byte {} is followed by garbage or cut short", pos));
      } else {
        fail(pos, fmt::format("expected chunk {} (\"CHNK\") or the index (\"INDX\"), found \"{}\" (corrupt file)", k,
                              printable(m.data(), 4)));
      }
    }
  }

  void open() {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw UserError(fmt::format("{}: cannot open the trace: {}", path, std::strerror(errno)));
    struct stat st{};
    if (::fstat(fd, &st) != 0) throw UserError(fmt::format("{}: cannot stat: {}", path, std::strerror(errno)));
    if (!S_ISREG(st.st_mode)) throw UserError(fmt::format("{}: not a regular file", path));
    size = static_cast<uint64_t>(st.st_size);

    // Preamble.
    const auto m = read_at(0, std::min<uint64_t>(size, 8));
    if (m.size() < 8 || std::memcmp(m.data(), kMagic, 8) != 0) {
      if (m.size() < 8 && std::equal(m.begin(), m.end(), kMagic))
        truncated(fmt::format("of expected at least {}: inside the preamble", kPreambleFixed));
      fail(0, fmt::format("not a trailsim trace: magic \"{}\", expected \"TRLSIMTR\"", printable(m.data(), m.size())));
    }
    if (size < kPreambleFixed) truncated(fmt::format("of expected at least {}: inside the preamble", kPreambleFixed));
    const auto p = read_at(0, kPreambleFixed);
    const uint32_t version = get<uint32_t>(p.data() + 8);
    const uint32_t bom = get<uint32_t>(p.data() + 12);
    if (bom == kByteOrderSwapped)
      fail(12, "byte-order mark 0x04030201: the trace was written on a machine of the other byte order; this trailsim "
               "reads traces of its own byte order only");
    if (version < kTraceOldestVersion || version > kTraceVersion)
      fail(8, fmt::format("trace format version {}; this trailsim reads versions {} to {}", version,
                          kTraceOldestVersion, kTraceVersion));
    this->version = version;
    entry_bytes = version >= 2 ? kIndexEntryBytes : kIndexEntryBytesV1;
    if (bom != kByteOrderMark) fail(12, fmt::format("bad byte-order mark 0x{:08x}, expected 0x01020304 (corrupt file)", bom));
    const uint64_t hlen = get<uint32_t>(p.data() + 16);
    if (hlen > kMaxHeaderBytes)
      fail(16, fmt::format("header length {} is more than the {} a header may have (corrupt file)", hlen, kMaxHeaderBytes));
    header_end = kPreambleFixed + hlen + 4;
    if (size < header_end) truncated(fmt::format("of expected at least {}: inside the header", header_end));

    // Header.
    const auto hb = read_at(kPreambleFixed, hlen + 4);
    const uint32_t stored = get<uint32_t>(hb.data() + hlen);
    const uint32_t computed = crc_of(hb.data(), hlen);
    if (stored != computed)
      fail(kPreambleFixed + hlen,
           fmt::format("header checksum mismatch (stored 0x{:08x}, computed 0x{:08x}): the file is corrupt", stored, computed));
    json hj;
    try {
      hj = json::parse(hb.begin(), hb.begin() + static_cast<std::ptrdiff_t>(hlen));
    } catch (const json::exception& e) {
      fail(kPreambleFixed, fmt::format("the header is not valid JSON: {}", e.what()));
    }
    try {
      header = TraceHeader::from_json(hj);
    } catch (const UserError& e) {
      fail(kPreambleFixed, e.what());
    }
    if (header.version != version)
      fail(kPreambleFixed, fmt::format("the header says version {}, the preamble {}", header.version, version));

    // Footer and index.
    if (size < header_end + kIndexFixed + kFooterBytes) diagnose_end();
    const auto ft = read_at(size - kFooterBytes, kFooterBytes);
    if (std::memcmp(ft.data() + 8, kEndMagic, 8) != 0) diagnose_end();
    index_offset = get<uint64_t>(ft.data());
    if (index_offset < header_end || index_offset > size - kFooterBytes - kIndexFixed)
      fail(size - kFooterBytes, fmt::format("index offset {} is outside [{}, {}] (corrupt file)", index_offset, header_end,
                                            size - kFooterBytes - kIndexFixed));
    const uint64_t index_bytes = size - kFooterBytes - index_offset;
    const auto ib = read_at(index_offset, index_bytes);
    if (std::memcmp(ib.data(), kIndexMagic, 4) != 0)
      fail(index_offset, fmt::format("expected the index (\"INDX\"), found \"{}\" (corrupt file)", printable(ib.data(), 4)));
    const uint64_t n = get<uint64_t>(ib.data() + 4);
    if (n > index_bytes / entry_bytes || kIndexFixed + n * entry_bytes != index_bytes)
      fail(index_offset + 4, fmt::format("an index of {} chunks needs {} bytes; {} are there (corrupt file)", n,
                                         n <= size ? std::to_string(kIndexFixed + n * entry_bytes) : "more", index_bytes));
    const uint32_t istored = get<uint32_t>(ib.data() + index_bytes - 4);
    const uint32_t icomputed = crc_of(ib.data(), index_bytes - 4);
    if (istored != icomputed)
      fail(index_offset, fmt::format("index checksum mismatch (stored 0x{:08x}, computed 0x{:08x}): the file is corrupt",
                                     istored, icomputed));

    uint64_t expect_off = header_end, expect_ray = 0;
    chunks.resize(n);
    for (uint64_t i = 0; i < n; ++i) {
      const unsigned char* e = ib.data() + 12 + i * entry_bytes;
      TraceChunkInfo& c = chunks[i];
      c.file_offset = get<uint64_t>(e);
      c.first_ray = get<uint64_t>(e + 8);
      c.ray_count = get<uint32_t>(e + 16);
      c.event_count = get<uint64_t>(e + 20);
      c.raw_bytes = get<uint64_t>(e + 28);
      c.compressed_bytes = get<uint64_t>(e + 36);
      const uint64_t at = index_offset + 12 + i * entry_bytes;
      if (version >= 2) {
        c.has_pixels = true;
        c.x_min = get<uint32_t>(e + 44);
        c.x_max = get<uint32_t>(e + 48);
        c.x_sum = get<uint64_t>(e + 52);
        c.y_sum = get<uint64_t>(e + 60);
        const uint64_t w = header.width;
        // Columns within the image and sums they can make; read_chunk checks
        // them against the rays exactly.
        if (c.x_min > c.x_max || (w && c.x_max >= w) || (!w && (c.x_max || c.x_sum || c.y_sum)) ||
            c.x_sum > uint64_t(c.ray_count) * c.x_max || c.x_sum < uint64_t(c.ray_count) * c.x_min)
          fail(at + 44, fmt::format("index entry {}: pixel columns {}..{} summing to {} over {} rays do not fit an "
                                    "image {} wide (corrupt file)", i, c.x_min, c.x_max, c.x_sum, c.ray_count, w));
      }
      if (c.file_offset != expect_off)
        fail(at, fmt::format("index entry {} puts chunk {} at byte {}; the previous chunk ends at byte {}", i, i,
                             c.file_offset, expect_off));
      // file_offset == expect_off <= index_offset: no underflow.
      if (index_offset - c.file_offset < kChunkHeaderBytes ||
          c.compressed_bytes > index_offset - c.file_offset - kChunkHeaderBytes)
        fail(at, fmt::format("chunk {} at byte {} of {} compressed bytes runs past the index at byte {}", i, c.file_offset,
                             c.compressed_bytes, index_offset));
      if (c.first_ray != expect_ray)
        fail(at, fmt::format("chunk {} starts at ray {}; the chunks before it hold rays up to {}", i, c.first_ray, expect_ray));
      if (c.ray_count == 0) fail(at, fmt::format("chunk {} holds no rays", i));
      if (c.raw_bytes > kMaxChunkRawBytes)
        fail(at, fmt::format("chunk {} declares {} uncompressed bytes, more than the {} a chunk may hold", i, c.raw_bytes,
                             kMaxChunkRawBytes));
      if (c.event_count > c.raw_bytes / sizeof(Event) ||
          c.raw_bytes != uint64_t(c.ray_count) * sizeof(RayRecord) + c.event_count * sizeof(Event))
        fail(at, fmt::format("chunk {}: {} rays and {} events do not make {} uncompressed bytes", i, c.ray_count,
                             c.event_count, c.raw_bytes));
      expect_off = c.file_offset + kChunkHeaderBytes + c.compressed_bytes;
      expect_ray += c.ray_count;
      raw += c.raw_bytes;
      events += c.event_count;
    }
    if (expect_off != index_offset)
      fail(index_offset, fmt::format("the chunks end at byte {}, the index starts at byte {}", expect_off, index_offset));
    if (expect_ray != header.ray_count)
      fail(index_offset, fmt::format("the header says {} rays, the chunks hold {}", header.ray_count, expect_ray));
  }
};

TraceReader::TraceReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  try {
    impl_->open();
  } catch (...) {
    if (impl_->fd >= 0) ::close(impl_->fd);
    impl_->fd = -1;
    throw;
  }
}

TraceReader::~TraceReader() {
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

const TraceHeader& TraceReader::header() const { return impl_->header; }
std::size_t TraceReader::chunk_count() const { return impl_->chunks.size(); }
const TraceChunkInfo& TraceReader::chunk_info(std::size_t i) const {
  TS_ASSERT(i < impl_->chunks.size(), fmt::format("chunk {} of {}", i, impl_->chunks.size()));
  return impl_->chunks[i];
}
uint64_t TraceReader::file_bytes() const { return impl_->size; }
uint64_t TraceReader::raw_bytes() const { return impl_->raw; }
uint64_t TraceReader::event_count() const { return impl_->events; }
const std::string& TraceReader::path() const { return impl_->path; }

namespace {
// The calling thread's zstd decompression context, reset for a new frame.
ZSTD_DCtx* thread_dctx(const std::string& where) {
  struct Deleter {
    void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
  };
  thread_local std::unique_ptr<ZSTD_DCtx, Deleter> dctx(ZSTD_createDCtx());
  if (!dctx) throw UserError(fmt::format("{}: cannot make a zstd decompression context (out of memory?)", where));
  ZSTD_DCtx_reset(dctx.get(), ZSTD_reset_session_only);
  return dctx.get();
}

// A chunk's 44-byte header (magic, counts) against its index entry.
void check_chunk_header(const unsigned char* h, const TraceChunkInfo& c, const std::string& where) {
  if (std::memcmp(h, kChunkMagic, 4) != 0)
    throw UserError(fmt::format("{}: expected \"CHNK\", found \"{}\" (corrupt file)", where, printable(h, 4)));
  const uint64_t first = get<uint64_t>(h + 4);
  const uint32_t rays = get<uint32_t>(h + 12);
  const uint64_t events = get<uint64_t>(h + 16);
  const uint64_t raw = get<uint64_t>(h + 24);
  const uint64_t comp = get<uint64_t>(h + 32);
  if (first != c.first_ray || rays != c.ray_count || events != c.event_count || raw != c.raw_bytes ||
      comp != c.compressed_bytes)
    throw UserError(fmt::format(
        "{}: the chunk header (first ray {}, {} rays, {} events, {} / {} bytes) disagrees with the index (first ray {}, "
        "{} rays, {} events, {} / {} bytes): the file is corrupt",
        where, first, rays, events, raw, comp, c.first_ray, c.ray_count, c.event_count, c.raw_bytes, c.compressed_bytes));
}

// The chunk's rays against the image part of its index entry (version 2).
void check_pixel_stats(const TraceChunkInfo& c, std::span<const RayRecord> rays, uint32_t width, const std::string& where) {
  if (!c.has_pixels) return;
  TraceChunkInfo got;
  chunk_pixel_stats(rays, width, got);
  if (got.x_min != c.x_min || got.x_max != c.x_max || got.x_sum != c.x_sum || got.y_sum != c.y_sum)
    throw UserError(fmt::format("{}: the index says its rays' pixels lie in columns {}..{} (column sum {}, row sum {}); "
                                "the rays say {}..{} ({}, {}): the file is corrupt",
                                where, c.x_min, c.x_max, c.x_sum, c.y_sum, got.x_min, got.x_max, got.x_sum, got.y_sum));
}
}  // namespace

void TraceReader::read_chunk_rays(std::size_t i, std::vector<RayRecord>& out) const {
  const Impl& m = *impl_;
  const TraceChunkInfo& c = chunk_info(i);
  const std::string where = fmt::format("{}: chunk {} at byte {}", m.path, i, c.file_offset);
  thread_local std::vector<unsigned char> buf;
  // The compressed bytes are read in steps as the decompressor needs them:
  // the ray records are the payload's first bytes, so most of a chunk is
  // never read.
  const uint64_t total = kChunkHeaderBytes + c.compressed_bytes;
  uint64_t have = std::min<uint64_t>(total, kChunkHeaderBytes + (64u << 10));
  m.read_into(c.file_offset, have, buf);
  check_chunk_header(buf.data(), c, where);
  out.resize(c.ray_count);
  ZSTD_DCtx* const dctx = thread_dctx(where);
  ZSTD_outBuffer o{out.data(), out.size() * sizeof(RayRecord), 0};
  ZSTD_inBuffer in{buf.data() + kChunkHeaderBytes, have - kChunkHeaderBytes, 0};
  uint64_t pos = have;  // the chunk's next byte not yet read
  while (o.pos < o.size) {
    const std::size_t ret = ZSTD_decompressStream(dctx, &o, &in);
    if (ZSTD_isError(ret)) throw UserError(fmt::format("{}: decompression failed: {}", where, ZSTD_getErrorName(ret)));
    if (o.pos == o.size) break;
    if (ret == 0) throw UserError(fmt::format("{}: decompression failed: the frame ends inside the ray records", where));
    if (in.pos == in.size) {
      if (pos == total)
        throw UserError(fmt::format("{}: decompression failed: the chunk ends inside the ray records", where));
      const uint64_t more = std::min<uint64_t>(total - pos, std::max<uint64_t>(64u << 10, pos));
      m.read_into(c.file_offset + pos, more, buf);
      in = ZSTD_inBuffer{buf.data(), more, 0};
      pos += more;
    }
  }
  uint64_t sum = 0;
  for (const RayRecord& r : out) sum += r.event_count;
  if (sum != c.event_count)
    throw UserError(fmt::format("{}: the rays' event counts add up to {}, the chunk holds {} events", where, sum,
                                c.event_count));
  check_pixel_stats(c, out, m.header.width, where);
}

void TraceReader::read_chunk(std::size_t i, TraceChunk& out) const {
  const Impl& m = *impl_;
  const TraceChunkInfo& c = chunk_info(i);
  const std::string where = fmt::format("{}: chunk {} at byte {}", m.path, i, c.file_offset);
  // The compressed bytes go to a buffer kept per thread, and the frame is
  // decompressed straight into `out` (rays, then events): no scratch copy of
  // the payload, and a reused `out` needs no new pages.
  thread_local std::vector<unsigned char> buf;
  m.read_into(c.file_offset, kChunkHeaderBytes + c.compressed_bytes, buf);
  check_chunk_header(buf.data(), c, where);
  const uint64_t raw = c.raw_bytes, comp = c.compressed_bytes;
  const uint32_t stored = get<uint32_t>(buf.data() + 40);
  const unsigned char* z = buf.data() + kChunkHeaderBytes;
  const uint32_t computed = crc_of(z, comp);
  if (stored != computed)
    throw UserError(fmt::format("{}: checksum mismatch (stored 0x{:08x}, computed 0x{:08x}): the file is corrupt", where,
                                stored, computed));
  const unsigned long long fsize = ZSTD_getFrameContentSize(z, comp);
  const uint64_t want = uint64_t(c.ray_count) * sizeof(RayRecord) + c.event_count * sizeof(Event);
  if (fsize == ZSTD_CONTENTSIZE_ERROR || fsize == ZSTD_CONTENTSIZE_UNKNOWN || fsize != raw || raw != want)
    throw UserError(fmt::format("{}: decompression failed: not one zstd frame of {} bytes ({} rays and {} events)",
                                where, raw, c.ray_count, c.event_count));
  out.first_ray = c.first_ray;
  out.rays.resize(c.ray_count);
  out.events.resize(c.event_count);
  ZSTD_DCtx* const dctx = thread_dctx(where);
  ZSTD_inBuffer in{z, comp, 0};
  uint64_t got = 0;
  std::size_t ret = 1;
  for (auto [dst, bytes] : {std::pair<void*, std::size_t>{out.rays.data(), out.rays.size() * sizeof(RayRecord)},
                            std::pair<void*, std::size_t>{out.events.data(), out.events.size() * sizeof(Event)}}) {
    ZSTD_outBuffer o{dst, bytes, 0};
    while (o.pos < o.size) {
      ret = ZSTD_decompressStream(dctx, &o, &in);
      if (ZSTD_isError(ret)) throw UserError(fmt::format("{}: decompression failed: {}", where, ZSTD_getErrorName(ret)));
      if (ret == 0 && o.pos < o.size) break;  // frame ended early
    }
    got += o.pos;
    if (o.pos < o.size) break;
  }
  if (got != raw || ret != 0 || in.pos != in.size)
    throw UserError(fmt::format("{}: decompression gave {} bytes, expected {}", where, got, raw));
  out.offsets.resize(out.rays.size() + 1);
  uint64_t sum = 0;
  out.offsets[0] = 0;
  for (std::size_t r = 0; r < out.rays.size(); ++r) {
    sum += out.rays[r].event_count;
    if (sum > c.event_count) break;
    out.offsets[r + 1] = sum;
  }
  if (sum != c.event_count) {
    uint64_t total = 0;
    for (const RayRecord& r : out.rays) total += r.event_count;
    throw UserError(fmt::format("{}: the rays' event counts add up to {}, the chunk holds {} events", where, total,
                                c.event_count));
  }
  check_pixel_stats(c, out.rays, m.header.width, where);
  // Every event's kind in range: one branch-free pass, then a search only
  // when it fails.
  bool bad = false;
  for (const Event& ev : out.events) bad |= static_cast<uint8_t>(ev.kind - 1) >= kEventKindMax;
  for (std::size_t e = 0; bad && e < out.events.size(); ++e) {
    const uint8_t k = out.events[e].kind;
    if (k < 1 || k > kEventKindMax) {
      const auto r = std::upper_bound(out.offsets.begin(), out.offsets.end(), e) - out.offsets.begin() - 1;
      throw UserError(fmt::format("{}: event {} (ray {}) has kind {}, not one of 1..{}", where, e,
                                  c.first_ray + static_cast<uint64_t>(r), k, kEventKindMax));
    }
  }
}

}  // namespace ts
