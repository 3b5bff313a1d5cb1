#include "rtl_model/backtrack/impl/backtrack_unit.h"

#include <fmt/format.h>

#include <algorithm>

#include "golden/stats.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

BacktrackUnit::BacktrackUnit(UnitContext& ctx, Queue<SlotId>* returns, Queue<SlotId>* hash_in)
    : ctx_(ctx), ret_(returns), hash_(hash_in) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::backtrack_queue_entries]));
  pipe_.init((*ctx.cfg)[P::backtrack_latency], 1);
  const uint32_t slots = static_cast<uint32_t>(ctx.slots.size());
  walk_wait_.reserve(slots);
  to_ret_.reserve(slots);
  to_hash_.reserve(slots);
  walk_flight_.reserve(slots);
  // Walk reads that hit: nodes and parent links (restart, parent), spilled
  // entries (stack).
  const P hit = ctx.trace->method == Method::Stack ? P::cache_stack_hit_latency : P::cache_nodes_hit_latency;
  walk_flight_.set_lane((*ctx.cfg)[hit]);
}

[[gnu::always_inline]] inline MemRequest BacktrackUnit::walk_read(SlotId id) const {
  const Slot& s = ctx_.slots[id];
  const Event* ev = s.events;
  MemRequest r;
  r.slot = id;
  switch (s.src) {
    case Source::Restart:
      // Restart descent: the nodes from the root down, one after the other.
      r.addr = ctx_.amap->node(ev[s.op_ev + s.step].ref);
      r.bytes = kNodeBytes;
      r.table = Table::Nodes;
      break;
    case Source::Parent:
      if (s.step + 1 < s.op_n) {
        r.addr = ctx_.amap->parent_link(ev[s.op_ev + s.step].ref);
        r.bytes = 4;
        r.table = Table::Parents;
      } else {
        // The node the climb ended in: its child references give the sibling.
        r.addr = ctx_.amap->node(s.walk_last);
        r.bytes = kNodeBytes;
        r.table = Table::Nodes;
      }
      break;
    default:
      // Stack pop of a spilled entry.
      r.addr = ctx_.amap->stack_entry(id, s.stack_index);
      r.bytes = ctx_.amap->stack_entry_bytes;
      r.table = Table::Stack;
      break;
  }
  return r;
}

// The table walk_read(id) reads for the slot.
[[gnu::always_inline]] inline Table BacktrackUnit::walk_table(const Slot& s) const {
  switch (s.src) {
    case Source::Restart: return Table::Nodes;
    case Source::Parent: return s.step + 1 < s.op_n ? Table::Parents : Table::Nodes;
    default: return Table::Stack;
  }
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool BacktrackUnit::occupied(uint64_t t) const {
  return in_.can_pop(t) || !pipe_.empty() || !walk_wait_.empty() || !walk_flight_.empty() || !to_ret_.empty() ||
         !to_hash_.empty();
}

[[gnu::always_inline]] inline Stall BacktrackUnit::stall(uint64_t t) const {
  if (!walk_wait_.empty() && t < retry_at_) return refused_;
  if ((!to_ret_.empty() && !ret_->can_push(t)) || (!to_hash_.empty() && !hash_->can_push(t))) return Stall::OutputFull;
  return Stall::None;
}

[[gnu::always_inline]] inline uint64_t BacktrackUnit::next_event_cycle() const {
  // Every term is after now_; a walk that retries its read in the next
  // cycle (behind a busy node fetch, most steps of a walk) ends the search.
  if (!walk_wait_.empty() && retry_at_ <= now_ + 1) return now_ + 1;
  uint64_t n = walk_flight_.top_ready();
  if (!pipe_.empty()) n = std::min(n, std::max(now_ + 1, pipe_.head_done_cycle()));
  if (!walk_wait_.empty()) n = std::min(n, std::max(now_ + 1, retry_at_));
  if (!to_ret_.empty() && ret_->can_push(now_ + 1)) n = std::min(n, now_ + 1);
  if (!to_hash_.empty() && hash_->can_push(now_ + 1)) n = std::min(n, now_ + 1);
  n = std::min(n, input_issue_event(in_, pipe_, now_));
  // (The arrival of work is in the term above: the compute pipeline takes one
  // a cycle, and while it is full the unit holds work anyway.)
  return n;
}

void BacktrackUnit::operate(uint64_t c) { step(c); }

uint64_t BacktrackUnit::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  while (walk_flight_.top_ready() <= c) {
    const SlotId id = walk_flight_.pop();
    Slot& s = ctx_.slots[id];
    ++s.step;
    (s.step == s.op_n ? to_ret_ : walk_wait_).push(id);
  }
  if (pipe_.head_done(c)) {
    const SlotId id = pipe_.retire();
    const Slot& s = ctx_.slots[id];
    ++moved;
    if (s.src == Source::Hash)
      to_hash_.push(id);
    else if (s.op_n > 0)
      walk_wait_.push(id);
    else
      to_ret_.push(id);
  }
  if (!walk_wait_.empty() && c >= retry_at_) {
    const SlotId id = walk_wait_.front();
    if (ctx_.mem->refuse_if_port_taken(walk_table(ctx_.slots[id]), c)) {
      // The port is taken (behind a busy node fetch, most cycles of a walk):
      // refused as access() would refuse it, without building the request.
      refused_ = Stall::MemoryPort;
      retry_at_ = c + 1;
    } else {
      const MemReply rep = ctx_.mem->access(walk_read(id), c);
      if (rep.taken()) {
        walk_wait_.pop();
        walk_flight_.push(rep.ready, id, c);
        ++walk_reads_;
        ++moved;
      } else {
        refused_ = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
        retry_at_ = ctx_.mem->retry_cycle(rep.refused, c);
      }
    }
  }
  moved += hand_over(to_ret_, *ret_, ctx_, Where::Dispatcher, c);
  moved += hand_over(to_hash_, *hash_, ctx_, Where::Hash, c);
  moved += issue_input(in_, pipe_, c);
  return end_step(ctx_, act_, *this, c, moved);
}

std::string BacktrackUnit::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  if (!walk_flight_.empty()) {
    uint64_t ready;
    const SlotId id = walk_flight_.top(&ready);
    add(fmt::format("{} walk read(s) in flight; the first back is for {} ({} walk, read {} of {}), due at cycle {}",
                    walk_flight_.size(), ctx_.who(id), source_name(ctx_.slots[id].src), ctx_.slots[id].step + 1,
                    ctx_.slots[id].op_n, ready));
  }
  if (!walk_wait_.empty())
    add(fmt::format("{} waits to issue its next walk read ({})", ctx_.who(walk_wait_.front()),
                    refused_ == Stall::MemoryFull ? "memory.max_outstanding misses are in flight" : "the cache port is taken"));
  if (!pipe_.empty()) add(fmt::format("{} is in the compute pipeline", ctx_.who(pipe_.head())));
  if (!to_ret_.empty()) add(fmt::format("{} waits for room in the dispatcher's return queue", ctx_.who(to_ret_.front())));
  if (!to_hash_.empty()) add(fmt::format("{} waits for room in the hash pipeline's queue", ctx_.who(to_hash_.front())));
  if (!in_.empty()) add(fmt::format("{} backtracks wait to enter", in_.size()));
  return r;
}

void BacktrackUnit::report(StatSet& st) const {
  report_activity(st, "backtrack", act_, pipe_.issued(), "backtracks computed (ctz, shift, xor; stack pops)");
  st.add("units.backtrack.walk_reads", walk_reads_, "reads",
         "memory reads of restart descents, parent climbs and spilled stack pops");
}

}  // namespace ts::rtl
