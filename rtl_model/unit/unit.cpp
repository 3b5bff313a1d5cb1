#include "rtl_model/unit/unit.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "golden/stats.h"
#include "rtl_model/backtrack/impl/backtrack_unit.h"
#include "rtl_model/box/impl/box_test.h"
#include "rtl_model/dispatcher/impl/dispatcher.h"
#include "rtl_model/fetch/impl/node_fetch.h"
#include "rtl_model/hash/impl/hash_lookup.h"
#include "rtl_model/leaf/impl/leaf_sequencer.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"
#include "rtl_model/tri/impl/tri_units.h"
#if TRAILSIM_HAVE_RTL
#include "rtl_model/backtrack/impl/rtl_backtrack.h"
#include "rtl_model/hash/impl/rtl_hash_lookup.h"
#endif

namespace ts::rtl {

namespace {
// backtrack.impl = rtl: what the Verilated units are built for, and the scene
// they read (UserError, in words, for anything else).
void check_rtl(const Config& c, const TraceInfo& t, const SceneView* scene) {
#if !TRAILSIM_HAVE_RTL
  (void)c;
  (void)t;
  (void)scene;
  throw UserError(
      "backtrack.impl=rtl: this trailsim was built without Verilator, so without the RTL units; install verilator "
      "(scripts/deps.sh) and build again, or use backtrack.impl=model");
#else
  if (t.method != Method::Hash && t.method != Method::Stack)
    throw UserError(fmt::format("backtrack.impl=rtl: the RTL backtrack unit has the hash method and the stack "
                                "baseline; this trace is of the {} method (use backtrack.impl=model)",
                                method_name(t.method)));
  if (!scene)
    throw UserError("backtrack.impl=rtl needs the trace's scene: the RTL units compute from node contents and read "
                    "the hash tables, which a trace does not hold (trailsim replay --scene)");
  if (scene->node_count != t.inner_nodes || scene->leaf_count != t.leaves ||
      (t.method == Method::Hash && (scene->hash.d_size != t.d_size || scene->hash.t_size != t.t_size)))
    throw UserError(fmt::format("backtrack.impl=rtl: the scene given has {} inner nodes, {} leaves and |D| = {}, "
                                "|T| = {}; the trace was taken on {}, {}, {} and {}",
                                scene->node_count, scene->leaf_count, scene->hash.d_size, scene->hash.t_size,
                                t.inner_nodes, t.leaves, t.d_size, t.t_size));
  if (t.method == Method::Hash && scene->hash.scheme != HashScheme::Chd)
    throw UserError("backtrack.impl=rtl: the RTL hash pipeline computes the chd scheme; the plain scheme's "
                    "k mod |T| and k mod |D| would each be a divider (use backtrack.impl=model)");
  const uint64_t slots = c[P::unit_ray_slots];
  if (slots > RtlBacktrack::kSlots)
    throw UserError(fmt::format("backtrack.impl=rtl: the RTL units are built for at most {} ray slots; "
                                "unit.ray_slots is {}", RtlBacktrack::kSlots, slots));
  if (c[P::backtrack_latency] != RtlBacktrack::kLatency || c[P::hash_latency] != RtlHashLookup::kLatency)
    throw UserError(fmt::format("backtrack.impl=rtl: the RTL units are built with backtrack.latency {} and "
                                "hash.latency {}; this configuration has {} and {}",
                                RtlBacktrack::kLatency, RtlHashLookup::kLatency, c[P::backtrack_latency],
                                c[P::hash_latency]));
#endif
}
}  // namespace

Unit::Unit(const Config& cfg, const TraceInfo& trace, const RegisterWidths& widths, RaySource& source,
           const SceneView* scene)
    : cfg_(cfg), trace_(trace), amap_(AddressMap::make(trace, cfg)), source_(source) {
  rtl_ = cfg_.choice(P::backtrack_impl) == "rtl";
  if (rtl_) check_rtl(cfg_, trace_, scene);
  const uint32_t slots = static_cast<uint32_t>(cfg_[P::unit_ray_slots]);
  ctx_.cfg = &cfg_;
  ctx_.trace = &trace_;
  ctx_.amap = &amap_;
  ctx_.slots.assign(slots, Slot{});
  ctx_.events.resize(slots);
  ctx_.keep.resize(slots);
  memory_ = std::make_unique<MemorySystem>(cfg_);
  ctx_.memory = memory_.get();
  ctx_.mem = static_cast<MemorySystem*>(memory_.get());
  returns_.init(static_cast<uint32_t>(cfg_[P::dispatcher_return_entries]));
  check_ = std::make_unique<FunctionalCheck>(trace_, widths, slots, static_cast<uint32_t>(cfg_[P::stack_onchip_entries]),
                                             source.tri_prims());

  // Built consumers first, so each producer is given its next unit's input.
  std::unique_ptr<IHashLookup> hash;
  std::unique_ptr<IBacktrack> backtrack;
#if TRAILSIM_HAVE_RTL
  std::vector<uint64_t>* hash_keys = nullptr;
  if (rtl_) {
    auto h = std::make_unique<RtlHashLookup>(ctx_, *scene, &returns_);
    hash_keys = &h->input_keys();
    hash = std::move(h);
  }
#endif
  if (!rtl_) {
    auto h = std::make_unique<HashLookup>(ctx_, &returns_);
    hash_ = h.get();
    hash = std::move(h);
  }
  auto tri_test = std::make_unique<TriTest>(ctx_, &returns_);
  auto tri_fetch = std::make_unique<TriFetch>(ctx_, &tri_test->input());
  auto leaf = std::make_unique<LeafSequencer>(ctx_, &tri_fetch->input(), &returns_);
  auto box = std::make_unique<BoxTest>(ctx_, &returns_);
#if TRAILSIM_HAVE_RTL
  if (rtl_) backtrack = std::make_unique<RtlBacktrack>(ctx_, *scene, &returns_, &hash->input(), hash_keys);
#endif
  if (!rtl_) {
    auto b = std::make_unique<BacktrackUnit>(ctx_, &returns_, &hash->input());
    backtrack_ = b.get();
    backtrack = std::move(b);
  }
  auto fetch = std::make_unique<NodeFetch>(ctx_, &box->input(), &leaf->input());
  auto disp = std::make_unique<Dispatcher>(ctx_, *check_, source_, &returns_, &fetch->input(), &backtrack->input());
  dispatcher_ = disp.get();
  disp_ = disp.get();
  fetch_ = fetch.get();
  box_ = box.get();
  leaf_ = leaf.get();
  tri_fetch_ = tri_fetch.get();
  tri_test_ = tri_test.get();
  mem_ = static_cast<MemorySystem*>(memory_.get());
  // Wake-ups: index of each component in order_ (below) and the queues between them.
  next_.assign(9, 0);
  returns_.set_consumer_wake(&next_[0]);
  for (int producer : {2, 3, 5, 6, 7}) returns_.add_producer_wake(&next_[producer]);
  fetch->input().set_consumer_wake(&next_[1]);
  fetch->input().add_producer_wake(&next_[0]);
  backtrack->input().set_consumer_wake(&next_[6]);
  backtrack->input().add_producer_wake(&next_[0]);
  box->input().set_consumer_wake(&next_[2]);
  box->input().add_producer_wake(&next_[1]);
  leaf->input().set_consumer_wake(&next_[3]);
  leaf->input().add_producer_wake(&next_[1]);
  tri_fetch->input().set_consumer_wake(&next_[4]);
  tri_fetch->input().add_producer_wake(&next_[3]);
  tri_test->input().set_consumer_wake(&next_[5]);
  tri_test->input().add_producer_wake(&next_[4]);
  hash->input().set_consumer_wake(&next_[7]);
  hash->input().add_producer_wake(&next_[6]);
  order_ = {disp.get(), fetch.get(), box.get(), leaf.get(), tri_fetch.get(), tri_test.get(), backtrack.get(), hash.get(),
            memory_.get()};
  owned_.push_back(std::move(disp));
  owned_.push_back(std::move(fetch));
  owned_.push_back(std::move(box));
  owned_.push_back(std::move(leaf));
  owned_.push_back(std::move(tri_fetch));
  owned_.push_back(std::move(tri_test));
  owned_.push_back(std::move(backtrack));
  owned_.push_back(std::move(hash));
}

Unit::~Unit() = default;

uint64_t Unit::run(const RunOptions& opt) {
  // The RTL units are clocked in every cycle: the loop ticks.
  const bool fast_forward = cfg_[P::sim_fast_forward] != 0 && !rtl_;
  ctx_.timings = opt.ray_timings;
  if (opt.before_run) opt.before_run(*mem_, amap_);
  if (ctx_.timings) ctx_.timings->clear();
  const uint64_t window = cfg_[P::watchdog_cycles];
  const auto t0 = std::chrono::steady_clock::now();
  double next_report = opt.progress_every_s;
  uint64_t cycle = 0, last_progress = 0, seen = ctx_.progress;
  IComponent* const* comps = order_.data();
  const std::size_t n = order_.size();
  uint64_t* next = next_.data();
  for (;;) {
    // Whether a component that operated has its next event in the next
    // cycle: then that is the loop's next cycle (every entry is later than
    // this one), without the minimum over all entries.
    bool soon = false;
    if (fast_forward) {
      // Only the components whose next event is due, in order_'s order.
      auto step = [cycle, next, &soon](auto* c, int i) {
        if (next[i] <= cycle) {
          next[i] = c->step(cycle);
          soon |= next[i] == cycle + 1;
        }
      };
      step(disp_, 0);
      step(fetch_, 1);
      step(box_, 2);
      step(leaf_, 3);
      step(tri_fetch_, 4);
      step(tri_test_, 5);
      step(backtrack_, 6);
      step(hash_, 7);
      step(mem_, 8);
    } else {
      for (std::size_t i = 0; i < n; ++i) comps[i]->operate(cycle);
    }
    ++operated_;
    if (ctx_.progress != seen) {
      seen = ctx_.progress;
      last_progress = cycle;
    }
    if (disp_->finished()) break;
    uint64_t next_cycle = cycle + 1;
    if (fast_forward && !soon) {
      // Branch-free minimum of the nine entries (the memory system's is kNever).
      next_cycle = std::min(std::min(std::min(next[0], next[1]), std::min(next[2], next[3])),
                            std::min(std::min(next[4], next[5]), std::min(next[6], std::min(next[7], next[8]))));
      TS_ASSERT(next_cycle > cycle,
                fmt::format("a unit's next event at cycle {} is not after the current cycle {}", next_cycle, cycle));
    }
    if (next_cycle - last_progress > window) watchdog(last_progress, cycle);
    cycle = next_cycle;
    if (opt.progress && (operated_ & 0xffff) == 0) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (s >= next_report) {
        opt.progress(dispatcher_->rays_retired(), source_.size_hint(), s);
        next_report = s + opt.progress_every_s;
      }
    }
  }
  const uint64_t end = dispatcher_->rays_retired() ? dispatcher_->last_retire_cycle() + 1 : cycle + 1;
  for (IComponent* c : order_) c->finish(end);
  return end;
}

void Unit::watchdog(uint64_t last_progress, uint64_t now) const {
  // Blame the unit whose next event is the earliest (it is what everyone
  // waits on: the memory system when a reply is far away); without any
  // event coming, blame the unit holding the ray that has waited longest.
  const IComponent* blamed = nullptr;
  uint64_t best = kNever;
  const auto* mem = static_cast<const MemorySystem*>(memory_.get());
  for (auto it = order_.rbegin(); it != order_.rend(); ++it) {
    const uint64_t e = *it == memory_.get() ? mem->next_reply_cycle() : (*it)->next_event_cycle();
    if (e < best && !(*it)->stuck_reason().empty()) {
      best = e;
      blamed = *it;
    }
  }
  const int oldest = dispatcher_->oldest_slot();
  if (!blamed && oldest >= 0) {
    const char* where = where_name(ctx_.slots[oldest].where);
    for (const IComponent* c : order_)
      if (std::string(c->name()) == where) blamed = c;
  }
  std::string msg = fmt::format("watchdog: no unit made progress for {} cycles (watchdog.cycles), since cycle {}",
                                cfg_[P::watchdog_cycles], last_progress);
  if (blamed) {
    msg += fmt::format("; stuck unit: {}: {}", blamed->name(), blamed->stuck_reason());
    if (best != kNever) msg += fmt::format(" (its next event is at cycle {})", best);
  }
  if (oldest >= 0) {
    const Slot& s = ctx_.slots[oldest];
    msg += fmt::format("; the ray waiting longest is {} in {} since cycle {}", ctx_.who(static_cast<SlotId>(oldest)),
                       where_name(s.where), s.since);
  }
  for (const IComponent* c : order_) {
    if (c == blamed) continue;
    const std::string r = c->stuck_reason();
    if (!r.empty()) msg += fmt::format("; {}: {}", c->name(), r);
  }
  msg += fmt::format(" (at cycle {})", now);
  throw UserError(msg);
}

void Unit::report(StatSet& st) const {
  for (const IComponent* c : order_) c->report(st);
  const CheckCounts& k = check_->counts();
  st.add("traversal.node_visits", k.nodes_visited(), "visits", "inner nodes fetched plus leaves entered");
  st.add("traversal.node_fetches", k.node_fetches, "nodes", "inner nodes fetched for their child boxes");
  st.add("traversal.leaves", k.leaves, "leaves", "leaves entered");
  st.add("traversal.box_tests", 2 * k.node_fetches, "boxes", "child boxes tested");
  st.add("traversal.tri_tests", k.tri_tests, "triangles", "triangles tested");
  st.add("traversal.tri_hits", k.tri_hits, "triangles", "triangle tests that became the new hit");
  st.add("traversal.descends", k.descends, "descends", "descents into a child");
  st.add("traversal.rays_hit", k.rays_hit, "rays", "rays that hit a triangle");
  st.add("traversal.rays_bad_status", k.rays_bad_status, "rays",
         "rays the traversal stopped early (stack overflow, bad tree): not checked at their end");
  st.add("traversal.tmask_culls", k.tmask_culls, "culls", "t-interval mask applications that removed levels");
  st.add("traversal.tmask_culled_levels", k.tmask_culled_levels, "levels", "postponed levels the t-interval mask removed");
  st.add("traversal.stack.pushes", k.stack_pushes, "entries", "stack pushes (stack method)");
  st.add("traversal.stack.pops", k.stack_pops, "entries", "stack pops (stack method)");
  st.add("traversal.stack.spill_writes", k.stack_spill_writes, "entries", "pushes past the on-chip entries, written to memory");
  st.add("traversal.stack.spill_reads", k.stack_spill_reads, "entries", "pops of spilled entries, read from memory");
  st.add("traversal.stack.max_entries", k.max_stack, "entries", "deepest stack any ray used");
  st.add_real("traversal.stack.mean_max_entries", ratio(double(k.stack_sum), double(k.rays)), "entries",
              "deepest stack of a ray, averaged over the rays");
  const char* dist[4] = {"0", "1", "2", "3+"};
  for (int i = 0; i < 4; ++i)
    st.add(std::string("backtracks.") + dist[i], k.backtracks[i], "backtracks",
           fmt::format("backtracks by {} level(s)", dist[i]));
  auto src = [&k](Source s) { return k.by_source[static_cast<int>(s)]; };
  st.add("lookups.hash", src(Source::Hash), "lookups", "targets found by a hash lookup (a D read, then a T read)");
  st.add("lookups.postponed", src(Source::Postponed), "lookups", "targets found in the postponed-node register");
  st.add("lookups.uncle", src(Source::Uncle), "lookups", "targets found through the uncle link");
  st.add("lookups.grand_uncle", src(Source::GrandUncle), "lookups", "targets found through the grand-uncle link");
  st.add("lookups.restarts", src(Source::Restart), "lookups", "targets found by a restart descent from the root");
  st.add("lookups.restart_nodes", k.restart_nodes, "nodes", "nodes fetched by restart descents");
  st.add("lookups.parent_climbs", src(Source::Parent), "lookups", "targets found by climbing parent links");
  st.add("lookups.parent_steps", k.parent_steps, "links", "parent links followed");
  st.add("lookups.stack_pops", src(Source::Stack), "lookups", "targets popped from the stack");
}

}  // namespace ts::rtl
