#pragma once
// The traversal unit: every component wired together, the clock loop with
// fast-forwarding over cycles in which nothing can change, and the watchdog.
//
//   source -> dispatcher -> node_fetch -> box_test --------------> dispatcher
//                               |                                    ^
//                               +-> leaf_sequencer -> tri_fetch -> tri_test
//             dispatcher -> backtrack --(hash)--> hash_lookup --> dispatcher
//                              +--(done, walks)----------------> dispatcher
//   every fetch, walk, lookup and spill goes through the memory system.
//
// Each cycle the components operate in the order above (which only decides
// who wins a shared cache port: every hand-off is registered). Without
// sim.fast_forward every component operates in every cycle: the reference.
// With it, only components whose next event is due operate, and the loop
// jumps to the earliest next event of any; a component's next event is what
// its next_event_cycle() said after it last operated, lowered by the
// wake-ups of the queues it consumes from or produces into (and of the
// memory system). Both give the same cycles and stats (a test checks).
#include <functional>
#include <memory>
#include <vector>

#include "core/traverse.h"
#include "rtl_model/check/functional_check.h"
#include "rtl_model/common/queue.h"
#include "rtl_model/config/config.h"
#include "rtl_model/source/ray_source.h"
#include "rtl_model/unit/context.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

class IDispatcher;
class IMemory;
class StatSet;
class Dispatcher;
class NodeFetch;
class BoxTest;
class LeafSequencer;
class TriFetch;
class TriTest;
class BacktrackUnit;
class HashLookup;
class MemorySystem;

struct RunOptions {
  /// Called on the simulating thread about every progress_every_s seconds:
  /// rays retired, rays in the source (0 unknown), host seconds so far.
  std::function<void(uint64_t done, uint64_t total, double seconds)> progress;
  double progress_every_s = 2.0;
  /// When set, filled with every ray's dispatch and retire cycles (index:
  /// the ray's place in the source).
  std::vector<RayTiming>* ray_timings = nullptr;
  /// When set, called once before the first cycle with the unit's memory
  /// system and address map (the sampled model warms the caches there).
  std::function<void(MemorySystem&, const AddressMap&)> before_run;
  /// The scene the trace was taken on (its node and hash arrays), for
  /// backtrack.impl = rtl: the RTL units compute from node contents and read
  /// the hash tables, which a trace does not hold. Not needed otherwise.
  const SceneView* scene = nullptr;
};

class Unit {
 public:
  /// `scene`: see RunOptions::scene (backtrack.impl = rtl needs it).
  Unit(const Config& cfg, const TraceInfo& trace, const RegisterWidths& widths, RaySource& source,
       const SceneView* scene = nullptr);
  ~Unit();
  Unit(const Unit&) = delete;
  Unit& operator=(const Unit&) = delete;

  /// Runs every ray of the source to its end and returns the cycles taken
  /// (the last retire's cycle + 1). Throws UserError when the functional
  /// check finds a difference or the watchdog finds no progress for
  /// watchdog.cycles cycles (naming the stuck unit, why, and the ray).
  uint64_t run(const RunOptions& opt = {});

  /// Every component's statistics and the check's counts.
  void report(StatSet& stats) const;
  const CheckCounts& counts() const { return check_->counts(); }
  /// Cycles the loop operated the components in (the rest were skipped).
  uint64_t cycles_operated() const { return operated_; }
  const AddressMap& address_map() const { return amap_; }

 private:
  [[noreturn]] void watchdog(uint64_t last_progress, uint64_t now) const;

  Config cfg_;
  TraceInfo trace_;
  AddressMap amap_;
  UnitContext ctx_;
  Queue<SlotId> returns_;
  RaySource& source_;
  std::unique_ptr<FunctionalCheck> check_;
  std::unique_ptr<IMemory> memory_;
  std::vector<std::unique_ptr<IComponent>> owned_;
  IDispatcher* dispatcher_ = nullptr;
  // The same components by their concrete (final) types: the clock loop
  // calls them directly rather than through the interface.
  Dispatcher* disp_ = nullptr;
  NodeFetch* fetch_ = nullptr;
  BoxTest* box_ = nullptr;
  LeafSequencer* leaf_ = nullptr;
  TriFetch* tri_fetch_ = nullptr;
  TriTest* tri_test_ = nullptr;
  BacktrackUnit* backtrack_ = nullptr;
  HashLookup* hash_ = nullptr;
  MemorySystem* mem_ = nullptr;
  /// backtrack.impl = rtl: the backtrack and hash units are the Verilated
  /// RTL, clocked in every cycle (the loop ticks; the C++ units above that
  /// the fast-forward loop calls directly are then null).
  bool rtl_ = false;
  std::vector<IComponent*> order_;  ///< operate order; memory last
  /// Each component's next event. With fast-forwarding only components whose
  /// entry is due operate; queues and the memory system lower the entries of
  /// the units they hand work to (wake-ups), so none is left out.
  std::vector<uint64_t> next_;
  uint64_t operated_ = 0;
};

}  // namespace ts::rtl
