#include "rtl_model/hash/impl/hash_lookup.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

HashLookup::HashLookup(UnitContext& ctx, Queue<SlotId>* returns) : ctx_(ctx), ret_(returns) {
  const Config& c = *ctx.cfg;
  in_.init(static_cast<uint32_t>(c[P::hash_queue_entries]));
  arith_.init(c[P::hash_latency], c[P::hash_issue_interval]);
  sram_ = c.choice(P::hash_placement) == "sram";
  sram_latency_ = c[P::hash_sram_latency];
  const uint32_t slots = static_cast<uint32_t>(ctx.slots.size());
  for (ReadStage* s : {&d_, &t_}) {
    s->wait.reserve(slots);
    s->flight.reserve(slots);
    // Reads come back after a cache hit, or the SRAM's latency.
    s->flight.set_lane(sram_ ? sram_latency_ : c[P::cache_hash_hit_latency]);
  }
  done_.reserve(slots);
}

void HashLookup::issue(ReadStage& st, Table table, uint64_t now) {
  if (st.wait.empty()) return;
  const SlotId id = st.wait.front();
  uint64_t ready;
  if (sram_) {
    // One read per cycle from each on-chip table: no memory traffic.
    ready = now + sram_latency_;
  } else {
    if (now < st.retry_at) return;
    const Slot& s = ctx_.slots[id];
    MemRequest r;
    r.table = table;
    r.slot = id;
    if (table == Table::HashD) {
      r.addr = ctx_.amap->hash_d(s.hash_d);
      r.bytes = ctx_.amap->d_entry_bytes;
    } else {
      r.addr = ctx_.amap->hash_t(s.hash_t);
      r.bytes = 4;
    }
    const MemReply rep = ctx_.mem->access(r, now);
    if (!rep.taken()) {
      st.refused = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
      st.retry_at = ctx_.mem->retry_cycle(rep.refused, now);
      return;
    }
    ready = rep.ready;
  }
  st.wait.pop();
  st.flight.push(ready, id, now);
  ++st.reads;
  ++ctx_.progress;
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool HashLookup::occupied(uint64_t t) const {
  return in_.can_pop(t) || !arith_.empty() || !d_.wait.empty() || !d_.flight.empty() || !t_.wait.empty() ||
         !t_.flight.empty() || !done_.empty();
}

[[gnu::always_inline]] inline Stall HashLookup::stall(uint64_t t) const {
  if (!sram_) {
    if (!t_.wait.empty() && t < t_.retry_at) return t_.refused;
    if (!d_.wait.empty() && t < d_.retry_at) return d_.refused;
  }
  if (!done_.empty() && !ret_->can_push(t)) return Stall::OutputFull;
  return Stall::None;
}

[[gnu::always_inline]] inline uint64_t HashLookup::next_event_cycle() const {
  uint64_t n = std::min(d_.flight.top_ready(), t_.flight.top_ready());
  if (!arith_.empty()) n = std::min(n, std::max(now_ + 1, arith_.head_done_cycle()));
  if (!d_.wait.empty()) n = std::min(n, std::max(now_ + 1, sram_ ? 0 : d_.retry_at));
  if (!t_.wait.empty()) n = std::min(n, std::max(now_ + 1, sram_ ? 0 : t_.retry_at));
  if (!done_.empty() && ret_->can_push(now_ + 1)) n = std::min(n, now_ + 1);
  if (!in_.empty() && !arith_.full()) n = std::min(n, std::max({now_ + 1, in_.head_visible(), arith_.next_issue()}));
  n = std::min(n, in_.arrival_after(now_));  // accounting: work arrives (Activity::close_step)
  return n;
}

void HashLookup::operate(uint64_t c) { step(c); }

uint64_t HashLookup::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  while (t_.flight.top_ready() <= c) done_.push(t_.flight.pop());
  while (d_.flight.top_ready() <= c) t_.wait.push(d_.flight.pop());
  while (arith_.head_done(c)) d_.wait.push(arith_.retire());
  issue(t_, Table::HashT, c);
  issue(d_, Table::HashD, c);
  moved += hand_over(done_, *ret_, ctx_, Where::Dispatcher, c);
  if (in_.can_pop(c) && arith_.can_issue(c)) {
    arith_.issue(in_.pop(c), c);
    ++moved;
  }
  return end_step(ctx_, act_, *this, c, moved);
}

std::string HashLookup::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  const char* where = sram_ ? "on-chip SRAM" : "memory";
  if (!d_.flight.empty()) {
    uint64_t ready;
    const SlotId id = d_.flight.top(&ready);
    add(fmt::format("{} D read(s) in flight from {}; one for {} is due at cycle {}", d_.flight.size(), where, ctx_.who(id), ready));
  }
  if (!t_.flight.empty()) {
    uint64_t ready;
    const SlotId id = t_.flight.top(&ready);
    add(fmt::format("{} T read(s) in flight from {}; one for {} is due at cycle {}", t_.flight.size(), where, ctx_.who(id), ready));
  }
  if (!d_.wait.empty()) add(fmt::format("{} waits to read D (the hash cache refuses)", ctx_.who(d_.wait.front())));
  if (!t_.wait.empty()) add(fmt::format("{} waits to read T (the hash cache refuses)", ctx_.who(t_.wait.front())));
  if (!arith_.empty()) add(fmt::format("{} is being hashed", ctx_.who(arith_.head())));
  if (!done_.empty()) add(fmt::format("{} waits for room in the dispatcher's return queue", ctx_.who(done_.front())));
  if (!in_.empty()) add(fmt::format("{} lookups wait to enter", in_.size()));
  return r;
}

void HashLookup::report(StatSet& st) const {
  report_activity(st, "hash_lookup", act_, arith_.issued(), "lookups started");
  st.add("units.hash_lookup.d_reads", d_.reads, "reads", sram_ ? "D reads from on-chip SRAM" : "D reads through the hash cache");
  st.add("units.hash_lookup.t_reads", t_.reads, "reads", sram_ ? "T reads from on-chip SRAM" : "T reads through the hash cache");
}

}  // namespace ts::rtl
