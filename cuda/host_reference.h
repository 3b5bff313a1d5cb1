#pragma once
// The golden host capture in memory: every ray of a batch through trace_one
// (golden/golden.h) with RecordingHooks, the way traces/capture.cpp records a
// trace, without a file. The GPU bench and the tests compare GPU and
// host-run kernel bodies against it.
#include <algorithm>
#include <cstdint>
#include <span>
#include <thread>
#include <vector>

#include "golden/golden.h"
#include "rays/rays.h"
#include "traces/event.h"
#include "traces/trace.h"

namespace ts::cuda {

struct HostCapture {
  std::vector<RayRecord> records;
  std::vector<Event> events;
  std::vector<uint64_t> offsets;  ///< rays + 1
  std::span<const Event> events_of(std::size_t i) const {
    return {events.data() + offsets[i], events.data() + offsets[i + 1]};
  }
};

/// Records ray i of `batch` as the host capture does (RayRecord with sm and
/// clocks 0); appends its events to `out`.
inline RayRecord host_record_ray(const SceneView& view, const RayBatch& batch, std::size_t i, const MethodConfig& cfg,
                                 std::vector<Event>& scratch, std::vector<Event>& out) {
  RecordingHooks h;
  Hit hit;
  for (;;) {
    h.out = scratch.data();
    h.capacity = static_cast<uint32_t>(scratch.size());
    h.count = 0;
    hit = trace_one(view, batch, i, cfg, h);
    if (!h.overflow()) break;
    scratch.resize(std::max<std::size_t>(h.count, scratch.size() * 2));
  }
  RayRecord r{};
  r.ray = batch.rays[i];
  r.t = hit.t;
  r.u = hit.u;
  r.v = hit.v;
  r.prim = hit.prim;
  r.status = hit.status;
  r.pixel = i < batch.pixel.size() ? batch.pixel[i] : 0;
  r.event_count = h.count;
  out.insert(out.end(), scratch.begin(), scratch.begin() + h.count);
  return r;
}

/// The whole batch, on `threads` host threads (0: all cores); the result does
/// not depend on the number.
inline HostCapture host_capture(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                                unsigned threads = 0) {
  const std::size_t n = batch.rays.size();
  const unsigned t = std::max(1u, threads ? threads : std::thread::hardware_concurrency());
  const std::size_t parts = std::min<std::size_t>(t, std::max<std::size_t>(1, n));
  std::vector<std::vector<RayRecord>> recs(parts);
  std::vector<std::vector<Event>> evs(parts);
  std::vector<std::thread> pool;
  for (std::size_t p = 0; p < parts; ++p) {
    pool.emplace_back([&, p]() {
      std::vector<Event> scratch(4096);
      const std::size_t b = n * p / parts, e = n * (p + 1) / parts;
      for (std::size_t i = b; i < e; ++i) recs[p].push_back(host_record_ray(view, batch, i, cfg, scratch, evs[p]));
    });
  }
  for (auto& th : pool) th.join();
  HostCapture c;
  c.offsets.reserve(n + 1);
  c.offsets.push_back(0);
  for (std::size_t p = 0; p < parts; ++p) {
    for (const RayRecord& r : recs[p]) {
      c.records.push_back(r);
      c.offsets.push_back(c.offsets.back() + r.event_count);
    }
    c.events.insert(c.events.end(), evs[p].begin(), evs[p].end());
  }
  return c;
}

}  // namespace ts::cuda
