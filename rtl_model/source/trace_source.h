#pragma once
// Rays from a trace file, chunk by chunk (TraceReader), optionally only the
// first N.
#include <cstdint>
#include <memory>
#include <string>

#include "rtl_model/source/ray_source.h"
#include "traces/trace.h"

namespace ts::rtl {

class TraceRaySource final : public RaySource {
 public:
  /// `limit` 0: every ray of the trace.
  TraceRaySource(const TraceReader& reader, uint64_t limit = 0);
  bool next(RayRecord& rec, std::vector<Event>& events) override;
  /// No copy: the events stay in their decoded chunk, which `keep` holds.
  bool next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                 std::vector<Event>& buf) override;
  uint64_t size_hint() const override { return total_; }

 private:
  const TraceReader& reader_;
  /// The chunk being read. A new one is decoded into a fresh buffer while a
  /// ray view still holds the last one, else into the same buffer.
  std::shared_ptr<TraceChunk> chunk_;
  std::size_t next_chunk_ = 0, in_chunk_ = 0;
  uint64_t given_ = 0, total_ = 0;
  bool have_chunk_ = false;
};

}  // namespace ts::rtl
