#pragma once
// Co-simulation of the RTL units with the cycle model (issue 18): one
// recorded workload replayed with backtrack.impl = model and = rtl, and where
// the two part, if they do: the first ray and cycle, and every statistic
// that differs.
#include <fmt/format.h>

#include <string>
#include <vector>

#include "golden/stats.h"
#include "rays/rays.h"
#include "rtl_model/model/model.h"
#include "rtl_model/source/record.h"
#include "test_rtl_util.h"
#include "test_util.h"

namespace ts::rtl::test {

/// The three configurations the co-simulation covers: the hash method with
/// the default blocks and with all blocks, and the stack baseline.
struct CosimCase {
  const char* name;
  Method method;
  uint32_t blocks;
};
inline const CosimCase kCosimCases[] = {{"hash", Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed},
                                        {"hash-all", Method::Hash, kAllBlocks},
                                        {"stack", Method::Stack, 0}};

struct CosimRun {
  nlohmann::json stats;
  std::vector<RayTiming> timings;
};

inline CosimRun cosim_replay(MemoryRaySource& src, const TraceHeader& h, const SceneView& view, const char* impl,
                             Config c = Config()) {
  CosimRun r;
  src.rewind();
  RunOptions o;
  o.ray_timings = &r.timings;
  o.scene = &view;
  c.set("backtrack.impl", nlohmann::json(impl), "test");
  r.stats = make_model("cycle", o)->run(src, h, c);
  return r;
}

/// The statistics a model run reports about the host, not the unit.
inline nlohmann::json unit_stats(nlohmann::json j) {
  for (const char* k : {"sim_seconds", "sim_cpu_seconds", "node_visits_per_second", "host"}) j.erase(k);
  j["config"].erase("backtrack");
  return j;
}

/// Empty when the two runs agree on every ray's dispatch and retire cycles
/// and every statistic; else the first ray and cycle where they part, and
/// the statistics that differ.
inline std::string cosim_parting(const CosimRun& model, const CosimRun& rtl) {
  std::string out;
  if (model.timings.size() != rtl.timings.size())
    out += fmt::format("the model retired {} rays, the RTL {}\n", model.timings.size(), rtl.timings.size());
  uint64_t first = ~0ull;
  std::size_t ray = 0;
  for (std::size_t i = 0; i < std::min(model.timings.size(), rtl.timings.size()); ++i) {
    const RayTiming& a = model.timings[i];
    const RayTiming& b = rtl.timings[i];
    uint64_t at = ~0ull;
    if (a.dispatch != b.dispatch) at = std::min(a.dispatch, b.dispatch);
    else if (a.retire != b.retire) at = std::min(a.retire, b.retire);
    if (at < first) {
      first = at;
      ray = i;
    }
  }
  if (first != ~0ull)
    out += fmt::format("they part at ray {}, cycle {}: the model dispatches it at {} and retires it at {}, the RTL at "
                       "{} and {}\n",
                       ray, first, model.timings[ray].dispatch, model.timings[ray].retire, rtl.timings[ray].dispatch,
                       rtl.timings[ray].retire);
  out += json_diff(unit_stats(model.stats), unit_stats(rtl.stats));
  return out;
}

/// Records `type` rays of `b` at w x h (camera optional) for case `c`.
inline std::unique_ptr<Workload> cosim_workload(const ts::test::Built& b, const CosimCase& c, RayType type, uint32_t w,
                                                uint32_t h, const std::string& camera = "") {
  const SceneView view = b.view();
  RayOptions ro;
  ro.width = w;
  ro.height = h;
  if (!camera.empty()) ro.camera = parse_camera(camera);
  const RayBatch batch = make_rays(type, b.scene, b.bvh, view, ro);
  auto wl = std::make_unique<Workload>();
  TraversalParams prm;
  prm.method = c.method;
  prm.blocks = c.blocks;
  prm.any_hit = type == RayType::Shadow;
  record_rays(view, batch.rays, prm, wl->source, batch.resume);
  wl->header = header_for(view, prm, ray_type_name(type), b.hash.d_entry_bits, b.hash.t_entry_bits);
  return wl;
}

}  // namespace ts::rtl::test
