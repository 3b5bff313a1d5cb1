#include "rtl_model/hash/impl/rtl_hash_lookup.h"

#include <fmt/format.h>

#include "Vhash_unit.h"
#include "core/error.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "verilated.h"

namespace ts::rtl {

RtlHashLookup::RtlHashLookup(UnitContext& ctx, const SceneView& scene, Queue<SlotId>* returns)
    : ctx_(ctx), scene_(scene), ret_(returns) {
  const Config& c = *ctx.cfg;
  in_.init(static_cast<uint32_t>(c[P::hash_queue_entries]));
  sram_ = c.choice(P::hash_placement) == "sram";
  sram_latency_ = c[P::hash_sram_latency];
  const uint32_t slots = static_cast<uint32_t>(ctx.slots.size());
  keys_.assign(slots, 0);
  for (ReadStage* s : {&d_, &t_}) {
    s->flight.reserve(slots);
    s->back.reserve(slots);
    s->flight.set_lane(sram_ ? sram_latency_ : c[P::cache_hash_hit_latency]);
    s->data.assign(slots, 0);
  }

  vctx_ = std::make_unique<VerilatedContext>();
  m_ = std::make_unique<Vhash_unit>(vctx_.get(), "hash_unit");
  const HashView& h = scene_.hash;
  m_->cfg_seed = h.coeffs.seed;
  m_->cfg_a = h.coeffs.a;
  m_->cfg_c = h.coeffs.c;
  m_->cfg_d_size = h.d_size;
  m_->cfg_t_size = h.t_size;
  m_->cfg_t_m1 = h.t_size - 1;
  m_->cfg_d1_bits = h.d1_bits;
  m_->cfg_d_base = ctx.amap->hash_d_base;
  m_->cfg_d_bytes = ctx.amap->d_entry_bytes;
  m_->cfg_t_base = ctx.amap->hash_t_base;
  m_->cfg_interval = static_cast<uint32_t>(c[P::hash_issue_interval]);
  m_->en = 0;
  m_->in_valid = 0;
  m_->dresp_valid = 0;
  m_->tresp_valid = 0;
  m_->dr_ready = 0;
  m_->tr_ready = 0;
  m_->out_ready = 0;
  m_->clk = 0;
  m_->rst = 1;
  m_->eval();
  m_->clk = 1;
  m_->eval();
  m_->clk = 0;
  m_->rst = 0;
}

RtlHashLookup::~RtlHashLookup() {
  if (m_) m_->final();
}

void RtlHashLookup::differ(SlotId id, const std::string& what) const {
  throw UserError(fmt::format("backtrack.impl=rtl: the RTL hash lookup pipeline differs from the trace at cycle {}, {}: {}",
                              now_, ctx_.who(id), what));
}

bool RtlHashLookup::offer(ReadStage& st, Table table, SlotId id, uint32_t index, uint64_t addr, uint64_t now) {
  uint64_t ready;
  if (sram_) {
    // One read per cycle from each on-chip table: no memory traffic.
    ready = now + sram_latency_;
  } else {
    if (now < st.retry_at) return false;
    MemRequest r;
    r.table = table;
    r.slot = id;
    r.addr = addr;
    r.bytes = table == Table::HashD ? ctx_.amap->d_entry_bytes : 4;
    const MemReply rep = ctx_.mem->access(r, now);
    if (!rep.taken()) {
      st.refused = rep.refused == MemRefusal::Port ? Stall::MemoryPort : Stall::MemoryFull;
      st.retry_at = ctx_.mem->retry_cycle(rep.refused, now);
      return false;
    }
    ready = rep.ready;
  }
  st.data[id] = table == Table::HashD ? scene_.hash.d[index] : static_cast<uint32_t>(scene_.hash.t[index]);
  st.flight.push(ready, id, now);
  ++st.reads;
  ++ctx_.progress;
  return true;
}

void RtlHashLookup::operate(uint64_t c) {
  now_ = c;
  uint32_t moved = 0;
  // Replies due now join those waiting, in the order they came back; the
  // oldest of each table goes in.
  for (ReadStage* st : {&t_, &d_})
    while (st->flight.top_ready() <= c) st->back.push(st->flight.pop());
  const bool t_back = !t_.back.empty(), d_back = !d_.back.empty();
  m_->tresp_valid = t_back;
  m_->tresp_slot = t_back ? t_.back.front() : 0;
  m_->tresp_data = t_back ? t_.data[t_.back.front()] : 0;
  m_->dresp_valid = d_back;
  m_->dresp_slot = d_back ? d_.back.front() : 0;
  m_->dresp_data = d_back ? d_.data[d_.back.front()] : 0;
  if (t_back) t_.back.pop();
  if (d_back) d_.back.pop();
  const bool in_valid = in_.can_pop(c);
  m_->en = 1;
  m_->in_valid = in_valid;
  m_->in_slot = in_valid ? in_.front() : 0;
  m_->in_key = in_valid ? keys_[in_.front()] : 0;
  m_->dr_ready = 0;
  m_->tr_ready = 0;
  m_->out_ready = 0;
  m_->eval();

  // The T read first: it belongs to the older lookup.
  if (m_->tr_valid) {
    const SlotId id = static_cast<SlotId>(m_->tr_slot);
    const uint32_t idx = m_->tr_index;
    if (idx != ctx_.slots[id].hash_t) differ(id, fmt::format("T index {}, the trace's {}", idx, ctx_.slots[id].hash_t));
    if (m_->tr_addr != ctx_.amap->hash_t(idx))
      differ(id, fmt::format("T[{}] is read at {:#x}, it lies at {:#x}", idx, m_->tr_addr, ctx_.amap->hash_t(idx)));
    m_->tr_ready = offer(t_, Table::HashT, id, idx, m_->tr_addr, c);
  }
  if (m_->dr_valid) {
    const SlotId id = static_cast<SlotId>(m_->dr_slot);
    const uint32_t idx = m_->dr_index;
    if (idx != ctx_.slots[id].hash_d) differ(id, fmt::format("D index {}, the trace's {}", idx, ctx_.slots[id].hash_d));
    if (m_->dr_addr != ctx_.amap->hash_d(idx))
      differ(id, fmt::format("D[{}] is read at {:#x}, it lies at {:#x}", idx, m_->dr_addr, ctx_.amap->hash_d(idx)));
    m_->dr_ready = offer(d_, Table::HashD, id, idx, m_->dr_addr, c);
  }
  if (m_->out_valid && ret_->can_push(c)) {
    const SlotId id = static_cast<SlotId>(m_->out_slot);
    const NodeRef ref = static_cast<NodeRef>(m_->out_ref);
    if (ref != ctx_.slots[id].node)
      differ(id, fmt::format("the lookup finds node reference {}, the trace's {}", ref, ctx_.slots[id].node));
    m_->out_ready = 1;
    ret_->push(id, c);
    ctx_.enter(id, Where::Dispatcher, c);
    ++moved;
  }
  if (in_valid && m_->in_ready) {
    in_.pop(c);
    ++issued_;
    ++moved;
  }
  m_->clk = 1;
  m_->eval();
  m_->clk = 0;
  ctx_.progress += moved;
  act_.close_step(*this, c);
}

// A reply waiting for the one-a-cycle port counts as in the queue it enters
// (T FIFO for D replies, done FIFO for T replies), as in the C++ unit.
bool RtlHashLookup::occupied(uint64_t t) const {
  return in_.can_pop(t) || m_->arith_busy || m_->d_count || !d_.flight.empty() || m_->t_count || !d_.back.empty() ||
         !t_.flight.empty() || m_->done_count || !t_.back.empty();
}

Stall RtlHashLookup::stall(uint64_t t) const {
  if (!sram_) {
    if ((m_->t_count || !d_.back.empty()) && t < t_.retry_at) return t_.refused;
    if (m_->d_count && t < d_.retry_at) return d_.refused;
  }
  if ((m_->done_count || !t_.back.empty()) && !ret_->can_push(t)) return Stall::OutputFull;
  return Stall::None;
}

uint64_t RtlHashLookup::next_event_cycle() const { return occupied(now_ + 1) ? now_ + 1 : kNever; }

std::string RtlHashLookup::stuck_reason() const {
  std::string r;
  auto add = [&r](const std::string& s) { r += (r.empty() ? "" : "; ") + s; };
  const char* where = sram_ ? "on-chip SRAM" : "memory";
  for (const auto* st : {&d_, &t_}) {
    if (st->flight.empty()) continue;
    uint64_t ready;
    const SlotId id = st->flight.top(&ready);
    add(fmt::format("{} {} read(s) in flight from {}; one for {} is due at cycle {}", st->flight.size(),
                    st == &d_ ? "D" : "T", where, ctx_.who(id), ready));
  }
  if (m_->d_count) add(fmt::format("{} lookup(s) wait to read D (the hash cache refuses)", m_->d_count));
  if (m_->t_count || !d_.back.empty())
    add(fmt::format("{} lookup(s) wait to read T (the hash cache refuses)", m_->t_count + d_.back.size()));
  if (m_->arith_busy) add("a lookup is being hashed");
  if (m_->done_count || !t_.back.empty())
    add(fmt::format("{} lookup(s) wait for room in the dispatcher's return queue", m_->done_count + t_.back.size()));
  if (!in_.empty()) add(fmt::format("{} lookups wait to enter", in_.size()));
  return r;
}

void RtlHashLookup::report(StatSet& st) const {
  report_activity(st, "hash_lookup", act_, issued_, "lookups started");
  st.add("units.hash_lookup.d_reads", d_.reads, "reads", sram_ ? "D reads from on-chip SRAM" : "D reads through the hash cache");
  st.add("units.hash_lookup.t_reads", t_.reads, "reads", sram_ ? "T reads from on-chip SRAM" : "T reads through the hash cache");
}

}  // namespace ts::rtl
