#include "rtl_model/source/trace_source.h"

#include <fmt/format.h>

#include "core/error.h"

namespace ts::rtl {

TraceRaySource::TraceRaySource(const TraceReader& reader, uint64_t limit) : reader_(reader) {
  uint64_t n = 0;
  for (std::size_t i = 0; i < reader.chunk_count(); ++i) n += reader.chunk_info(i).ray_count;
  total_ = limit ? std::min(limit, n) : n;
}

bool TraceRaySource::next(RayRecord& rec, std::vector<Event>& events) {
  if (given_ >= total_) return false;
  while (!have_chunk_ || in_chunk_ >= chunk_.rays.size()) {
    if (next_chunk_ >= reader_.chunk_count()) return false;
    reader_.read_chunk(next_chunk_++, chunk_);
    in_chunk_ = 0;
    have_chunk_ = true;
  }
  rec = chunk_.rays[in_chunk_];
  const auto ev = chunk_.events_of(in_chunk_);
  if (rec.event_count != ev.size())
    throw UserError(fmt::format("trace: ray {} says it has {} events but its chunk holds {}", given_, rec.event_count,
                                ev.size()));
  events.assign(ev.begin(), ev.end());
  ++in_chunk_;
  ++given_;
  return true;
}

}  // namespace ts::rtl
