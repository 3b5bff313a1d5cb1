#include "rtl_model/dispatcher/impl/dispatcher.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/error.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"

namespace ts::rtl {

Dispatcher::Dispatcher(UnitContext& ctx, FunctionalCheck& check, RaySource& source, Queue<SlotId>* returns,
                       Queue<SlotId>* fetch_in, Queue<SlotId>* backtrack_in)
    : ctx_(ctx), check_(check), source_(source), returns_(*returns) {
  out_[kFetch] = fetch_in;
  out_[kBacktrack] = backtrack_in;
  const Config& c = *ctx.cfg;
  width_ = static_cast<uint32_t>(c[P::dispatcher_width]);
  rays_per_cycle_ = static_cast<uint32_t>(c[P::dispatcher_rays_per_cycle]);
  const uint32_t slots = static_cast<uint32_t>(ctx.slots.size());
  free_.reserve(slots);
  for (uint32_t i = 0; i < slots; ++i) free_.push(static_cast<SlotId>(i));
  for (auto& w : wait_) w.reserve(slots);
  stage_next();
}

void Dispatcher::stage_next() {
  staged_ = source_.next_view(staged_rec_, staged_view_, staged_keep_, staged_events_);
  if (staged_ && staged_rec_.event_count != staged_view_.size())
    throw UserError(fmt::format("ray {}: its record says {} events, the source gave {}", next_ray_,
                                staged_rec_.event_count, staged_view_.size()));
  // The ray's first events are read when it is loaded, some cycles from now:
  // a view's are brought into the cache meanwhile (they are read cold; a
  // copy, in staged_events_, is in the cache already).
  if (staged_ && !staged_view_.empty() && staged_view_.data() != staged_events_.data()) {
    const char* p = reinterpret_cast<const char*>(staged_view_.data());
    const std::size_t bytes = staged_view_.size_bytes();
    for (std::size_t off = 0; off < bytes && off < 2048; off += 64) __builtin_prefetch(p + off);
  }
}

// try_send, route, stall_from and next_event_cycle run for every result the
// dispatcher takes back: inlined there.
[[gnu::always_inline]] inline bool Dispatcher::try_send(SlotId id, Target t, uint64_t now) {
  Slot& s = ctx_.slots[id];
  if (s.spill_write) {
    // The pushed entry lies past the on-chip stack: write it out first.
    if (now < retry_at_) {
      if (blocked_ == Stall::None) blocked_ = spill_refused_;
      return false;
    }
    MemRequest r;
    r.addr = ctx_.amap->stack_entry(id, s.stack_index);
    r.bytes = ctx_.amap->stack_entry_bytes;
    r.table = Table::Stack;
    r.write = true;
    r.slot = id;
    const MemReply rep = ctx_.mem->access(r, now);
    if (!rep.taken()) {
      spill_refused_ = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
      if (blocked_ == Stall::None) blocked_ = spill_refused_;
      retry_at_ = ctx_.mem->retry_cycle(rep.refused, now);
      return false;
    }
    s.spill_write = false;
    ++spill_writes_;
    ++ctx_.progress;
  }
  if (!out_[t]->can_push(now)) {
    if (blocked_ == Stall::None) blocked_ = Stall::OutputFull;
    return false;
  }
  out_[t]->push(id, now);
  ctx_.enter(id, t == kFetch ? Where::NodeFetch : Where::Backtrack, now);
  ++ctx_.progress;
  return true;
}

[[gnu::always_inline]] inline void Dispatcher::route(SlotId id, OpKind k, uint64_t now) {
  if (k == OpKind::Done) {
    retire(id, now);
    return;
  }
  const Target t = k == OpKind::Backtrack ? kBacktrack : kFetch;
  if (wait_[t].empty() && try_send(id, t, now)) return;
  wait_[t].push(id);
  ctx_.enter(id, Where::Dispatcher, now);
}

void Dispatcher::retire(SlotId id, uint64_t now) {
  Slot& s = ctx_.slots[id];
  const uint64_t lat = now - s.dispatch_cycle;
  latency_sum_ += lat;
  latency_max_ = std::max(latency_max_, lat);
  latency_min_ = std::min(latency_min_, lat);
  if (ctx_.timings) {
    if (ctx_.timings->size() <= s.ray) ctx_.timings->resize(s.ray + 1);
    (*ctx_.timings)[s.ray] = {s.dispatch_cycle, now};
  }
  ctx_.enter(id, Where::Free, now);
  ctx_.keep[id].reset();
  free_.push(id);
  --in_flight_;
  ++retired_;
  last_retire_ = now;
  ++ctx_.progress;
}

void Dispatcher::admit(uint64_t now) {
  const SlotId id = free_.pop();
  Slot& s = ctx_.slots[id];
  s.ray = next_ray_++;
  s.rec_prim = staged_rec_.prim;
  s.rec_status = staged_rec_.status;
  // A copy moves into the slot's buffer (a swap: the view stays valid); a
  // view into the source stays where it is, kept alive by the slot.
  if (staged_view_.data() == staged_events_.data()) ctx_.events[id].swap(staged_events_);
  ctx_.keep[id] = std::move(staged_keep_);
  s.events = staged_view_.data();
  s.ev_count = static_cast<uint32_t>(staged_view_.size());
  s.dispatch_cycle = now;
  s.where = Where::Dispatcher;
  s.since = now;
  ++in_flight_;
  max_in_flight_ = std::max(max_in_flight_, in_flight_);
  ++ctx_.progress;
  stage_next();
  route(id, check_.begin(id, s, s.events), now);
}

[[gnu::always_inline]] inline Stall Dispatcher::stall_from(uint64_t t) const {
  if (staged_ && free_.empty()) return Stall::SlotsFull;
  for (int k = 0; k < kTargets; ++k) {
    if (wait_[k].empty()) continue;
    if (ctx_.slots[wait_[k].front()].spill_write) {
      if (t < retry_at_) return spill_refused_;
    } else if (!out_[k]->can_push(t)) {
      return Stall::OutputFull;
    }
  }
  return Stall::None;
}

[[gnu::always_inline]] inline uint64_t Dispatcher::next_event_cycle() const {
  uint64_t n = kNever;
  if (!returns_.empty()) n = std::max(now_ + 1, returns_.head_visible());
  for (int t = 0; t < kTargets; ++t) {
    if (wait_[t].empty()) continue;
    const Slot& s = ctx_.slots[wait_[t].front()];
    if (s.spill_write)
      n = std::min(n, std::max(now_ + 1, retry_at_));
    else if (out_[t]->can_push(now_ + 1))
      n = std::min(n, now_ + 1);
  }
  if (staged_ && !free_.empty()) n = std::min(n, now_ + 1);
  return n;
}

void Dispatcher::operate(uint64_t cycle) { step(cycle); }

uint64_t Dispatcher::step(uint64_t cycle) {
  now_ = cycle;
  blocked_ = Stall::None;
  flight_integral_ += in_flight_ * (cycle - flight_since_);
  flight_since_ = cycle;

  for (int t = 0; t < kTargets; ++t) {
    while (!wait_[t].empty()) {
      if (!try_send(wait_[t].front(), static_cast<Target>(t), cycle)) break;
      wait_[t].pop();
    }
  }
  for (uint32_t k = 0; k < width_ && returns_.can_pop(cycle); ++k) {
    const SlotId id = returns_.pop(cycle);
    ++ctx_.progress;
    ++decisions_;
    Slot& s = ctx_.slots[id];
    route(id, check_.next(id, s, s.events), cycle);
  }
  slots_stall_ = false;
  for (uint32_t k = 0; k < rays_per_cycle_ && staged_; ++k) {
    if (free_.empty()) {
      slots_stall_ = true;
      break;
    }
    admit(cycle);
  }
  Stall st = Stall::None;
  if (slots_stall_)
    st = Stall::SlotsFull;
  else if (!wait_[kFetch].empty() || !wait_[kBacktrack].empty())
    st = blocked_ == Stall::None ? Stall::OutputFull : blocked_;
  // The state for the accounting: in this cycle what the step met (the
  // first refusal of a waiting ray), and from cycle + 1 on, when the next
  // event is later, what stall_from() reads (unlike the units that end with
  // Activity::close_step, whose state is read the same way in both).
  const uint64_t next = next_event_cycle();
  act_.set(cycle, in_flight_ > 0, st);
  if (next != cycle + 1) act_.set(cycle + 1, in_flight_ > 0, stall_from(cycle + 1));
  return next;
}

int Dispatcher::oldest_slot() const {
  int best = -1;
  for (std::size_t i = 0; i < ctx_.slots.size(); ++i) {
    const Slot& s = ctx_.slots[i];
    if (s.where == Where::Free) continue;
    if (best < 0 || s.since < ctx_.slots[best].since) best = static_cast<int>(i);
  }
  return best;
}

std::string Dispatcher::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  if (slots_stall_)
    add(fmt::format("ray {} waits to be loaded: all {} slots hold rays (unit.ray_slots)", next_ray_, ctx_.slots.size()));
  const char* names[kTargets] = {"node_fetch", "backtrack"};
  for (int t = 0; t < kTargets; ++t) {
    if (wait_[t].empty()) continue;
    const SlotId id = wait_[t].front();
    add(fmt::format("{} (and {} more) waits to enter {} since cycle {}: {}", ctx_.who(id), wait_[t].size() - 1,
                    names[t], ctx_.slots[id].since,
                    ctx_.slots[id].spill_write ? "its stack spill write is refused by the memory system"
                                               : "that unit's input queue is full"));
  }
  if (!returns_.empty()) add(fmt::format("{} results wait to be taken back", returns_.size()));
  return r;
}

void Dispatcher::finish(uint64_t end) {
  flight_integral_ += in_flight_ * (end - flight_since_);
  flight_since_ = end;
  act_.finish(end);
}

void Dispatcher::report(StatSet& st) const {
  report_activity(st, "dispatcher", act_, decisions_, "unit results turned into the next operation");
  st.add("units.dispatcher.rays_loaded", next_ray_, "rays", "rays loaded into slots");
  st.add("units.dispatcher.stack_spill_writes", spill_writes_, "writes", "stack entries written past the on-chip stack");
  st.add("rays_in_flight.max", max_in_flight_, "rays", "most slots in use at once");
  st.add_real("rays_in_flight.mean", ratio(double(flight_integral_), double(flight_since_)), "rays",
              "slots in use, averaged over the cycles");
  st.add_real("ray_latency.mean", ratio(double(latency_sum_), double(retired_)), "cycles",
              "cycles from loading a ray to retiring it");
  st.add("ray_latency.min", retired_ ? latency_min_ : 0, "cycles", "shortest ray");
  st.add("ray_latency.max", latency_max_, "cycles", "longest ray");
}

}  // namespace ts::rtl
