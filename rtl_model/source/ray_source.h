#pragma once
// Where the unit model's rays come from: a trace file (trace_source.h) or
// vectors in memory (tests, benchmarks). The model pulls one ray at a time.
#include <cstdint>
#include <memory>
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
  /// The next ray without copying its events where the source can: `events`
  /// then points into the source's own storage and stays valid while `keep`
  /// is held (an empty `keep`: while the source lives). Otherwise the events
  /// are copied into `buf` (as next() does) and `events` points there. The
  /// unit's dispatcher reads rays this way: a copy of every ray's events
  /// was a few percent of the cycle model's host time.
  virtual bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                         std::vector<Event>& buf) {
    keep.reset();
    if (!next(rec, buf)) return false;
    events = buf;
    return true;
  }
  /// How many rays next() will give, when known (progress lines); 0 when not.
  virtual uint64_t size_hint() const { return 0; }
  /// Triangle index -> source primitive, when the source knows the scene, so
  /// the check compares the hit primitive too; empty: hit or miss only.
  virtual std::span<const uint32_t> tri_prims() const { return {}; }
};

/// RaySource::next() for a source whose next_view() does not copy: the view,
/// copied into `events`.
bool next_copied(RaySource& source, RayRecord& rec, std::vector<Event>& events);

/// Rays held in memory: records and their events back to back.
class MemoryRaySource final : public RaySource {
 public:
  MemoryRaySource() = default;
  /// Appends a ray (rec.event_count is set from events.size()); the views
  /// next_view() gave before are no longer valid.
  void add(RayRecord rec, std::span<const Event> events);
  /// Gives the triangle -> primitive map for the result check.
  void set_tri_prims(std::vector<uint32_t> m) { tri_prims_ = std::move(m); }
  /// Starts again from the first ray.
  void rewind() { next_ = 0; }

  bool next(RayRecord& rec, std::vector<Event>& events) override;
  /// No copy: the events stay where add() put them.
  bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                 std::vector<Event>& buf) override;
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
