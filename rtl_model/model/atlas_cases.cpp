#include "rtl_model/model/atlas_cases.h"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "core/error.h"
#include "golden/atlas.h"
#include "golden/golden.h"
#include "golden/stats.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "rtl_model/model/model.h"
#include "rtl_model/model/sampled_model.h"
#include "rtl_model/source/record.h"
#include "scene/scene.h"

namespace ts::rtl {

namespace {

struct Built {
  Scene scene;
  Bvh bvh;
  PerfectHash hash;
  bool have_hash = false;
  SceneView view() const {
    const HashView h = hash.view();
    return scene_view(bvh, have_hash ? &h : nullptr);
  }
};

Built build(const std::string& spec) {
  Built b;
  b.scene = load_scene(spec);
  b.bvh = build_bvh(b.scene, BuildOptions{});
  try {
    b.hash = build_bvh_hash(b.bvh, HashOptions{});
    b.have_hash = true;
  } catch (const UserError&) {
  }
  return b;
}

const MethodConfig kConfigs[] = {{Method::Stack, 0},
                                 {Method::Restart, 0},
                                 {Method::Parent, 0},
                                 {Method::Hash, 0},
                                 {Method::Hash, kBlockUncle | kBlockGrandUncle | kBlockPostponed}};

// Rays of `type` recorded with `cfg` into `src`; the header as a capture writes it.
TraceHeader record(const Built& b, const MethodConfig& cfg, RayType type, uint32_t w, uint32_t h,
                   MemoryRaySource& src) {
  const SceneView v = b.view();
  RayOptions ro;
  ro.width = w;
  ro.height = h;
  const RayBatch batch = make_rays(type, b.scene, b.bvh, v, ro);
  TraversalParams prm;
  prm.method = cfg.method;
  prm.blocks = cfg.blocks;
  prm.any_hit = type == RayType::Shadow;
  record_rays(v, batch.rays, prm, src);
  return header_for(v, prm, type == RayType::Primary ? "primary" : type == RayType::Shadow ? "shadow" : "diffuse",
                    b.hash.d_entry_bits, b.hash.t_entry_bits);
}

// The model's own refusals are UserErrors; a functional-check difference or
// a stuck unit is a model bug and reads "wrong".
bool is_model_bug(const std::string& why) {
  return why.find("trace check failed") != std::string::npos || why.find("stuck") != std::string::npos ||
         why.find("watchdog") != std::string::npos;
}

// Registers 32 bits wide (trail and key) against trees of depth 31, 32 and
// 33: the model must refuse exactly the trees whose trail or key does not
// fit, in every model, and replay the others with counts equal to the trace.
void register_width_cases(std::vector<AtlasOutcome>& out) {
  Config cfg;
  cfg.set("registers.trail_bits", nlohmann::json(32), "atlas");
  cfg.set("registers.key_bits", nlohmann::json(32), "atlas");
  for (uint32_t depth : {31u, 32u, 33u}) {
    const Built b = build(fmt::format("deep:levels={}", depth));
    const std::string kase = fmt::format("model/registers_32_bit/depth_{}", depth);
    for (const MethodConfig& mc : kConfigs) {
      const std::string core = method_refusal(mc.method, b.bvh.depth, b.have_hash);
      MemoryRaySource src;
      TraceHeader h;
      if (core.empty()) h = record(b, mc, RayType::Primary, 16, 16, src);
      uint64_t trace_visits = 0;
      if (core.empty()) {
        RayRecord rec;
        std::vector<Event> ev;
        while (src.next(rec, ev))
          for (uint32_t i = 0; i < rec.event_count; ++i)
            trace_visits += ev[i].kind == static_cast<uint8_t>(EventKind::NodeFetch) ||
                            ev[i].kind == static_cast<uint8_t>(EventKind::Leaf);
      }
      for (const char* model : {"functional", "cycle", "sampled"}) {
        const std::string subject = fmt::format("{}/{}", model, mc.name());
        if (!core.empty()) {
          out.push_back({kase, subject, "refused", "no trace: " + core});
          continue;
        }
        try {
          src.rewind();
          const nlohmann::json j = make_model(model)->run(src, h, cfg);
          if (std::string(model) == "sampled") {
            const double cpr = j.at("cycles_per_ray").get<double>();
            if (j.at("rays").get<uint64_t>() != src.size() || !std::isfinite(cpr) || cpr <= 0) {
              out.push_back({kase, subject, "wrong",
                             fmt::format("{} cycles/ray over {} rays; the trace holds {}", cpr, j.at("rays").dump(),
                                         src.size())});
              continue;
            }
            out.push_back({kase, subject, "correct",
                           fmt::format("{:.1f} cycles/ray, {} of {} rays in detail", j.at("cycles_per_ray").get<double>(),
                                       j.at("rays_detailed").get<uint64_t>(), j.at("rays").get<uint64_t>())});
            continue;
          }
          const uint64_t visits = j.at("traversal").at("node_visits").get<uint64_t>();
          if (visits != trace_visits)
            out.push_back({kase, subject, "wrong",
                           fmt::format("{} node visits replayed, the trace holds {}", visits, trace_visits)});
          else
            out.push_back({kase, subject, "correct",
                           fmt::format("{} node visits as in the trace, {} cycles", visits, j.at("cycles").dump())});
        } catch (const UserError& e) {
          out.push_back({kase, subject, is_model_bug(e.what()) ? "wrong" : "refused", e.what()});
        }
      }
    }
  }
}

// The sampled model on heavy-tailed work: its 95% interval must hold the
// cycle model's answer, or it must say its sample is too small.
void sampled_tail_cases(std::vector<AtlasOutcome>& out) {
  struct Case {
    const char* spec;
    const char* name;
    RayType type;
    uint32_t w, h;
  };
  const Case cases[] = {{"hairball", "hairball_diffuse", RayType::Diffuse, 256, 192},
                        {"deep:levels=60", "deep_60_primary", RayType::Primary, 128, 96}};
  for (const Case& c : cases) {
    const Built b = build(c.spec);
    const std::string kase = fmt::format("model/sampled_interval/{}", c.name);
    for (const MethodConfig& mc : {kConfigs[0], kConfigs[4]}) {
      const std::string core = method_refusal(mc.method, b.bvh.depth, b.have_hash);
      const std::string subject = "sampled/" + mc.name();
      if (!core.empty()) {
        out.push_back({kase, subject, "refused", "no trace: " + core});
        continue;
      }
      MemoryRaySource src;
      const TraceHeader h = record(b, mc, c.type, c.w, c.h, src);
      try {
        const double truth = make_model("cycle")->run(src, h, Config()).at("cycles_per_ray").get<double>();
        src.rewind();
        SampleOptions so;
        so.units = 8;
        so.unit_rays = 128;
        const nlohmann::json s = SampledModel(RunOptions{}, so).run(src, h, Config());
        const double lo = s.at("interval")[0].get<double>(), hi = s.at("interval")[1].get<double>();
        const double est = s.at("cycles_per_ray").get<double>();
        const std::string note = s.value("note", "");
        const std::string what = fmt::format("{:.2f} cycles/ray, 95% [{:.2f}, {:.2f}], cycle model {:.2f} ({:+.1f}%), "
                                             "{} units, {} of {} rays in detail",
                                             est, lo, hi, truth, 100.0 * (est / truth - 1), s.at("units").dump(),
                                             s.at("rays_detailed").dump(), s.at("rays").dump());
        if (lo <= truth && truth <= hi)
          out.push_back({kase, subject, "correct", what});
        else if (note.find("small sample") != std::string::npos)
          out.push_back({kase, subject, "refused", "sample too small: " + note + "; " + what});
        else
          out.push_back({kase, subject, "wrong", "the interval misses the cycle model: " + what});
      } catch (const UserError& e) {
        out.push_back({kase, subject, is_model_bug(e.what()) ? "wrong" : "refused", e.what()});
      }
    }
  }
}

}  // namespace

void register_model_atlas_cases() {
  static const bool once = [] {
    register_atlas_case("unit models: 32-bit registers", register_width_cases);
    register_atlas_case("unit models: sampled interval on heavy tails", sampled_tail_cases);
    return true;
  }();
  (void)once;
}

}  // namespace ts::rtl
