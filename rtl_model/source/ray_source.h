#pragma once
// Where the unit model's rays come from: a trace file (trace_source.h) or
// vectors in memory (tests, benchmarks). The model pulls one ray at a time.
#include <cstdint>
#include <span>
#include <vector>

#include "traces/event.h"
#include "traces/trace.h"

namespace ts::rtl {

class RaySource {
 public:
  virtual ~RaySource() = default;
  /// The next ray: its record and its events (rec.event_count of them,
  /// written into `events`, whose capacity is reused). False at the end.
  virtual bool next(RayRecord& rec, std::vector<Event>& events) = 0;
  /// How many rays next() will give, when known (progress lines); 0 when not.
  virtual uint64_t size_hint() const { return 0; }
  /// Triangle index -> source primitive, when the source knows the scene, so
  /// the check compares the hit primitive too; empty: hit or miss only.
  virtual std::span<const uint32_t> tri_prims() const { return {}; }
};

/// Rays held in memory: records and their events back to back.
class MemoryRaySource final : public RaySource {
 public:
  MemoryRaySource() = default;
  /// Appends a ray (rec.event_count is set from events.size()).
  void add(RayRecord rec, std::span<const Event> events);
  /// Gives the triangle -> primitive map for the result check.
  void set_tri_prims(std::vector<uint32_t> m) { tri_prims_ = std::move(m); }
  /// Starts again from the first ray.
  void rewind() { next_ = 0; }

  bool next(RayRecord& rec, std::vector<Event>& events) override;
  uint64_t size_hint() const override { return recs_.size(); }
  std::span<const uint32_t> tri_prims() const override { return tri_prims_; }

  std::size_t size() const { return recs_.size(); }
  RayRecord& record(std::size_t i) { return recs_[i]; }
  /// The events of ray i, to tamper with in tests.
  std::span<Event> events_of(std::size_t i) {
    return {events_.data() + offsets_[i], events_.data() + offsets_[i + 1]};
  }
  uint64_t event_count() const { return events_.size(); }

 private:
  std::vector<RayRecord> recs_;
  std::vector<Event> events_;
  std::vector<uint64_t> offsets_{0};
  std::vector<uint32_t> tri_prims_;
  std::size_t next_ = 0;
};

}  // namespace ts::rtl
