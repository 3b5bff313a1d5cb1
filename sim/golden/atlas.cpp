#include "golden/atlas.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>

#include "bvh/bvh.h"
#include "core/error.h"
#include "golden/golden.h"
#include "golden/hard_cases.h"
#include "golden/stats.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "scene/scene.h"

namespace ts {

namespace {

std::vector<std::pair<std::string, AtlasCase>>& extra_cases() {
  static std::vector<std::pair<std::string, AtlasCase>> v;
  return v;
}

// Subjects of every traversal case: each method, and the hash method with each
// building block alone and all together.
std::vector<MethodConfig> atlas_configs() {
  return {{Method::Stack, 0},
          {Method::Restart, 0},
          {Method::Parent, 0},
          {Method::Hash, 0},
          {Method::Hash, kBlockUncle},
          {Method::Hash, kBlockGrandUncle},
          {Method::Hash, kBlockPostponed},
          {Method::Hash, kBlockTMask},
          {Method::Hash, kBlockResume},
          {Method::Hash, kAllBlocks}};
}

struct Subject {
  Scene scene;
  Bvh bvh;
  PerfectHash hash;
  bool have_hash = false;
  SceneView view() const {
    const HashView h = hash.view();
    return scene_view(bvh, have_hash ? &h : nullptr);
  }
  void make_hash() {
    try {
      hash = build_bvh_hash(bvh, HashOptions{});
      have_hash = true;
    } catch (const UserError&) {
      have_hash = false;
    }
  }
};

Subject from_scene(Scene s) {
  Subject sub;
  sub.scene = std::move(s);
  sub.bvh = build_bvh(sub.scene, BuildOptions{});
  sub.make_hash();
  return sub;
}

// Every config over `batch` against Embree.
void check_all(std::vector<AtlasOutcome>& out, const std::string& kase, const Subject& sub, const RayBatch& batch,
               const std::vector<RefHit>* given_ref = nullptr) {
  std::vector<RefHit> ref;
  if (given_ref) {
    ref = *given_ref;
  } else {
    EmbreeReference emb(sub.scene);
    ref = emb.trace(batch, 0);
  }
  const SceneView v = sub.view();
  for (const MethodConfig& cfg : atlas_configs()) {
    const CheckResult r = run_check(sub.scene, sub.bvh, v, batch, ref, cfg, 0);
    if (!r.refused.empty())
      out.push_back({kase, cfg.name(), "refused", r.refused});
    else if (r.mismatches)
      out.push_back({kase, cfg.name(), "wrong",
                     fmt::format("{} of {} rays differ from Embree; {}", r.mismatches, r.rays, r.examples.at(0))});
    else
      out.push_back({kase, cfg.name(), "correct", fmt::format("{} rays agree with Embree", r.rays)});
  }
}

// A batch of rays from explicit rays.
RayBatch batch_of(RayType type, std::vector<Ray> rays) {
  RayBatch b;
  b.type = type;
  b.rays = std::move(rays);
  b.width = static_cast<uint32_t>(b.rays.size());
  b.height = 1;
  b.spp = 1;
  for (std::size_t i = 0; i < b.rays.size(); ++i) b.pixel.push_back(static_cast<uint32_t>(i));
  return b;
}

Vec3 tri_centroid(const Scene& s, std::size_t i) {
  return (s.vertex(i, 0) + s.vertex(i, 1) + s.vertex(i, 2)) * (1.0f / 3.0f);
}

void depth_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  for (uint32_t d : {31u, 32u, 33u, 63u, 64u, 65u, 100u}) {
    if (opt.progress) opt.progress(fmt::format("atlas: depth {}", d));
    HardTree h = caterpillar(d);
    Subject sub;
    sub.scene = std::move(h.scene);
    sub.bvh = std::move(h.bvh);
    sub.make_hash();
    const std::string bad = validate_bvh(sub.bvh);
    if (!bad.empty()) TS_PANIC("caterpillar tree is invalid: " + bad);
    for (RayType t : {RayType::Diffuse, RayType::Shadow})
      check_all(out, fmt::format("depth/{}/{}", d, t == RayType::Shadow ? "any_hit" : "closest_hit"), sub,
                caterpillar_rays(d, t));
  }
  // Embree's own deep tree (geometric series); its depth is what Embree gives.
  if (opt.progress) opt.progress("atlas: Embree deep tree");
  Subject sub = from_scene(load_scene("deep:levels=100"));
  RayOptions ro;
  ro.width = 32;
  ro.height = 24;
  const RayBatch b = primary_rays(sub.scene, ro);
  check_all(out, fmt::format("depth/embree_deep_levels_100"), sub, b);
}

void hash_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  struct KeySet {
    std::string name;
    std::vector<uint64_t> keys;
  };
  std::vector<KeySet> sets;
  for (uint32_t l : {10u, 16u, 20u}) sets.push_back({fmt::format("hash/complete_tree_2^{}_leaves", l), complete_tree_keys(l)});
  sets.push_back({"hash/skewed_caterpillar_depth_63", caterpillar_keys(63)});
  {
    // Keys of a tree that is complete for 12 levels and then a long tail:
    // dense and skewed at once.
    std::vector<uint64_t> k = complete_tree_keys(12);
    uint64_t spine = k.back();
    for (int i = 0; i < 40; ++i) {
      k.push_back(spine * 2);
      spine = spine * 2 + 1;
      k.push_back(spine);
    }
    sets.push_back({"hash/dense_then_skewed", k});
  }
  {
    // Sparse: one in every 2^20 keys at the same level (worst case for k mod).
    std::vector<uint64_t> k;
    for (uint64_t i = 0; i < 50000; ++i) k.push_back((1ull << 40) + (i << 20));
    sets.push_back({"hash/arithmetic_progression_stride_2^20", k});
  }
  const double time_bound = 10.0;  // seconds per set: the atlas's stated bound
  for (const KeySet& ks : sets) {
    if (opt.progress) opt.progress("atlas: " + ks.name);
    std::vector<NodeRef> vals(ks.keys.size());
    for (std::size_t i = 0; i < vals.size(); ++i) vals[i] = static_cast<NodeRef>(i);
    for (HashScheme scheme : {HashScheme::Chd, HashScheme::Plain}) {
      HashOptions o;
      o.scheme = scheme;
      o.max_attempts = scheme == HashScheme::Plain ? 40 : 16;
      const std::string subject = std::string("hash_build_") + hash_scheme_name(scheme);
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const PerfectHash h = build_perfect_hash(ks.keys, vals, o);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const std::string v = verify_perfect_hash(h, ks.keys, vals);
        if (!v.empty())
          out.push_back({ks.name, subject, "wrong", v});
        else if (s > time_bound)
          out.push_back({ks.name, subject, "refused", fmt::format("took {:.1f} s, over the {:.0f} s bound", s, time_bound)});
        else
          out.push_back({ks.name, subject, "correct",
                         fmt::format("{} keys, |D|/|T| {:.3f}, {} attempt(s), {:.3f} s", ks.keys.size(), h.d_over_t(),
                                     h.attempts, s)});
      } catch (const UserError& e) {
        // The refusal reason names the attempts; keep it stable for the table
        // by cutting the per-bucket detail after the first colon.
        std::string why = e.what();
        const auto cut = why.find(" (last:");
        out.push_back({ks.name, subject, "refused", cut == std::string::npos ? why : why.substr(0, cut)});
      }
    }
  }
}

void ray_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  if (opt.progress) opt.progress("atlas: ray edge cases");
  const Subject sphere = from_scene(load_scene("tetra:subdiv=3"));
  const Aabb& bb = sphere.scene.bounds;
  const Vec3 c = bb.center();
  const float R = 2.0f * length(bb.extent());
  // Axis-parallel rays and rays with zero direction components, aimed across
  // the mesh from outside, in a small grid of offsets.
  {
    std::vector<Ray> rays;
    const Vec3 dirs[] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1},
                         {1, 1, 0}, {0, 1, -1}, {-1, 0, 1}, {1, 1, 1}};
    for (Vec3 d : dirs) {
      d = normalize(d);
      for (int i = -3; i <= 3; ++i)
        for (int j = -3; j <= 3; ++j) {
          Vec3 u = std::fabs(d.x) < 0.9f ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
          u = normalize(cross(d, u));
          const Vec3 w = cross(d, u);
          const float s = 0.15f * length(bb.extent());
          rays.push_back({c - d * R + u * (s * float(i)) + w * (s * float(j)), 0.0f, d, INFINITY});
        }
    }
    check_all(out, "rays/axis_parallel_and_zero_components", sphere, batch_of(RayType::Diffuse, rays));
  }
  // Origins on vertices and on edge midpoints, pointing inwards; origins
  // inside boxes (the centre of the mesh) pointing everywhere.
  {
    std::vector<Ray> on_v, on_e, inside;
    for (std::size_t t = 0; t < sphere.scene.triangle_count(); t += 7) {
      const Vec3 a = sphere.scene.vertex(t, 0), b2 = sphere.scene.vertex(t, 1);
      on_v.push_back({a, 0.0f, normalize(c - a), INFINITY});
      const Vec3 m = (a + b2) * 0.5f;
      on_e.push_back({m, 0.0f, normalize(c - m), INFINITY});
      inside.push_back({c, 0.0f, normalize(tri_centroid(sphere.scene, t) - c), INFINITY});
    }
    check_all(out, "rays/origin_on_vertices", sphere, batch_of(RayType::Diffuse, on_v));
    check_all(out, "rays/origin_on_edges", sphere, batch_of(RayType::Diffuse, on_e));
    check_all(out, "rays/origin_inside_boxes", sphere, batch_of(RayType::Diffuse, inside));
  }
  // Grazing rays: tangent to the mesh's bounding sphere and just inside it.
  {
    std::vector<Ray> rays;
    const float r = 0.5f * bb.extent().x;
    for (int i = 0; i < 64; ++i) {
      const float a = 6.2831853f * float(i) / 64.0f;
      const float rr = r * (0.97f + 0.001f * float(i % 8));
      const Vec3 o = c + Vec3{std::cos(a) * rr, std::sin(a) * rr, -R};
      rays.push_back({o, 0.0f, {0, 0, 1}, INFINITY});
    }
    check_all(out, "rays/grazing", sphere, batch_of(RayType::Diffuse, rays));
  }
  // tmax of zero (nothing can be hit) and of infinity.
  {
    std::vector<Ray> zero, inf;
    for (std::size_t t = 0; t < sphere.scene.triangle_count(); t += 11) {
      const Vec3 p = tri_centroid(sphere.scene, t);
      const Vec3 o = c + normalize(p - c) * R;
      zero.push_back({o, 0.0f, normalize(p - o), 0.0f});
      inf.push_back({o, 0.0f, normalize(p - o), INFINITY});
    }
    check_all(out, "rays/tmax_zero", sphere, batch_of(RayType::Diffuse, zero));
    check_all(out, "rays/tmax_infinity", sphere, batch_of(RayType::Diffuse, inf));
    check_all(out, "rays/tmax_zero_any_hit", sphere, batch_of(RayType::Shadow, zero));
  }
  // Scenes scaled from 1e-6 to 1e6.
  for (float scale : {1e-6f, 1e-3f, 1e3f, 1e6f}) {
    if (opt.progress) opt.progress(fmt::format("atlas: scale {:g}", scale));
    Scene s = load_scene("default");
    for (Vec3& p : s.positions) p = p * scale;
    if (s.camera) {
      s.camera->eye = s.camera->eye * scale;
      s.camera->target = s.camera->target * scale;
    }
    finalize_scene(s);
    const Subject sub = from_scene(std::move(s));
    RayOptions ro;
    ro.width = 48;
    ro.height = 36;
    const SceneView v = sub.view();
    for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse})
      check_all(out, fmt::format("rays/scene_scaled_{:g}/{}", scale, ray_type_name(t)), sub,
                make_rays(t, sub.scene, sub.bvh, v, ro));
  }
}

void door_cases(std::vector<AtlasOutcome>& out) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = INFINITY;
  struct R {
    const char* name;
    Ray ray;
  };
  const R rays[] = {{"input/ray_origin_nan", {{nan, 0, 0}, 0, {1, 0, 0}, inf}},
                    {"input/ray_origin_infinite", {{inf, 0, 0}, 0, {1, 0, 0}, inf}},
                    {"input/ray_direction_nan", {{0, 0, 0}, 0, {0, nan, 1}, inf}},
                    {"input/ray_direction_infinite", {{0, 0, 0}, 0, {0, -inf, 1}, inf}},
                    {"input/ray_direction_zero", {{0, 0, 0}, 0, {0, 0, 0}, inf}},
                    {"input/ray_tmax_nan", {{0, 0, 0}, 0, {1, 0, 0}, nan}}};
  for (const R& r : rays) {
    const std::string why = ray_refusal(r.ray);
    out.push_back({r.name, "door", why.empty() ? "wrong" : "refused", why.empty() ? "accepted a bad ray" : why});
  }
  for (const char* what : {"nan", "inf"}) {
    Scene s;
    s.name = fmt::format("{}-vertex", what);
    s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
    s.positions[4].y = what[0] == 'n' ? nan : inf;
    finalize_scene(s);
    const bool ok = s.triangle_count() == 1 && s.dropped_nonfinite == 1;
    out.push_back({fmt::format("input/vertex_{}", what), "door", ok ? "refused" : "wrong",
                   ok ? "the triangle with a non-finite vertex is dropped and counted"
                      : fmt::format("{} triangles left, {} dropped", s.triangle_count(), s.dropped_nonfinite)});
  }
}

void watertight_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  if (opt.progress) opt.progress("atlas: watertightness");
  for (const char* spec : {"tetra:subdiv=0", "tetra:subdiv=4"}) {
    const Subject sub = from_scene(load_scene(spec));
    const Vec3 c = sub.scene.bounds.center();
    const float R = 3.0f * length(sub.scene.bounds.extent());
    std::vector<Ray> edges, verts;
    for (std::size_t t = 0; t < sub.scene.triangle_count(); ++t)
      for (int k = 0; k < 3; ++k) {
        const Vec3 a = sub.scene.vertex(t, k), b = sub.scene.vertex(t, (k + 1) % 3);
        for (float f : {0.5f, 0.25f}) {
          const Vec3 p = a + (b - a) * f;
          const Vec3 o = c + normalize(p - c) * R;
          edges.push_back({o, 0.0f, normalize(p - o), INFINITY});
        }
        const Vec3 o = c + normalize(a - c) * R;
        verts.push_back({o, 0.0f, normalize(a - o), INFINITY});
      }
    for (auto* set : {&edges, &verts}) {
      const std::string kase = fmt::format("watertight/{}/{}", spec, set == &edges ? "shared_edges" : "shared_vertices");
      const RayBatch batch = batch_of(RayType::Diffuse, *set);
      const SceneView v = sub.view();
      for (const MethodConfig& cfg : atlas_configs()) {
        const std::string refused = method_refusal(cfg.method, sub.bvh.depth, sub.have_hash);
        if (!refused.empty()) {
          out.push_back({kase, cfg.name(), "refused", refused});
          continue;
        }
        uint64_t cracks = 0;
        for (std::size_t i = 0; i < batch.rays.size(); ++i) {
          NullHooks none;
          if (!trace_one(v, batch, i, cfg, none).hit()) ++cracks;
        }
        if (cracks)
          out.push_back({kase, cfg.name(), "wrong", fmt::format("{} of {} rays fell through a crack", cracks, batch.rays.size())});
        else
          out.push_back({kase, cfg.name(), "correct", fmt::format("all {} rays hit", batch.rays.size())});
      }
    }
  }
}

// Flat axis-aligned plates seen from afar, as CAD assemblies have them
// (2CylinderEngine.glb): rays from the scene's camera aimed just inside
// every rim, where no neighbour shares the edge. The float edge functions
// round by about 1e-7 of the distance there, more than the ray is inside
// the rim, so a test that trusts their sign lets such rays through to the
// plate behind. Plain plates, and with exact duplicates and partly
// overlapping coplanar faces (the check's exact tie rules). Then the
// camera's own primary rays.
void plates_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  for (const char* spec : {"plates", "plates:dup=1,overlap=1"}) {
    if (opt.progress) opt.progress(fmt::format("atlas: {}", spec));
    const Subject sub = from_scene(load_scene(spec));
    const Vec3 eye = sub.scene.camera->eye;
    std::vector<Ray> rims;
    for (std::size_t t = 0; t < sub.scene.triangle_count(); ++t) {
      const Vec3 c = tri_centroid(sub.scene, t);
      for (int k = 0; k < 3; ++k) {
        const Vec3 a = sub.scene.vertex(t, k), b = sub.scene.vertex(t, (k + 1) % 3);
        const Vec3 m = a + (b - a) * 0.37f;
        for (float f : {1e-4f, 1e-5f}) rims.push_back({eye, 0.0f, normalize(m + (c - m) * f - eye), INFINITY});
      }
    }
    check_all(out, fmt::format("plates/{}/rays_just_inside_rims", spec), sub, batch_of(RayType::Primary, rims));
    RayOptions ro;
    ro.width = 128;
    ro.height = 96;
    const SceneView v = sub.view();
    check_all(out, fmt::format("plates/{}/primary_128x96", spec), sub, make_rays(RayType::Primary, sub.scene, sub.bvh, v, ro));
  }
}

void secondary_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  std::vector<std::string> specs = {"default", "hairball"};
  if (opt.shared_scenes)
    for (const char* f : {"bunny.glb", "armadillo.glb", "buddha.glb", "conference.glb", "sponza.glb", "dragon_res2.glb",
                          "dragon.glb", "bunny.obj"}) {
      const std::string p = opt.shared_dir + "/" + f;
      if (std::filesystem::exists(p)) specs.push_back(p);
    }
  for (const std::string& spec : specs) {
    if (opt.progress) opt.progress("atlas: secondary rays on " + spec);
    const Subject sub = from_scene(load_scene(spec));
    const SceneView v = sub.view();
    RayOptions ro;
    ro.width = 64;
    ro.height = 48;
    const std::string name = std::filesystem::path(spec).filename().string();
    for (RayType t : {RayType::Shadow, RayType::Diffuse}) {
      const RayBatch batch = make_rays(t, sub.scene, sub.bvh, v, ro);
      const std::string kase = fmt::format("secondary_no_self_hit/{}/{}", name, ray_type_name(t));
      for (const MethodConfig& cfg : atlas_configs()) {
        const std::string refused = method_refusal(cfg.method, sub.bvh.depth, sub.have_hash);
        if (!refused.empty()) {
          out.push_back({kase, cfg.name(), "refused", refused});
          continue;
        }
        uint64_t self = 0;
        for (std::size_t i = 0; i < batch.rays.size(); ++i) {
          NullHooks none;
          // Closest hit even for shadow rays here: an any-hit ray may stop at
          // any triangle, so the self-hit question is asked of the nearest.
          const MethodConfig& c = cfg;
          const Hit h = [&] {
            TraversalParams p;
            p.method = c.method;
            p.blocks = c.blocks;
            p.any_hit = false;
            const ResumePoint* start =
                (c.method == Method::Hash && (c.blocks & kBlockResume)) ? &batch.resume[i] : nullptr;
            return traverse(v, batch.rays[i], p, none, start);
          }();
          if (h.hit() && h.prim == batch.origin_prim[i]) ++self;
        }
        if (self)
          out.push_back({kase, cfg.name(), "wrong", fmt::format("{} of {} rays re-hit their own triangle", self, batch.rays.size())});
        else
          out.push_back({kase, cfg.name(), "correct", fmt::format("none of {} rays re-hit its own triangle", batch.rays.size())});
      }
    }
  }
}

void tmax_shrink_and_tmask_cases(std::vector<AtlasOutcome>& out, const AtlasOptions& opt) {
  std::vector<std::string> specs = {"default", "hairball"};
  const std::string conf = opt.shared_dir + "/conference.glb";
  if (opt.shared_scenes && std::filesystem::exists(conf)) specs.push_back(conf);
  for (const std::string& spec : specs) {
    if (opt.progress) opt.progress("atlas: tmax shrink and tmask on " + spec);
    const Subject sub = from_scene(load_scene(spec));
    const SceneView v = sub.view();
    RayOptions ro;
    ro.width = 64;
    ro.height = 48;
    const std::string name = std::filesystem::path(spec).filename().string();
    const RayBatch batch = make_rays(RayType::Diffuse, sub.scene, sub.bvh, v, ro);
    // restart and parent re-walk the tree after tmax shrank: same answers as Embree.
    EmbreeReference emb(sub.scene);
    const auto ref = emb.trace(batch, 0);
    for (Method m : {Method::Restart, Method::Parent}) {
      const CheckResult r = run_check(sub.scene, sub.bvh, v, batch, ref, {m, 0}, 0);
      const std::string kase = fmt::format("tmax_shrinks_after_hit/{}", name);
      if (!r.refused.empty())
        out.push_back({kase, method_name(m), "refused", r.refused});
      else if (r.mismatches)
        out.push_back({kase, method_name(m), "wrong", r.examples.at(0)});
      else
        out.push_back({kase, method_name(m), "correct", fmt::format("{} closest-hit rays agree with Embree", r.rays)});
    }
    // tmask changes only the work: results identical to the hash method without it.
    for (uint32_t base : {0u, kBlockUncle | kBlockGrandUncle | kBlockPostponed}) {
      uint64_t differ = 0, saved = 0;
      for (std::size_t i = 0; i < batch.rays.size(); ++i) {
        CountingHooks a, b;
        const Hit ha = trace_one(v, batch, i, {Method::Hash, base}, a);
        const Hit hb = trace_one(v, batch, i, {Method::Hash, base | kBlockTMask}, b);
        if (ha.prim != hb.prim || ha.t != hb.t) ++differ;
        saved += a.c.nodes_visited() - b.c.nodes_visited();
      }
      const std::string subject = MethodConfig{Method::Hash, base | kBlockTMask}.name();
      const std::string kase = fmt::format("tmask_never_changes_a_result/{}", name);
      if (differ)
        out.push_back({kase, subject, "wrong", fmt::format("{} of {} results changed", differ, batch.rays.size())});
      else
        out.push_back({kase, subject, "correct",
                       fmt::format("{} results unchanged, {} node visits saved", batch.rays.size(), saved)});
    }
  }
}

}  // namespace

void register_atlas_case(const std::string& name, AtlasCase fn) { extra_cases().push_back({name, std::move(fn)}); }

std::vector<AtlasOutcome> run_atlas(const AtlasOptions& opt) {
  std::vector<AtlasOutcome> out;
  depth_cases(out, opt);
  hash_cases(out, opt);
  ray_cases(out, opt);
  door_cases(out);
  watertight_cases(out, opt);
  plates_cases(out, opt);
  secondary_cases(out, opt);
  tmax_shrink_and_tmask_cases(out, opt);
  for (auto& [name, fn] : extra_cases()) {
    if (opt.progress) opt.progress("atlas: " + name);
    fn(out);
  }
  return out;
}

nlohmann::json atlas_to_json(const std::vector<AtlasOutcome>& rows) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : rows)
    j.push_back({{"case", r.kase}, {"subject", r.subject}, {"outcome", r.outcome}, {"detail", r.detail}});
  return j;
}

std::vector<std::string> atlas_diff(const std::vector<AtlasOutcome>& rows, const nlohmann::json& expected) {
  std::map<std::pair<std::string, std::string>, std::pair<std::string, std::string>> want;
  for (const auto& e : expected)
    want[{e.at("case").get<std::string>(), e.at("subject").get<std::string>()}] = {e.at("outcome").get<std::string>(),
                                                                                    e.at("detail").get<std::string>()};
  std::vector<std::string> diffs;
  for (const auto& r : rows) {
    if (r.outcome == "wrong") diffs.push_back(fmt::format("{} / {}: WRONG: {}", r.kase, r.subject, r.detail));
    auto it = want.find({r.kase, r.subject});
    if (it == want.end()) {
      diffs.push_back(fmt::format("{} / {}: new row ({}), not in the expected table", r.kase, r.subject, r.outcome));
      continue;
    }
    if (it->second.first != r.outcome)
      diffs.push_back(fmt::format("{} / {}: outcome {} but the table says {}", r.kase, r.subject, r.outcome, it->second.first));
    else if (r.outcome == "refused" && it->second.second != r.detail)
      diffs.push_back(fmt::format("{} / {}: refusal changed: '{}' but the table says '{}'", r.kase, r.subject, r.detail,
                                  it->second.second));
    want.erase(it);
  }
  for (const auto& [k, v] : want) diffs.push_back(fmt::format("{} / {}: in the expected table but not run", k.first, k.second));
  return diffs;
}

}  // namespace ts
