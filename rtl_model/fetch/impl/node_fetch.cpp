#include "rtl_model/fetch/impl/node_fetch.h"

#include <fmt/format.h>

#include <algorithm>

#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/unit/step.h"

namespace ts::rtl {

NodeFetch::NodeFetch(UnitContext& ctx, Queue<SlotId>* box_in, Queue<SlotId>* leaf_in)
    : ctx_(ctx), box_(box_in), leaf_(leaf_in) {
  in_.init(static_cast<uint32_t>((*ctx.cfg)[P::fetch_queue_entries]));
  max_outstanding_ = static_cast<uint32_t>((*ctx.cfg)[P::fetch_outstanding]);
  flight_.reserve(max_outstanding_);
  flight_.set_lane((*ctx.cfg)[P::cache_nodes_hit_latency]);  // node and leaf-record hits
  done_inner_.reserve(max_outstanding_);
  done_leaf_.reserve(max_outstanding_);
}

// The state and the next event are read right after the unit acts, in every
// cycle it operates: inlined there.
[[gnu::always_inline]] inline bool NodeFetch::occupied(uint64_t t) const { return outstanding_ > 0 || in_.can_pop(t); }

[[gnu::always_inline]] inline Stall NodeFetch::stall(uint64_t t) const {
  if (in_.can_pop(t)) {
    if (outstanding_ >= max_outstanding_) return Stall::OutstandingFull;
    if (t < retry_at_) return refused_;
  }
  if ((!done_inner_.empty() && !box_->can_push(t)) || (!done_leaf_.empty() && !leaf_->can_push(t)))
    return Stall::OutputFull;
  return Stall::None;
}

[[gnu::always_inline]] inline uint64_t NodeFetch::next_event_cycle() const {
  uint64_t n = flight_.top_ready();
  if (!done_inner_.empty() && box_->can_push(now_ + 1)) n = now_ + 1;
  if (!done_leaf_.empty() && leaf_->can_push(now_ + 1)) n = now_ + 1;
  if (!in_.empty() && outstanding_ < max_outstanding_)
    n = std::min(n, std::max({now_ + 1, in_.head_visible(), retry_at_}));
  n = std::min(n, in_.arrival_after(now_));  // accounting: work arrives (Activity::close_step)
  return n;
}

void NodeFetch::operate(uint64_t c) { step(c); }

uint64_t NodeFetch::step(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  while (flight_.top_ready() <= c) {
    const SlotId id = flight_.pop();
    (ctx_.slots[id].op == OpKind::Inner ? done_inner_ : done_leaf_).push(id);
  }
  uint32_t handed = hand_over(done_inner_, *box_, ctx_, Where::BoxTest, c);
  handed += hand_over(done_leaf_, *leaf_, ctx_, Where::LeafSeq, c);
  outstanding_ -= handed;  // a reply handed on frees its place in flight
  moved += handed;
  if (in_.can_pop(c) && outstanding_ < max_outstanding_ && c >= retry_at_) {
    const SlotId id = in_.front();
    const Slot& s = ctx_.slots[id];
    MemRequest r;
    if (s.op == OpKind::Inner) {
      r.addr = ctx_.amap->node(s.node);
      r.bytes = kNodeBytes;
      r.table = Table::Nodes;
    } else {
      r.addr = ctx_.amap->leaf(s.node);
      r.bytes = kLeafBytes;
      r.table = Table::Leaves;
    }
    r.slot = id;
    const MemReply rep = ctx_.mem->access(r, c);
    if (rep.taken()) {
      in_.pop(c);
      flight_.push(rep.ready, id, c);
      ++outstanding_;
      ++moved;
      ++(s.op == OpKind::Inner ? inner_reads_ : leaf_reads_);
    } else {
      refused_ = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
      retry_at_ = ctx_.mem->retry_cycle(rep.refused, c);
    }
  }
  return end_step(ctx_, act_, *this, c, moved);
}

std::string NodeFetch::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  if (!flight_.empty()) {
    uint64_t ready;
    const SlotId id = flight_.top(&ready);
    add(fmt::format("{} read(s) in flight; the first back is for {} ({} {}), due at cycle {}", flight_.size(),
                    ctx_.who(id), ctx_.slots[id].op == OpKind::Inner ? "inner node" : "leaf record",
                    ctx_.slots[id].op == OpKind::Inner ? ctx_.slots[id].node : static_cast<int32_t>(leaf_index(ctx_.slots[id].node)),
                    ready));
  }
  if (!done_inner_.empty()) add(fmt::format("{} waits for room in the box-test queue", ctx_.who(done_inner_.front())));
  if (!done_leaf_.empty()) add(fmt::format("{} waits for room in the leaf sequencer queue", ctx_.who(done_leaf_.front())));
  if (!in_.empty()) {
    const char* why = outstanding_ >= max_outstanding_ ? "fetch.outstanding reads are in flight"
                      : refused_ == Stall::MemoryFull ? "memory.max_outstanding misses are in flight"
                                                      : "the node cache port is taken";
    add(fmt::format("{} waits to be read: {}", ctx_.who(in_.front()), why));
  }
  return r;
}

void NodeFetch::report(StatSet& st) const {
  report_activity(st, "node_fetch", act_, inner_reads_ + leaf_reads_, "node and leaf-record reads issued");
  st.add("units.node_fetch.inner_reads", inner_reads_, "reads", "inner nodes read for their child boxes");
  st.add("units.node_fetch.leaf_reads", leaf_reads_, "reads", "leaf records read");
}

}  // namespace ts::rtl
