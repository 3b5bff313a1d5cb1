#include "rtl_model/source/ray_source.h"

namespace ts::rtl {

void MemoryRaySource::add(RayRecord rec, std::span<const Event> events) {
  rec.event_count = static_cast<uint32_t>(events.size());
  recs_.push_back(rec);
  events_.insert(events_.end(), events.begin(), events.end());
  offsets_.push_back(events_.size());
}

bool next_copied(RaySource& source, RayRecord& rec, std::vector<Event>& events) {
  std::span<const Event> view;
  std::shared_ptr<const void> keep;
  if (!source.next_view(rec, view, keep, events)) return false;
  if (view.data() != events.data()) events.assign(view.begin(), view.end());
  return true;
}

bool MemoryRaySource::next(RayRecord& rec, std::vector<Event>& events) { return next_copied(*this, rec, events); }

bool MemoryRaySource::next_view(RayRecord& rec, std::span<const Event>& events, std::shared_ptr<const void>& keep,
                                std::vector<Event>&) {
  if (next_ >= recs_.size()) return false;
  rec = recs_[next_];
  events = {events_.data() + offsets_[next_], events_.data() + offsets_[next_ + 1]};
  keep.reset();
  ++next_;
  return true;
}

}  // namespace ts::rtl
