#include "rtl_model/source/ray_source.h"

namespace ts::rtl {

void MemoryRaySource::add(RayRecord rec, std::span<const Event> events) {
  rec.event_count = static_cast<uint32_t>(events.size());
  recs_.push_back(rec);
  events_.insert(events_.end(), events.begin(), events.end());
  offsets_.push_back(events_.size());
}

bool MemoryRaySource::next(RayRecord& rec, std::vector<Event>& events) {
  if (next_ >= recs_.size()) return false;
  rec = recs_[next_];
  events.assign(events_.begin() + static_cast<std::ptrdiff_t>(offsets_[next_]),
                events_.begin() + static_cast<std::ptrdiff_t>(offsets_[next_ + 1]));
  ++next_;
  return true;
}

}  // namespace ts::rtl
