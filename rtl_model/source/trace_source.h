#pragma once
// Rays from a trace file, chunk by chunk (TraceReader), optionally only the
// first N.
#include <cstdint>
#include <string>

#include "rtl_model/source/ray_source.h"
#include "traces/trace.h"

namespace ts::rtl {

/// Copies each ray's events (the default RaySource::next_view): its one chunk
/// buffer is decoded into again for the next chunk, and the copy from a chunk
/// just decoded is cheap. Views into a pool of chunk buffers were measured no
/// faster on conference and hash or restart traces.
class TraceRaySource final : public RaySource {
 public:
  /// `limit` 0: every ray of the trace.
  TraceRaySource(const TraceReader& reader, uint64_t limit = 0);
  bool next(RayRecord& rec, std::vector<Event>& events) override;
  uint64_t size_hint() const override { return total_; }

 private:
  const TraceReader& reader_;
  TraceChunk chunk_;
  std::size_t next_chunk_ = 0, in_chunk_ = 0;
  uint64_t given_ = 0, total_ = 0;
  bool have_chunk_ = false;
};

}  // namespace ts::rtl
