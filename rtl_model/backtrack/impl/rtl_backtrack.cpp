#include "rtl_model/backtrack/impl/rtl_backtrack.h"

#include <fmt/format.h>

#include "Vbt_unit.h"
#include "core/error.h"
#include "golden/stats.h"
#include "rtl_model/common/verilated_bits.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "verilated.h"

namespace ts::rtl {

namespace {
// bt_unit's command codes.
enum Cmd : uint8_t { kReset = 0, kLoad = 1, kFetch = 2, kDescend = 3, kCull = 4 };
constexpr unsigned kSlotBits = 8;  // log2(kSlots)
static_assert((1u << kSlotBits) == RtlBacktrack::kSlots);
}  // namespace

RtlBacktrack::RtlBacktrack(UnitContext& ctx, const SceneView& scene, Queue<SlotId>* returns, Queue<SlotId>* hash_in,
                           std::vector<uint64_t>* hash_keys)
    : ctx_(ctx), scene_(scene), ret_(returns), hash_(hash_in), hash_keys_(hash_keys) {
  const Config& c = *ctx.cfg;
  in_.init(static_cast<uint32_t>(c[P::backtrack_queue_entries]));
  const uint32_t slots = static_cast<uint32_t>(ctx.slots.size());
  stack_ = ctx.trace->method == Method::Stack;
  onchip_ = static_cast<uint32_t>(c[P::stack_onchip_entries]);
  track_.assign(slots, Track{});
  spilled_.assign(std::size_t(slots) * kStackEntries, 0);
  reply_.assign(slots, 0);
  flight_.reserve(slots);
  flight_.set_lane(c[P::cache_stack_hit_latency]);

  vctx_ = std::make_unique<VerilatedContext>();
  m_ = std::make_unique<Vbt_unit>(vctx_.get(), "bt_unit");
  const uint32_t b = ctx.trace->blocks;
  m_->cfg_stack = stack_;
  m_->cfg_use_post = !stack_ && (b & kBlockPostponed);
  m_->cfg_use_uncle = !stack_ && (b & kBlockUncle);
  m_->cfg_use_gu = !stack_ && (b & kBlockGrandUncle);
  m_->cfg_onchip = onchip_;
  m_->cfg_stack_base = ctx.amap->stack_base;
  m_->cfg_stack_bytes = ctx.amap->stack_entry_bytes;
  m_->en = 0;
  m_->cmd_valid = 0;
  m_->in_valid = 0;
  m_->wresp_n = 0;
  m_->wr_ready = 0;
  m_->ret_ready = 0;
  m_->hq_ready = 0;
  m_->clk = 0;
  m_->rst = 1;
  m_->eval();
  edge();
  m_->rst = 0;
}

RtlBacktrack::~RtlBacktrack() {
  if (m_) m_->final();
}

void RtlBacktrack::edge() {
  m_->clk = 1;
  m_->eval();
  m_->clk = 0;
}

void RtlBacktrack::command(uint8_t op, SlotId slot, uint64_t a, uint64_t b, uint32_t r0, uint32_t r1) {
  m_->en = 0;
  m_->in_valid = 0;
  m_->wresp_n = 0;
  m_->cmd_valid = 1;
  m_->cmd_op = op;
  m_->cmd_slot = slot;
  m_->cmd_a = a;
  m_->cmd_b = b;
  m_->cmd_r0 = r0;
  m_->cmd_r1 = r1;
  m_->eval();
  if (m_->spill_valid) spilled_[std::size_t(slot) * kStackEntries + m_->spill_index] = r0;
  edge();
  m_->cmd_valid = 0;
}

void RtlBacktrack::sync(SlotId id) {
  const Slot& s = ctx_.slots[id];
  Track& t = track_[id];
  const Event* ev = s.events;
  if (t.ray != s.ray || t.dispatch != s.dispatch_cycle) {
    t = Track{s.ray, s.dispatch_cycle, 0, kNoRef};
    command(kReset, id, 0, 0, 0, 0);
    if (ctx_.trace->resume && s.ev_count > 0 && ev[0].kind == static_cast<uint8_t>(EventKind::Leaf)) {
      // A resumed ray starts in its primary ray's leaf with the key and trail
      // it paused with (every level above postponed: resume_new_ray). The
      // trace gives that key only through the first backtrack, to the
      // sibling: the stored state is taken from there, as the check takes it.
      for (uint32_t i = 0; i < s.ev_count; ++i) {
        if (ev[i].kind != static_cast<uint8_t>(EventKind::Backtrack)) continue;
        const uint64_t key0 = ev[i].u64 ^ 1u;
        const uint32_t level = key0 ? log2_floor64(key0) : 0;
        command(kLoad, id, key0, level >= 64 ? ~0ull : ((1ull << level) - 1), 0, 0);
        break;
      }
    }
  }
  for (; t.cursor < s.op_ev; ++t.cursor) {
    const Event& e = ev[t.cursor];
    switch (static_cast<EventKind>(e.kind)) {
      case EventKind::NodeFetch: {
        const Node& n = scene_.nodes[e.ref];
        t.node = e.ref;
        command(kFetch, id, 0, 0, static_cast<uint32_t>(n.uncle), static_cast<uint32_t>(n.grand_uncle));
        break;
      }
      case EventKind::Descend: {
        const int child = e.a & 1;
        const bool both = (e.a & 2) != 0;
        if (t.node == kNoRef) differ(id, fmt::format("event {}: a descent before any inner node was fetched", t.cursor));
        const NodeRef other = scene_.nodes[t.node].child[1 - child];
        command(kDescend, id, static_cast<uint64_t>(child) | (both ? 2u : 0u), 0, static_cast<uint32_t>(other), 0);
        break;
      }
      case EventKind::TMaskCull: command(kCull, id, e.u64, 0, 0, 0); break;
      default: break;  // box tests, leaves, triangles, stack ops: nothing for these registers
    }
  }
  // The backtrack's own events (its hash read, the Backtrack) are what the
  // RTL computes now.
  t.cursor = s.ev;
}

void RtlBacktrack::differ(SlotId id, const std::string& what) const {
  throw UserError(fmt::format("backtrack.impl=rtl: the RTL backtrack unit differs from the trace at cycle {}, {}: {}",
                              now_, ctx_.who(id), what));
}

void RtlBacktrack::operate(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  // Walk replies due now, in the memory system's order.
  uint32_t n = 0;
  while (flight_.top_ready() <= c) {
    if (n == kLanes)
      throw UserError(fmt::format("backtrack.impl=rtl: more than {} walk replies come back in cycle {}; the RTL "
                                  "unit takes {} a cycle (bt_unit LANES)",
                                  kLanes, c, kLanes));
    const SlotId id = flight_.pop();
    Slot& s = ctx_.slots[id];
    ++s.step;
    if (s.step != s.op_n) differ(id, "a walk of more than one read (the RTL walks only spilled stack entries)");
    set_bits(m_->wresp_slot, n * kSlotBits, kSlotBits, id);
    set_bits(m_->wresp_data, n * 32, 32, reply_[id]);
    ++n;
  }
  // The entering ray's registers first (edges of their own, `en` low).
  const bool in_valid = in_.can_pop(c);
  if (in_valid) sync(in_.front());
  m_->wresp_n = n;
  m_->en = 1;
  m_->in_valid = in_valid;
  m_->in_slot = in_valid ? in_.front() : 0;
  m_->wr_ready = 0;
  m_->ret_ready = 0;
  m_->hq_ready = 0;
  m_->eval();

  if (m_->rt_valid) {
    const SlotId id = static_cast<SlotId>(m_->rt_slot);
    const Slot& s = ctx_.slots[id];
    const uint32_t src = m_->rt_src;
    if (src != static_cast<uint32_t>(s.src))
      differ(id, fmt::format("the target is found via {}, the trace finds it via {}",
                             src < kSourceCount ? source_name(static_cast<Source>(src)) : "?", source_name(s.src)));
    if (m_->rt_empty) differ(id, "the RTL's trail is empty");
    if (stack_) {
      if (m_->rt_spilled != (s.op_n == 1))
        differ(id, fmt::format("the popped entry {} on chip", m_->rt_spilled ? "is not" : "is"));
    } else {
      if (m_->rt_n != s.distance) differ(id, fmt::format("distance {}, the trace's {}", m_->rt_n, s.distance));
      if (m_->rt_key != s.key) differ(id, fmt::format("key {}, the trace's {}", m_->rt_key, s.key));
      if (m_->rt_trail != s.trail) differ(id, fmt::format("trail {:#x}, the trace's {:#x}", m_->rt_trail, s.trail));
    }
  }
  if (m_->wr_valid && c >= retry_at_) {
    const SlotId id = static_cast<SlotId>(m_->wr_slot);
    const Slot& s = ctx_.slots[id];
    const uint64_t addr = m_->wr_addr;
    if (addr != ctx_.amap->stack_entry(id, s.stack_index))
      differ(id, fmt::format("the spilled entry is read at {:#x}, entry {} is at {:#x}", addr, s.stack_index,
                             ctx_.amap->stack_entry(id, s.stack_index)));
    if (ctx_.mem->refuse_if_port_taken(Table::Stack, c)) {
      refused_ = Stall::MemoryPort;
      retry_at_ = c + 1;
    } else {
      MemRequest r;
      r.slot = id;
      r.addr = addr;
      r.bytes = ctx_.amap->stack_entry_bytes;
      r.table = Table::Stack;
      const MemReply rep = ctx_.mem->access(r, c);
      if (rep.taken()) {
        m_->wr_ready = 1;
        reply_[id] = spilled_[(addr - ctx_.amap->stack_base) / ctx_.amap->stack_entry_bytes];
        flight_.push(rep.ready, id, c);
        ++walk_reads_;
        ++moved;
      } else {
        refused_ = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
        retry_at_ = ctx_.mem->retry_cycle(rep.refused, c);
      }
    }
  }
  if (m_->ret_valid && ret_->can_push(c)) {
    const SlotId id = static_cast<SlotId>(m_->ret_slot);
    const NodeRef ref = static_cast<NodeRef>(m_->ret_ref);
    if (ref != ctx_.slots[id].node)
      differ(id, fmt::format("the target is node reference {}, the trace's {}", ref, ctx_.slots[id].node));
    m_->ret_ready = 1;
    ret_->push(id, c);
    ctx_.enter(id, Where::Dispatcher, c);
    ++moved;
  }
  if (m_->hq_valid && hash_->can_push(c)) {
    const SlotId id = static_cast<SlotId>(m_->hq_slot);
    m_->hq_ready = 1;
    (*hash_keys_)[id] = m_->hq_key;
    hash_->push(id, c);
    ctx_.enter(id, Where::Hash, c);
    ++moved;
  }
  if (in_valid) {
    in_.pop(c);
    ++issued_;
    ++moved;
  }
  edge();
  ctx_.progress += moved;
  act_.close_step(*this, c);
}

bool RtlBacktrack::occupied(uint64_t t) const {
  return in_.can_pop(t) || m_->pipe_busy || m_->walk_count || m_->ret_count || m_->hq_count || !flight_.empty();
}

Stall RtlBacktrack::stall(uint64_t t) const {
  if (m_->walk_count && t < retry_at_) return refused_;
  if ((m_->ret_count && !ret_->can_push(t)) || (m_->hq_count && !hash_->can_push(t))) return Stall::OutputFull;
  return Stall::None;
}

uint64_t RtlBacktrack::next_event_cycle() const { return occupied(now_ + 1) ? now_ + 1 : kNever; }

std::string RtlBacktrack::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  if (!flight_.empty()) {
    uint64_t ready;
    const SlotId id = flight_.top(&ready);
    add(fmt::format("{} spilled-entry read(s) in flight; the first back is for {}, due at cycle {}", flight_.size(),
                    ctx_.who(id), ready));
  }
  if (m_->walk_count)
    add(fmt::format("{} backtrack(s) wait to read a spilled stack entry ({})", m_->walk_count,
                    refused_ == Stall::MemoryFull ? "memory.max_outstanding misses are in flight" : "the cache port is taken"));
  if (m_->pipe_busy) add("a backtrack is in the RTL's compute pipeline");
  if (m_->ret_count) add(fmt::format("{} result(s) wait for room in the dispatcher's return queue", m_->ret_count));
  if (m_->hq_count) add(fmt::format("{} lookup(s) wait for room in the hash pipeline's queue", m_->hq_count));
  if (!in_.empty()) add(fmt::format("{} backtracks wait to enter", in_.size()));
  return r;
}

void RtlBacktrack::report(StatSet& st) const {
  report_activity(st, "backtrack", act_, issued_, "backtracks computed (ctz, shift, xor; stack pops)");
  st.add("units.backtrack.walk_reads", walk_reads_, "reads",
         "memory reads of restart descents, parent climbs and spilled stack pops");
}

}  // namespace ts::rtl
