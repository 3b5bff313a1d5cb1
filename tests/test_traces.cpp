// The trace format (traces/FORMAT.md): round trips, deterministic host
// captures, and every way a file can be wrong, each refused with its message.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bvh/bvh.h"
#include "core/error.h"
#include "golden/golden.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "scene/scene.h"
#include "traces/capture.h"
#include "traces/event.h"
#include "traces/trace.h"

namespace ts {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using nlohmann::json;

// ------------------------------------------------------------------ helpers

std::string read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write_bytes(const fs::path& p, const std::string& s) {
  // Remove first: overwriting a file in place is a hundred times slower on
  // some file systems, and the byte-by-byte tests write thousands.
  fs::remove(p);
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(s.data(), static_cast<std::streamsize>(s.size()));
}

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

uint32_t crc(const std::string& s) { return static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(s.data()), s.size())); }

/// The message of the UserError `f` throws (fails the test when none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no UserError thrown";
  return {};
}

/// Opens a trace and reads every chunk (what a replay does).
void read_all(const std::string& path) {
  TraceReader r(path);
  TraceChunk c;
  for (std::size_t i = 0; i < r.chunk_count(); ++i) r.read_chunk(i, c);
}

/// A fresh folder per test, removed afterwards.
class Traces : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir = fs::temp_directory_path() / fmt::format("trailsim_test_traces_{}_{}", ::getpid(), info->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string file(const std::string& name) const { return (dir / name).string(); }
  /// Files in the folder (to see that nothing, not even a temporary, is left).
  std::vector<std::string> listing() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  }
};

TraceHeader sample_header(uint64_t rays, uint32_t width = 0) {
  TraceHeader h;
  h.width = width;
  h.height = width ? 100 : 0;
  h.trailsim_version = "test";
  h.scene = "hand-made";
  h.bvh_fingerprint = 0x0123456789abcdefull;
  h.hash_fingerprint = 0xfedcba9876543210ull;
  h.depth = 12;
  h.inner_nodes = 100;
  h.leaves = 101;
  h.triangles = 300;
  h.method = "hash";
  h.ray_type = "primary";
  h.ray_count = rays;
  return h;
}

/// Events of ray `r`: every kind, through the one recorder the captures use,
/// with arguments that differ from ray to ray. Ray r has (r * 7) % 23 rounds
/// of all 11 kinds, so some rays have none.
std::vector<Event> ray_events(uint32_t r, uint32_t rounds) {
  std::vector<Event> buf(rounds * 11 + 1);
  RecordingHooks h;
  h.out = buf.data();
  h.capacity = static_cast<uint32_t>(buf.size());
  for (uint32_t i = 0; i < rounds; ++i) {
    const uint32_t x = r * 1000 + i;
    h.node_fetch(static_cast<NodeRef>(x), 1ull << (i % 60) | x);
    h.box_test(static_cast<NodeRef>(x), i & 1, i & 2);
    h.descend(leaf_ref(x), static_cast<int>(i & 1), (i & 4) != 0);
    h.leaf(leaf_ref(x), x * 3, 1 + i % 4);
    h.tri_test(x * 3 + 1, (i % 3) == 0);
    h.backtrack(i % 300, static_cast<Source>(i % kSourceCount), static_cast<NodeRef>(x + 1), 0xffffffffffull + x);
    h.hash_read(x % 977, x % 1951);
    h.restart_fetch(static_cast<NodeRef>(x / 2));
    h.parent_step(static_cast<NodeRef>(x), static_cast<NodeRef>(x / 2));
    h.stack_op((i & 1) != 0, i % 64);
    h.tmask_cull(0x8000000000000001ull >> (i % 63));
  }
  EXPECT_FALSE(h.overflow());
  buf.resize(h.count);
  return buf;
}

RayRecord ray_record(uint32_t r, uint32_t events) {
  RayRecord rec{};
  rec.ray = {{float(r), 1.5f, -2.0f}, 1e-4f, {0.0f, 0.6f, 0.8f}, 1e30f};
  rec.t = 3.25f + float(r);
  rec.u = 0.25f;
  rec.v = 0.5f;
  rec.prim = r % 5 == 0 ? kNoHit : r * 3;
  rec.status = r % 11 == 0 ? kStatusStackOverflow : kStatusOk;
  rec.pixel = r * 2;
  rec.event_count = events;
  rec.sm = r % 28;
  rec.clock_start = 1000000ull * r;
  rec.clock_end = 1000000ull * r + 777;
  return rec;
}

/// Writes the hand-made trace of `rays` rays (see ray_events) and returns
/// what it holds.
struct Sample {
  std::vector<RayRecord> recs;
  std::vector<std::vector<Event>> events;
};
Sample write_sample(const std::string& path, uint32_t rays, uint32_t per_chunk, unsigned threads = 1,
                    bool big_ray = false, uint32_t width = 0) {
  Sample s;
  TraceWriter w(path, sample_header(rays, width), per_chunk);
  w.set_threads(threads);
  for (uint32_t r = 0; r < rays; ++r) {
    const uint32_t rounds = big_ray && r == rays / 2 ? 500 : (r * 7) % 23;
    s.events.push_back(ray_events(r, rounds));
    s.recs.push_back(ray_record(r, static_cast<uint32_t>(s.events.back().size())));
    w.add_ray(s.recs.back(), s.events.back());
  }
  w.finish();
  return s;
}

// ---------------------------------------------------------- header and JSON

TEST_F(Traces, HeaderJsonRoundTripsEveryField) {
  TraceHeader h = sample_header(42);
  h.producer = "cuda";
  h.device_name = "NVIDIA TITAN X";
  h.sm_count = 24;
  h.clock_khz = 1075000;
  h.driver_version = 12040;
  h.runtime_version = 12030;
  h.hash_d_size = 25;
  h.hash_t_size = 201;
  h.hash_d_entry_bits = 9;
  h.hash_t_entry_bits = 8;
  h.hash_scheme = "chd";
  h.hash_seed = 0xffffffffffffffffull;
  h.bvh_quality = "high";
  h.max_leaf_size = 4;
  h.blocks = 7;
  h.seed = 1ull << 63;
  h.width = 1024;
  h.height = 768;
  h.spp = 2;
  h.not_generated = 9;
  const json j = h.to_json();
  const TraceHeader g = TraceHeader::from_json(json::parse(j.dump()));
  EXPECT_EQ(g.to_json(), j);
  EXPECT_EQ(g.hash_seed, h.hash_seed);
  EXPECT_EQ(g.seed, h.seed);
  EXPECT_EQ(g.bvh_fingerprint, h.bvh_fingerprint);
  EXPECT_EQ(j["bvh_fingerprint"], "0123456789abcdef");
  EXPECT_EQ(g.device_name, h.device_name);
}

TEST_F(Traces, HeaderFromJsonNamesMissingAndBadFields) {
  json j = sample_header(1).to_json();
  j.erase("scene");
  j.erase("ray_type");
  const std::string e = error_of([&] { TraceHeader::from_json(j); });
  EXPECT_THAT(e, HasSubstr("scene"));
  EXPECT_THAT(e, HasSubstr("ray_type"));
  json k = sample_header(1).to_json();
  k["depth"] = "deep";
  EXPECT_THAT(error_of([&] { TraceHeader::from_json(k); }), HasSubstr("'depth'"));
  k = sample_header(1).to_json();
  k["width"] = 1ull << 40;
  EXPECT_THAT(error_of([&] { TraceHeader::from_json(k); }), HasSubstr("out of range"));
  k = sample_header(1).to_json();
  k["colour"] = "blue";
  EXPECT_THAT(error_of([&] { TraceHeader::from_json(k); }), HasSubstr("colour"));
  EXPECT_THAT(error_of([&] { TraceHeader::from_json(json::array()); }), HasSubstr("object"));
}

TEST_F(Traces, FingerprintMismatchNamesBoth) {
  const TraceHeader h = sample_header(1);
  EXPECT_NO_THROW(check_fingerprint(h, h.bvh_fingerprint, h.hash_fingerprint, "t.trace"));
  std::string e = error_of([&] { check_fingerprint(h, 0x1111, h.hash_fingerprint, "t.trace"); });
  EXPECT_THAT(e, HasSubstr("t.trace"));
  EXPECT_THAT(e, HasSubstr("the trace was taken on another BVH/hash (rebuild with the same scene and options"));
  EXPECT_THAT(e, HasSubstr("0123456789abcdef"));
  EXPECT_THAT(e, HasSubstr("0000000000001111"));
  e = error_of([&] { check_fingerprint(h, h.bvh_fingerprint, 0x2222, "t.trace"); });
  EXPECT_THAT(e, HasSubstr("fedcba9876543210"));
  EXPECT_THAT(e, HasSubstr("0000000000002222"));
}

// --------------------------------------------------------------- round trip

TEST_F(Traces, RoundTripEveryEventKindAcrossChunks) {
  const std::string path = file("rt.trace");
  // 37 rays, 5 per chunk: 8 chunks, the last one short; rays 0, 10, 20, 30
  // (first or last of a chunk, (r*7)%23 == 0 for r = 0, 23) have no events;
  // one ray in the middle has 5500.
  const Sample s = write_sample(path, 37, 5, 1, true);
  TraceReader r(path);
  EXPECT_EQ(r.header().to_json(), sample_header(37).to_json());
  ASSERT_EQ(r.chunk_count(), 8u);
  uint64_t events = 0;
  std::array<uint64_t, kEventKindMax + 1> kinds{};
  for (const auto& e : s.events) {
    events += e.size();
    for (const Event& ev : e) ++kinds[ev.kind];
  }
  for (int k = 1; k <= kEventKindMax; ++k) EXPECT_GT(kinds[k], 0u) << "kind " << k;
  EXPECT_EQ(r.event_count(), events);
  EXPECT_EQ(r.raw_bytes(), 37 * sizeof(RayRecord) + events * sizeof(Event));
  EXPECT_EQ(r.file_bytes(), fs::file_size(path));
  // Any order (seek).
  TraceChunk c;
  for (std::size_t i = r.chunk_count(); i-- > 0;) {
    r.read_chunk(i, c);
    const TraceChunkInfo& info = r.chunk_info(i);
    EXPECT_EQ(c.first_ray, i * 5);
    EXPECT_EQ(info.first_ray, i * 5);
    ASSERT_EQ(c.rays.size(), info.ray_count);
    ASSERT_EQ(c.offsets.size(), c.rays.size() + 1);
    for (std::size_t k = 0; k < c.rays.size(); ++k) {
      const std::size_t ray = c.first_ray + k;
      EXPECT_EQ(std::memcmp(&c.rays[k], &s.recs[ray], sizeof(RayRecord)), 0) << "ray " << ray;
      const auto ev = c.events_of(k);
      ASSERT_EQ(ev.size(), s.events[ray].size()) << "ray " << ray;
      if (!ev.empty()) {
        EXPECT_EQ(std::memcmp(ev.data(), s.events[ray].data(), ev.size_bytes()), 0) << "ray " << ray;
      }
    }
  }
}

TEST_F(Traces, EmptyTraceRoundTrips) {
  const std::string path = file("empty.trace");
  TraceWriter w(path, sample_header(0));
  w.finish();
  TraceReader r(path);
  EXPECT_EQ(r.chunk_count(), 0u);
  EXPECT_EQ(r.header().ray_count, 0u);
}

TEST_F(Traces, CompressionThreadsGiveTheSameBytes) {
  write_sample(file("a.trace"), 300, 7, 1);
  write_sample(file("b.trace"), 300, 7, 4);
  EXPECT_EQ(read_bytes(file("a.trace")), read_bytes(file("b.trace")));
}

/// An independent writer of the format, from FORMAT.md alone: it must give
/// the very bytes TraceWriter gives.
struct RawChunk {
  uint64_t first_ray = 0;
  uint32_t rays = 0;
  uint64_t events = 0;
  uint64_t raw = 0;
  std::string compressed;
  uint32_t x_min = 0, x_max = 0;  // version 2: the image fields of the index entry
  uint64_t x_sum = 0, y_sum = 0;
};
RawChunk raw_chunk(uint64_t first, const std::vector<RayRecord>& recs, const std::vector<Event>& ev, int level = 3,
                   uint32_t width = 0) {
  RawChunk c;
  if (width) {
    c.x_min = ~0u;
    for (const RayRecord& r : recs) {
      c.x_min = std::min(c.x_min, r.pixel % width);
      c.x_max = std::max(c.x_max, r.pixel % width);
      c.x_sum += r.pixel % width;
      c.y_sum += r.pixel / width;
    }
  }
  c.first_ray = first;
  c.rays = static_cast<uint32_t>(recs.size());
  c.events = ev.size();
  std::string payload(reinterpret_cast<const char*>(recs.data()), recs.size() * sizeof(RayRecord));
  payload.append(reinterpret_cast<const char*>(ev.data()), ev.size() * sizeof(Event));
  c.raw = payload.size();
  c.compressed.resize(ZSTD_compressBound(payload.size()));
  c.compressed.resize(ZSTD_compress(c.compressed.data(), c.compressed.size(), payload.data(), payload.size(), level));
  return c;
}
/// The chunks of a hand-made sample, `per_chunk` rays each, as the
/// independent writer makes them (image fields for an image `width` wide).
std::vector<RawChunk> raw_chunks(const Sample& s, uint32_t per_chunk, uint32_t width) {
  std::vector<RawChunk> chunks;
  const auto n = static_cast<uint32_t>(s.recs.size());
  for (uint32_t first = 0; first < n; first += per_chunk) {
    std::vector<RayRecord> recs;
    std::vector<Event> ev;
    for (uint32_t r = first; r < std::min(n, first + per_chunk); ++r) {
      recs.push_back(s.recs[r]);
      ev.insert(ev.end(), s.events[r].begin(), s.events[r].end());
    }
    chunks.push_back(raw_chunk(first, recs, ev, 3, width));
  }
  return chunks;
}
std::string raw_file(const std::string& header_json, const std::vector<RawChunk>& chunks, uint32_t version = 2) {
  std::string f = "TRLSIMTR";
  put<uint32_t>(f, version);
  put<uint32_t>(f, 0x01020304u);
  put<uint32_t>(f, static_cast<uint32_t>(header_json.size()));
  f += header_json;
  put<uint32_t>(f, crc(header_json));
  std::string index = "INDX";
  put<uint64_t>(index, chunks.size());
  for (const RawChunk& c : chunks) {
    put<uint64_t>(index, f.size());
    put<uint64_t>(index, c.first_ray);
    put<uint32_t>(index, c.rays);
    put<uint64_t>(index, c.events);
    put<uint64_t>(index, c.raw);
    put<uint64_t>(index, c.compressed.size());
    if (version >= 2) {
      put<uint32_t>(index, c.x_min);
      put<uint32_t>(index, c.x_max);
      put<uint64_t>(index, c.x_sum);
      put<uint64_t>(index, c.y_sum);
    }
    f += "CHNK";
    put<uint64_t>(f, c.first_ray);
    put<uint32_t>(f, c.rays);
    put<uint64_t>(f, c.events);
    put<uint64_t>(f, c.raw);
    put<uint64_t>(f, c.compressed.size());
    put<uint32_t>(f, crc(c.compressed));
    f += c.compressed;
  }
  const uint64_t index_offset = f.size();
  put<uint32_t>(index, crc(index));
  f += index;
  put<uint64_t>(f, index_offset);
  f += "TRLSIMEN";
  return f;
}

TEST_F(Traces, FormatMdDescribesTheWriterByteForByte) {
  // Without an image (its fields are 0) and with one 7 pixels wide (ray r
  // lies on pixel 2r: columns and rows change within a chunk).
  for (uint32_t width : {0u, 7u}) {
    const std::string path = file(fmt::format("w{}.trace", width));
    const Sample s = write_sample(path, 12, 5, 1, false, width);
    const std::vector<RawChunk> chunks = raw_chunks(s, 5, width);
    if (width) {
      EXPECT_GT(chunks[1].x_sum, 0u);
    }
    EXPECT_EQ(raw_file(sample_header(12, width).to_json().dump(), chunks), read_bytes(path)) << "width " << width;
    TraceReader r(path);
    for (std::size_t i = 0; i < r.chunk_count(); ++i) {
      EXPECT_TRUE(r.chunk_info(i).has_pixels);
      EXPECT_EQ(r.chunk_info(i).x_sum, chunks[i].x_sum);
      EXPECT_EQ(r.chunk_info(i).y_sum, chunks[i].y_sum);
      EXPECT_EQ(r.chunk_info(i).x_max, chunks[i].x_max);
    }
  }
}

// Version 1 (44-byte index entries, no image fields) is still read; its
// chunks say nothing of the image.
TEST_F(Traces, Version1FilesAreStillRead) {
  const std::string path = file("v1.trace");
  const Sample s = write_sample(path, 12, 5, 1, false, 7);
  const std::vector<RawChunk> chunks = raw_chunks(s, 5, 0);  // version 1: no image fields
  TraceHeader h = sample_header(12, 7);
  h.version = 1;
  write_bytes(path, raw_file(h.to_json().dump(), chunks, 1));
  TraceReader r(path);
  EXPECT_EQ(r.header().version, 1u);
  ASSERT_EQ(r.chunk_count(), 3u);
  TraceChunk c;
  for (std::size_t i = 0; i < r.chunk_count(); ++i) {
    EXPECT_FALSE(r.chunk_info(i).has_pixels);
    r.read_chunk(i, c);
    EXPECT_EQ(std::memcmp(c.rays.data(), &s.recs[c.first_ray], c.rays.size() * sizeof(RayRecord)), 0);
  }
  // Written again, it becomes version 2.
  const std::string again = file("v1_again.trace");
  {
    TraceWriter w(again, r.header(), 5);
    for (std::size_t i = 0; i < r.chunk_count(); ++i) {
      r.read_chunk(i, c);
      for (std::size_t k = 0; k < c.rays.size(); ++k) w.add_ray(c.rays[k], c.events_of(k));
    }
    w.finish();
  }
  TraceReader r2(again);
  EXPECT_EQ(r2.header().version, kTraceVersion);
  EXPECT_TRUE(r2.chunk_info(0).has_pixels);
}

// ---------------------------------------------------- refused: bad content

class BadTraces : public Traces {
 protected:
  std::string path;
  std::string good;
  void SetUp() override {
    Traces::SetUp();
    path = file("bad.trace");
    write_sample(path, 23, 5);
    good = read_bytes(path);
  }
  /// Writes `bytes` and returns the error of opening and reading it all.
  std::string refuse(const std::string& bytes) {
    write_bytes(path, bytes);
    return error_of([&] { read_all(path); });
  }
  uint64_t header_end() const {
    uint32_t len;
    std::memcpy(&len, good.data() + 16, 4);
    return 20 + len + 4;
  }
};

TEST_F(BadTraces, WrongMagic) {
  std::string b = good;
  b[0] = 'X';
  const std::string e = refuse(b);
  EXPECT_THAT(e, HasSubstr(path + ": byte 0: not a trailsim trace"));
  EXPECT_THAT(refuse("hello, world, this is no trace at all"), HasSubstr("not a trailsim trace"));
  EXPECT_THAT(refuse(""), HasSubstr("truncated at byte 0"));
}

TEST_F(BadTraces, OtherVersion) {
  std::string b = good;
  for (uint32_t v : {0u, 3u}) {
    std::memcpy(b.data() + 8, &v, 4);
    EXPECT_THAT(refuse(b), HasSubstr(fmt::format("byte 8: trace format version {}; this trailsim reads versions 1 to 2", v)));
  }
}

// The image fields of an index entry: out of the image when the file is
// opened, or not what the chunk's rays give when it is read.
TEST_F(BadTraces, ImageFieldsThatDoNotFit) {
  std::vector<RayRecord> recs = {ray_record(1, 11), ray_record(2, 22)};  // pixels 2 and 4
  std::vector<Event> ev = ray_events(1, 1);
  const std::vector<Event> ev2 = ray_events(2, 2);
  ev.insert(ev.end(), ev2.begin(), ev2.end());
  const std::string hdr = sample_header(2, 3).to_json().dump();  // 3 pixels wide: columns 2 and 1, rows 0 and 1
  RawChunk c = raw_chunk(0, recs, ev, 3, 3);
  EXPECT_EQ(c.x_min, 1u);
  EXPECT_EQ(c.x_sum, 3u);
  EXPECT_EQ(c.y_sum, 1u);
  write_bytes(path, raw_file(hdr, {c}));
  EXPECT_NO_THROW(read_all(path));
  RawChunk wide = c;
  wide.x_max = 3;  // column 3 of an image 3 wide
  EXPECT_THAT(refuse(raw_file(hdr, {wide})), HasSubstr("do not fit an image 3 wide"));
  RawChunk rows = c;
  rows.y_sum = 7;
  EXPECT_THAT(refuse(raw_file(hdr, {rows})), HasSubstr("the index says its rays' pixels lie in columns 1..2"));
  write_bytes(path, raw_file(hdr, {rows}));
  TraceReader rr(path);
  std::vector<RayRecord> only;
  EXPECT_THROW(rr.read_chunk_rays(0, only), UserError);
}

TEST_F(BadTraces, OtherByteOrder) {
  std::string b = good;
  std::reverse(b.begin() + 8, b.begin() + 12);   // version as the other order writes it
  std::reverse(b.begin() + 12, b.begin() + 16);  // byte-order mark
  EXPECT_THAT(refuse(b), HasSubstr("byte order"));
}

TEST_F(BadTraces, TruncatedAnywhere) {
  const uint64_t he = header_end();
  TraceReader r(path);
  const uint64_t c1 = r.chunk_info(1).file_offset;
  const uint64_t c1_end = c1 + 44 + r.chunk_info(1).compressed_bytes;
  uint64_t index_offset;
  std::memcpy(&index_offset, good.data() + good.size() - 16, 8);
  const std::vector<std::pair<uint64_t, std::string>> expect = {
      {5, "inside the preamble"},
      {17, "inside the preamble"},
      {he - 3, fmt::format("of expected at least {}: inside the header", he)},
      {he, "after 0 complete chunks (0 of 23 rays)"},
      {c1 + 10, "inside the header of chunk 1"},
      {c1 + 60, fmt::format("of expected {}: inside chunk 1 (at byte {})", c1_end, c1)},
      {index_offset, "after 5 complete chunks (23 of 23 rays); the index and footer are missing"},
      {index_offset + 8, "inside the index"},
      {index_offset + 60, "inside the index"},
      {good.size() - 4, "inside the footer"},
  };
  for (const auto& [at, says] : expect) {
    const std::string e = refuse(good.substr(0, at));
    EXPECT_THAT(e, HasSubstr(fmt::format("truncated at byte {}", at))) << "cut at " << at;
    EXPECT_THAT(e, HasSubstr(says)) << "cut at " << at;
  }
}

TEST_F(BadTraces, ChunkChecksum) {
  TraceReader r(path);
  const TraceChunkInfo c = r.chunk_info(2);
  std::string b = good;
  b[c.file_offset + 44 + c.compressed_bytes / 2] ^= 0x10;
  write_bytes(path, b);
  TraceReader bad(path);  // the index is fine: opening works, chunk 2 is refused
  TraceChunk chunk;
  EXPECT_NO_THROW(bad.read_chunk(1, chunk));
  const std::string e = error_of([&] { bad.read_chunk(2, chunk); });
  EXPECT_THAT(e, HasSubstr(fmt::format("chunk 2 at byte {}", c.file_offset)));
  EXPECT_THAT(e, HasSubstr("checksum mismatch"));
}

TEST_F(BadTraces, HeaderAndIndexChecksums) {
  std::string b = good;
  b[30] ^= 0x01;  // inside the header JSON
  EXPECT_THAT(refuse(b), HasSubstr("header checksum mismatch"));
  uint64_t index_offset;
  std::memcpy(&index_offset, good.data() + good.size() - 16, 8);
  b = good;
  b[index_offset + 12 + 44 + 20] ^= 0x01;  // event count of chunk 1 in the index
  EXPECT_THAT(refuse(b), HasSubstr(fmt::format("byte {}: index checksum mismatch", index_offset)));
}

TEST_F(BadTraces, EveryFlippedByteIsRefused) {
  // Every byte of the file is covered by a checksum or checked against the
  // index, the header or the file size: no single flip goes unnoticed, and
  // none crashes or allocates wildly.
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::string b = good;
    b[i] ^= 0x5a;
    write_bytes(path, b);
    try {
      read_all(path);
      ADD_FAILURE() << "flip at byte " << i << " of " << good.size() << " not detected";
    } catch (const UserError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path));
    }
  }
}

TEST_F(BadTraces, EveryCutIsRefused) {
  for (std::size_t n = 0; n < good.size(); ++n) {
    write_bytes(path, good.substr(0, n));
    const std::string e = error_of([&] { read_all(path); });
    EXPECT_THAT(e, HasSubstr(fmt::format("truncated at byte {}", n))) << "cut at " << n;
  }
}

TEST_F(BadTraces, GarbageSizesAreRefusedBeforeAllocating) {
  std::string b = good;
  const uint32_t huge = 0xfffffff0u;
  std::memcpy(b.data() + 16, &huge, 4);  // header length
  EXPECT_THAT(refuse(b), HasSubstr("byte 16: header length"));
  // Random bytes after a good preamble and header.
  b = good.substr(0, header_end());
  uint64_t x = 88172645463325252ull;
  for (int i = 0; i < 5000; ++i) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    b += static_cast<char>(x);
  }
  const std::string e = refuse(b);
  EXPECT_THAT(e, HasSubstr(path));
}

// Files that are well formed but whose counts do not add up, made with the
// independent writer above.
TEST_F(BadTraces, CountsThatDoNotAddUp) {
  std::vector<RayRecord> recs = {ray_record(1, 11), ray_record(2, 22)};
  std::vector<Event> ev = ray_events(1, 1);
  const std::vector<Event> ev2 = ray_events(2, 2);
  ev.insert(ev.end(), ev2.begin(), ev2.end());
  const std::string hdr2 = sample_header(2).to_json().dump();
  // Good as a baseline.
  write_bytes(path, raw_file(hdr2, {raw_chunk(0, recs, ev)}));
  EXPECT_NO_THROW(read_all(path));
  // The header says 3 rays, the chunks hold 2.
  EXPECT_THAT(refuse(raw_file(sample_header(3).to_json().dump(), {raw_chunk(0, recs, ev)})),
              HasSubstr("the header says 3 rays, the chunks hold 2"));
  // A ray's event count off by one: the rays' counts do not add up.
  std::vector<RayRecord> off = recs;
  off[1].event_count = 21;
  EXPECT_THAT(refuse(raw_file(hdr2, {raw_chunk(0, off, ev)})), HasSubstr("event counts add up to 32"));
  // An event of kind 12 and one of kind 0.
  for (uint8_t kind : {uint8_t(12), uint8_t(0)}) {
    std::vector<Event> bad = ev;
    bad[13].kind = kind;
    EXPECT_THAT(refuse(raw_file(hdr2, {raw_chunk(0, recs, bad)})),
                HasSubstr(fmt::format("event 13 (ray 1) has kind {}, not one of 1..11", kind)));
  }
  // Chunk does not start where the previous one ended.
  RawChunk c0 = raw_chunk(0, {recs[0]}, ray_events(1, 1)), c1 = raw_chunk(5, {recs[1]}, ev2);
  EXPECT_THAT(refuse(raw_file(hdr2, {c0, c1})), HasSubstr("chunk 1 starts at ray 5"));
  // Raw size that is not rays * 80 + events * 16.
  RawChunk c = raw_chunk(0, recs, ev);
  c.raw += 1;
  EXPECT_THAT(refuse(raw_file(hdr2, {c})), HasSubstr("do not make"));
  // Compressed bytes with a good checksum that are no zstd frame.
  c = raw_chunk(0, recs, ev);
  c.compressed.assign(c.compressed.size(), 'z');
  EXPECT_THAT(refuse(raw_file(hdr2, {c})), HasSubstr("decompression failed"));
  // A frame of the wrong content size.
  c = raw_chunk(0, recs, ev);
  const RawChunk shorter = raw_chunk(0, {recs[0]}, ray_events(1, 1));
  c.compressed = shorter.compressed;
  EXPECT_THAT(refuse(raw_file(hdr2, {c})), HasSubstr("decompression failed"));
  // A header that is not JSON, one that lacks a field, one of another version.
  EXPECT_THAT(refuse(raw_file("{not json", {})), HasSubstr("byte 20: the header is not valid JSON"));
  json j = sample_header(0).to_json();
  j.erase("method");
  EXPECT_THAT(refuse(raw_file(j.dump(), {})), HasSubstr("lacks field method"));
  j = sample_header(0).to_json();
  j["version"] = 3;
  EXPECT_THAT(refuse(raw_file(j.dump(), {})), HasSubstr("the header says version 3"));
}

// ---------------------------------------------------------------- the writer

TEST_F(Traces, WriterWithoutFinishLeavesNothing) {
  {
    TraceWriter w(file("gone.trace"), sample_header(3), 1);
    const std::vector<Event> ev = ray_events(1, 3);
    w.add_ray(ray_record(1, static_cast<uint32_t>(ev.size())), ev);
    w.add_ray(ray_record(2, static_cast<uint32_t>(ev.size())), ev);
    EXPECT_GT(w.bytes_written(), 0u);
    EXPECT_EQ(listing().size(), 1u);  // the temporary file
    EXPECT_THAT(listing()[0], HasSubstr(".gone.trace.tmp"));
  }
  EXPECT_TRUE(listing().empty());
}

TEST_F(Traces, WriterRefusesAFolderThatDoesNotExist) {
  const std::string e = error_of([&] { TraceWriter w(file("no/such/folder/x.trace"), sample_header(0)); });
  EXPECT_THAT(e, HasSubstr("does not exist"));
  EXPECT_THAT(e, HasSubstr("x.trace"));
  EXPECT_TRUE(listing().empty());
}

TEST_F(Traces, FinishReplacesAnOldFileAtomically) {
  write_bytes(file("x.trace"), "old");
  write_sample(file("x.trace"), 3, 2);
  EXPECT_NO_THROW(read_all(file("x.trace")));
  EXPECT_EQ(listing(), std::vector<std::string>{"x.trace"});
}

// -------------------------------------------------------------- host capture

/// A small scene made here: a floor and a cloud of seeded triangles above it,
/// so that primary, shadow and diffuse rays all hit something.
Scene small_scene() {
  Scene s;
  s.name = "test-cloud";
  s.source = "procedural";
  auto tri = [&](Vec3 a, Vec3 b, Vec3 c) {
    s.positions.push_back(a);
    s.positions.push_back(b);
    s.positions.push_back(c);
  };
  tri({-2, 0, -2}, {2, 0, -2}, {2, 0, 2});
  tri({-2, 0, -2}, {2, 0, 2}, {-2, 0, 2});
  uint64_t x = 0x9e3779b97f4a7c15ull;
  auto rnd = [&]() {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    return float(x >> 40) / float(1 << 24);
  };
  for (int i = 0; i < 600; ++i) {
    const Vec3 c{rnd() * 3 - 1.5f, 0.2f + rnd() * 1.5f, rnd() * 3 - 1.5f};
    tri(c, c + Vec3{0.15f * rnd(), 0.1f, 0.02f}, c + Vec3{0.0f, 0.1f * rnd(), 0.15f});
  }
  finalize_scene(s);
  return s;
}

struct SmallWorld {
  Scene scene = small_scene();
  Bvh bvh = build_bvh(scene, BuildOptions{});
  PerfectHash hash = build_bvh_hash(bvh, HashOptions{});
  SceneView view() const {
    const HashView h = hash.view();
    return scene_view(bvh, &h);
  }
};

const SmallWorld& world() {
  static const SmallWorld w;
  return w;
}

TEST_F(Traces, HostCaptureIsDeterministicAndRecordsWhatTheCoreDoes) {
  const SmallWorld& w = world();
  const SceneView view = w.view();
  RayOptions ro;
  ro.width = 48;
  ro.height = 32;
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = make_rays(type, w.scene, w.bvh, view, ro);
    ASSERT_GT(batch.rays.size(), 200u);
    const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed | kBlockResume};
    const TraceHeader h = make_trace_header("test-cloud", w.bvh, &w.hash, cfg, batch);
    CaptureOptions opt;
    opt.config = cfg;
    opt.chunk_rays = 100;
    std::vector<std::string> files;
    for (unsigned threads : {1u, 2u, 2u, 3u}) {
      opt.threads = threads;
      const std::string p = file(fmt::format("{}_{}_{}.trace", ray_type_name(type), threads, files.size()));
      const CaptureResult r = capture_host(view, batch, h, p, opt);
      EXPECT_EQ(r.rays, batch.rays.size());
      EXPECT_EQ(r.file_bytes, fs::file_size(p));
      files.push_back(read_bytes(p));
    }
    for (std::size_t i = 1; i < files.size(); ++i) EXPECT_EQ(files[i], files[0]) << ray_type_name(type) << " run " << i;

    // The trace holds what trace_one does, ray by ray.
    TraceReader rd(file(fmt::format("{}_1_0.trace", ray_type_name(type))));
    EXPECT_NO_THROW(check_fingerprint(rd.header(), fingerprint(w.bvh), hash_fingerprint(w.hash), "t"));
    EXPECT_EQ(rd.header().ray_type, ray_type_name(type));
    EXPECT_EQ(rd.header().blocks, cfg.blocks);
    TraceChunk c;
    std::vector<Event> buf(1 << 16);
    std::vector<RayRecord> records_only;
    for (std::size_t k = 0; k < rd.chunk_count(); ++k) {
      rd.read_chunk(k, c);
      rd.read_chunk_rays(k, records_only);
      ASSERT_EQ(records_only.size(), c.rays.size());
      EXPECT_EQ(std::memcmp(records_only.data(), c.rays.data(), c.rays.size() * sizeof(RayRecord)), 0) << "chunk " << k;
      for (std::size_t i = 0; i < c.rays.size(); ++i) {
        const std::size_t ray = c.first_ray + i;
        RecordingHooks hooks;
        hooks.out = buf.data();
        hooks.capacity = static_cast<uint32_t>(buf.size());
        const Hit hit = trace_one(view, batch, ray, cfg, hooks);
        ASSERT_FALSE(hooks.overflow());
        const RayRecord& rec = c.rays[i];
        EXPECT_EQ(std::memcmp(&rec.ray, &batch.rays[ray], sizeof(Ray)), 0);
        EXPECT_EQ(rec.prim, hit.prim);
        EXPECT_EQ(rec.t, hit.t);
        EXPECT_EQ(rec.pixel, batch.pixel[ray]);
        EXPECT_EQ(rec.sm, 0u);
        EXPECT_EQ(rec.clock_start, 0u);
        ASSERT_EQ(rec.event_count, hooks.count);
        EXPECT_EQ(std::memcmp(c.events_of(i).data(), buf.data(), hooks.count * sizeof(Event)), 0) << "ray " << ray;
      }
    }
  }
}

// The records of a chunk whose compressed records span several reads (the
// reader takes 64 KiB first, then more as the decompressor needs it) equal
// the whole chunk's; a chunk cut short inside its records is refused.
TEST_F(Traces, ChunkRecordsAloneEqualTheWholeChunksAcrossReads) {
  const SmallWorld& w = world();
  const SceneView view = w.view();
  RayOptions ro;
  ro.width = 160;
  ro.height = 120;
  const RayBatch batch = make_rays(RayType::Primary, w.scene, w.bvh, view, ro);
  ASSERT_GT(batch.rays.size(), 8000u);
  const MethodConfig cfg{Method::Stack, 0};
  const TraceHeader h = make_trace_header("test-cloud", w.bvh, &w.hash, cfg, batch);
  CaptureOptions opt;
  opt.config = cfg;
  opt.chunk_rays = 8000;  // 640 kB of records in the first chunk
  const std::string p = file("records.trace");
  capture_host(view, batch, h, p, opt);
  TraceReader rd(p);
  ASSERT_GE(rd.chunk_count(), 2u);
  EXPECT_GT(rd.chunk_info(0).compressed_bytes, 128u << 10) << "the records must take more than one read";
  TraceChunk c;
  std::vector<RayRecord> recs;
  for (std::size_t k = 0; k < rd.chunk_count(); ++k) {
    rd.read_chunk(k, c);
    rd.read_chunk_rays(k, recs);
    ASSERT_EQ(recs.size(), c.rays.size());
    EXPECT_EQ(std::memcmp(recs.data(), c.rays.data(), recs.size() * sizeof(RayRecord)), 0) << "chunk " << k;
  }
  // The first chunk's compressed bytes zeroed from 4 kB on: the records
  // cannot decode, and the reader says so.
  std::string bytes = read_bytes(p);
  const uint64_t at = rd.chunk_info(0).file_offset + 4096;
  for (uint64_t i = at; i < at + 4096; ++i) bytes[i] = 0;
  const std::string bad = file("records_bad.trace");
  { std::ofstream(bad, std::ios::binary) << bytes; }
  TraceReader rb(bad);
  try {
    rb.read_chunk_rays(0, recs);
    ADD_FAILURE() << "a corrupt frame read as records";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("chunk 0"), std::string::npos) << e.what();
  }
}

TEST_F(Traces, HostCaptureGrowsItsBufferAndRefusesRaysOverTheLimit) {
  const SmallWorld& w = world();
  const SceneView view = w.view();
  RayOptions ro;
  ro.width = 16;
  ro.height = 16;
  const RayBatch batch = make_rays(RayType::Primary, w.scene, w.bvh, view, ro);
  const MethodConfig cfg{Method::Restart, 0};
  const TraceHeader h = make_trace_header("test-cloud", w.bvh, &w.hash, cfg, batch);
  CaptureOptions opt;
  opt.config = cfg;
  opt.threads = 2;
  const CaptureResult r = capture_host(view, batch, h, file("ok.trace"), opt);
  EXPECT_GT(r.max_events_per_ray, 8u);
  // A buffer of 2 events overflows on nearly every ray: retried with a bigger
  // one, the trace comes out the same.
  opt.initial_events_per_ray = 2;
  capture_host(view, batch, h, file("grown.trace"), opt);
  EXPECT_EQ(read_bytes(file("grown.trace")), read_bytes(file("ok.trace")));
  fs::remove(file("grown.trace"));
  opt.max_events_per_ray = 8;
  const std::string e = error_of([&] { capture_host(view, batch, h, file("fail.trace"), opt); });
  EXPECT_THAT(e, HasSubstr("more than --max-events-per-ray 8"));
  EXPECT_EQ(listing(), std::vector<std::string>{"ok.trace"});
}

// The capture that makes its rays block by block writes the file the capture
// of the batch made whole writes, byte for byte, for any block size and
// number of threads; secondary rays where some primaries miss, so that every
// later ray's place depends on the misses before it.
TEST_F(Traces, StreamedCaptureEqualsTheCaptureOfTheBatchMadeWhole) {
  const SmallWorld& w = world();
  const SceneView view = w.view();
  RayOptions ro;
  ro.width = 40;
  ro.height = 30;
  ro.spp = 2;
  ro.seed = 3;
  ro.light_radius = 0.3f;
  const MethodConfig cfg{Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed | kBlockResume};
  for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    SCOPED_TRACE(ray_type_name(type));
    const RayBatch batch = make_rays(type, w.scene, w.bvh, view, ro);
    if (type != RayType::Primary) {
      ASSERT_GT(batch.not_generated, 0u) << "no primary ray misses the cloud";
    }
    const TraceHeader whole_header = make_trace_header("test-cloud", w.bvh, &w.hash, cfg, batch);
    CaptureOptions opt;
    opt.config = cfg;
    opt.chunk_rays = 100;
    opt.threads = 2;
    const std::string whole_path = file(fmt::format("whole_{}.trace", ray_type_name(type)));
    const CaptureResult whole = capture_host(view, batch, whole_header, whole_path, opt);
    const std::string whole_bytes = read_bytes(whole_path);

    const RayGenerator gen(type, w.scene, w.bvh, view, ro);
    const TraceHeader h = make_trace_header("test-cloud", w.bvh, &w.hash, cfg, gen, gen.count(2));
    EXPECT_EQ(h.to_json(), whole_header.to_json());
    for (uint32_t block : {1u, 7u, 300u, 1024u, 100000u})
      for (unsigned threads : {1u, 2u, 3u}) {
        SCOPED_TRACE(fmt::format("block {} threads {}", block, threads));
        opt.block_rays = block;
        opt.threads = threads;
        const std::string p = file("streamed.trace");
        const CaptureResult r = capture_host(view, gen, h, p, opt);
        EXPECT_EQ(r.rays, whole.rays);
        EXPECT_EQ(r.events, whole.events);
        EXPECT_EQ(r.max_events_per_ray, whole.max_events_per_ray);
        EXPECT_TRUE(read_bytes(p) == whole_bytes) << "the streamed trace differs from the whole batch's";
        fs::remove(p);
      }
    // A ray over the event limit is named by its place in the batch, as the
    // capture of the whole batch names it, and nothing is left behind.
    opt.max_events_per_ray = 12;
    opt.block_rays = 7;
    const std::string e_whole = error_of([&] { capture_host(view, batch, whole_header, file("fail.trace"), opt); });
    const std::string e_streamed = error_of([&] { capture_host(view, gen, h, file("fail.trace"), opt); });
    EXPECT_THAT(e_whole, HasSubstr("more than --max-events-per-ray 12"));
    EXPECT_EQ(e_streamed, e_whole);
    EXPECT_FALSE(fs::exists(file("fail.trace")));
    fs::remove(whole_path);
  }
}

// ------------------------------------------------------------------ the CLI

struct CliRun {
  int code = -1;
  std::string out;  // stdout and stderr together
};
CliRun run_cli(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string(TRAILSIM_BINARY) + " " + args + " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

/// The small scene as an OBJ file for the CLI.
std::string write_obj(const fs::path& dir) {
  const Scene s = small_scene();
  std::string obj;
  for (const Vec3& v : s.positions) obj += fmt::format("v {} {} {}\n", v.x, v.y, v.z);
  for (std::size_t t = 0; t < s.triangle_count(); ++t) obj += fmt::format("f {} {} {}\n", 3 * t + 1, 3 * t + 2, 3 * t + 3);
  const std::string p = (dir / "cloud.obj").string();
  write_bytes(p, obj);
  return p;
}

TEST_F(Traces, CliCaptureAndTraceInfo) {
  const std::string obj = write_obj(dir);
  const std::string base = fmt::format("capture {} --rays diffuse --width 40 --height 30 --chunk-rays 128", obj);
  const CliRun a = run_cli(base + " --threads 1 -o " + file("a.trace"));
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_THAT(a.out, HasSubstr("bytes/ray"));
  const CliRun b = run_cli(base + " --threads 2 -o " + file("b.trace"));
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_EQ(read_bytes(file("a.trace")), read_bytes(file("b.trace")));

  const CliRun info = run_cli("trace-info --json --verify " + file("a.trace"));
  ASSERT_EQ(info.code, 0) << info.out;
  const json j = json::parse(info.out);
  for (const char* k : {"header", "rays", "events", "chunks", "file_bytes", "raw_bytes", "bytes_per_ray", "events_per_ray",
                        "compression_ratio"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["header"]["ray_type"], "diffuse");
  EXPECT_EQ(j["header"]["method"], "hash");
  EXPECT_EQ(j["header"]["blocks"], kBlockUncle | kBlockGrandUncle | kBlockPostponed);
  EXPECT_EQ(j["file_bytes"], fs::file_size(file("a.trace")));
  EXPECT_EQ(j["rays"], j["header"]["ray_count"]);
  const CliRun text = run_cli("trace-info " + file("a.trace"));
  ASSERT_EQ(text.code, 0) << text.out;
  EXPECT_THAT(text.out, HasSubstr("compression"));

  // --verify fails on a corrupt chunk, naming it.
  std::string bytes = read_bytes(file("a.trace"));
  TraceReader r(file("a.trace"));
  const TraceChunkInfo c = r.chunk_info(1);
  bytes[c.file_offset + 44 + 3] ^= 0x40;
  write_bytes(file("c.trace"), bytes);
  const CliRun bad = run_cli("trace-info --verify " + file("c.trace"));
  EXPECT_NE(bad.code, 0);
  EXPECT_THAT(bad.out, HasSubstr(fmt::format("chunk 1 at byte {}", c.file_offset)));
  EXPECT_EQ(run_cli("trace-info " + file("c.trace")).code, 0);  // without --verify only the index is read
}

TEST_F(Traces, CliFailedCapturesLeaveNoFile) {
  const std::string obj = write_obj(dir);
  const std::string base = fmt::format("capture {} --width 16 --height 16", obj);
  CliRun r = run_cli(base + " -o " + file("no/such/dir/x.trace"));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("does not exist"));
  r = run_cli(base + " --max-events-per-ray 4 -o " + file("x.trace"));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--max-events-per-ray"));
  r = run_cli(base + " --device cuda -o " + file("x.trace"));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--device cpu"));
  r = run_cli(base + " --method nonsense -o " + file("x.trace"));
  EXPECT_NE(r.code, 0);
  // The procedural scene "deep" is deeper than the unit's 64-bit trail and key.
  for (const char* method : {"hash", "restart", "stack"}) {
    r = run_cli(fmt::format("capture deep --width 8 --height 8 --method {} -o {}", method, file("x.trace")));
    EXPECT_NE(r.code, 0) << method;
    EXPECT_THAT(r.out, HasSubstr(fmt::format("error: method {}", method))) << r.out;
    EXPECT_THAT(r.out, HasSubstr("cannot run on this tree: tree depth")) << r.out;
  }
  EXPECT_EQ(listing(), std::vector<std::string>{"cloud.obj"});  // no trace, no temporary
  r = run_cli("trace-info " + file("missing.trace"));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("missing.trace"));
}

}  // namespace
}  // namespace ts
