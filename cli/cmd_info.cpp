// trailsim info SCENE: the scene, its BVH, its perfect hash map and its named
// camera views (rays/views.h), with depth maps of the views on request.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "bvh/bvh.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/heatmap.h"
#include "core/error.h"
#include "rays/views.h"

namespace ts {
namespace {

nlohmann::json views_json(const SceneViews& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const View& x : v.views) {
    const Camera& c = x.camera;
    a.push_back({{"name", x.name},
                 {"camera", {c.eye.x, c.eye.y, c.eye.z, c.target.x, c.target.y, c.target.z, c.up.x, c.up.y, c.up.z,
                             c.fov_y_deg}},
                 {"inside", x.inside},
                 {"source", x.source},
                 {"description", x.description}});
  }
  return a;
}

/// What a view's primary rays see: the share that hit, and the hit distances.
struct ViewLook {
  std::size_t rays = 0, hits = 0;
  float depth_min = 0, depth_median = 0, depth_max = 0;
};

/// Traces one primary ray per pixel of view `v` (the traversal core, stack
/// method: all methods agree) and writes its depth (hit distance) and facing
/// (|cos| between ray and triangle normal) to DIR/NAME.exr with the raw copy
/// the analysis package previews; a miss is NaN in both.
ViewLook write_view_map(const Prepared& p, const View& v, uint32_t w, uint32_t h, const std::string& dir) {
  RayOptions opt;
  opt.width = w;
  opt.height = h;
  opt.camera = v.camera;
  const RayBatch batch = primary_rays(p.scene, opt);
  const SceneView sv = p.view();
  HeatMap m(w, h, {"depth", "facing"}, {"hit distance in scene units", "|cos| of ray and surface normal"});
  std::fill(m.data.begin(), m.data.end(), NAN);
  TraversalParams prm;
  prm.method = Method::Stack;
  ViewLook look;
  std::vector<float> depths;
  for (std::size_t i = 0; i < batch.rays.size(); ++i) {
    NullHooks none;
    const Ray& r = batch.rays[i];
    const Hit hit = traverse(sv, r, prm, none);
    ++look.rays;
    if (!hit.hit()) continue;
    ++look.hits;
    depths.push_back(hit.t);
    const Vec3 n = cross(p.scene.vertex(hit.prim, 1) - p.scene.vertex(hit.prim, 0),
                         p.scene.vertex(hit.prim, 2) - p.scene.vertex(hit.prim, 0));
    const float nl = length(n);
    const std::size_t at = std::size_t(batch.pixel[i]) * 2;
    m.data[at] = hit.t;
    m.data[at + 1] = nl > 0 ? std::fabs(dot(n, r.dir)) / nl : 0.0f;
  }
  if (!depths.empty()) {
    std::sort(depths.begin(), depths.end());
    look.depth_min = depths.front();
    look.depth_median = depths[depths.size() / 2];
    look.depth_max = depths.back();
  }
  std::string file = v.name;
  std::replace(file.begin(), file.end(), ':', '_');
  write_heatmap(m, (std::filesystem::path(dir) / (file + ".exr")).string());
  return look;
}

}  // namespace

void register_info(CLI::App& app) {
  struct Args {
    BuildArgs build;
    bool json = false;
    bool validate = false;
    std::string view_maps;
    std::vector<std::string> map_cameras;
    uint32_t map_width = 160, map_height = 120;
  };
  auto args = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("info", "Load a scene, build its BVH and hash map, and describe them");
  add_build_options(cmd, args->build);
  cmd->add_flag("--json", args->json, "print one JSON object instead of text");
  cmd->add_flag("--validate", args->validate, "also check every BVH invariant (slower)");
  cmd->add_option("--view-maps", args->view_maps,
                  "write a depth and facing map of every view to DIR/VIEW.exr (with VIEW.exr.f32 for "
                  "`python -m trailsim_analysis heatmap`), to see what each view looks at");
  cmd->add_option("--map-camera", args->map_cameras,
                  "with --view-maps, also map this camera, given as NAME=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov (repeatable): "
                  "to try a view before adding it")
      ->take_all();
  cmd->add_option("--map-width", args->map_width, "width of the view maps in pixels")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  cmd->add_option("--map-height", args->map_height, "height of the view maps in pixels")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  cmd->callback([args]() {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!args->view_maps.empty() && !fs::is_directory(args->view_maps, ec))
      throw UserError(fmt::format("--view-maps {}: no such folder", args->view_maps));
    if (args->view_maps.empty() && !args->map_cameras.empty()) throw UserError("--map-camera needs --view-maps DIR");
    std::vector<View> tried;
    for (const std::string& s : args->map_cameras) {
      const std::size_t eq = s.find('=');
      if (eq == std::string::npos || eq == 0 || !is_view_name(s.substr(0, eq)) || s.find('/') != std::string::npos)
        throw UserError(fmt::format("--map-camera {}: wants NAME=ex,ey,ez,tx,ty,tz,ux,uy,uz,fov", s));
      View v;
      v.name = s.substr(0, eq);
      v.camera = parse_camera(s.substr(eq + 1));
      v.source = "option";
      tried.push_back(v);
    }
    Prepared p = prepare(args->build, !args->json);
    nlohmann::json j = describe(p);
    const SceneViews views = scene_views(p.scene);
    j["views"] = views_json(views);
    j["curated_views"] = {{"for", views.curated_for.empty() ? nlohmann::json() : nlohmann::json(views.curated_for)},
                          {"refused", views.curated_refused}};
    if (!args->view_maps.empty()) {
      nlohmann::json maps = nlohmann::json::array();
      std::vector<View> mapped = views.views;
      for (const View& t : tried) {
        for (const View& m : mapped)
          if (m.name == t.name)
            throw UserError(fmt::format("--map-camera {}: the scene has a view of that name; pick another", t.name));
        mapped.push_back(t);
      }
      for (const View& v : mapped) {
        const ViewLook l = write_view_map(p, v, args->map_width, args->map_height, args->view_maps);
        maps.push_back({{"name", v.name},
                        {"rays", l.rays},
                        {"hit_fraction", l.rays ? double(l.hits) / double(l.rays) : 0.0},
                        {"depth_min", l.depth_min},
                        {"depth_median", l.depth_median},
                        {"depth_max", l.depth_max}});
      }
      j["view_maps"] = {{"folder", args->view_maps}, {"width", args->map_width}, {"height", args->map_height},
                        {"views", maps}};
    }
    if (args->validate) {
      const std::string bad = validate_bvh(p.bvh);
      j["bvh"]["valid"] = bad.empty();
      if (!bad.empty()) j["bvh"]["invalid_reason"] = bad;
    }
    if (args->json) {
      std::cout << j.dump(2) << "\n";
    } else {
      const auto& s = j["scene"];
      const auto& b = j["bvh"];
      std::cout << fmt::format("scene      {} ({}), {} triangles\n", s["name"].get<std::string>(),
                               s["source"].get<std::string>(), s["triangles"].get<size_t>());
      std::cout << fmt::format("bounds     {} .. {}\n", s["bounds"]["min"].dump(), s["bounds"]["max"].dump());
      std::cout << fmt::format("bvh        {} nodes ({} inner, {} leaves), depth {}, {:.3f} s\n",
                               b["nodes"].get<size_t>(), b["inner_nodes"].get<size_t>(), b["leaves"].get<size_t>(),
                               b["depth"].get<unsigned>(), b["build_seconds"].get<double>());
      if (p.hash) {
        const auto& h = j["hash"];
        std::cout << fmt::format(
            "hash       {} keys, |T| {}, |D| {} (|D|/|T| {:.3f}), {:.1f} bits/key, {} attempt(s), {:.3f} s, {}\n",
            h["keys"].get<size_t>(), h["table_size"].get<size_t>(), h["displacement_size"].get<size_t>(),
            h["d_over_t"].get<double>(), h["bits_per_key"].get<double>(), h["attempts"].get<unsigned>(),
            h["build_seconds"].get<double>(), h["verified"].get<bool>() ? "verified" : "NOT verified");
      } else {
        std::cout << "hash       none: " << p.hash_error << "\n";
      }
      std::cout << "views      "
                << (views.curated_for.empty() ? "generic" : "generic and curated for " + views.curated_for)
                << (views.curated_refused.empty() ? "" : "; no curated views: " + views.curated_refused) << "\n";
      for (const View& v : views.views) {
        const Camera& c = v.camera;
        std::cout << fmt::format("  {:<14} {:<7} {:<7} {},{},{},{},{},{},{},{},{},{}\n", v.name, v.source,
                                 v.inside ? "inside" : "outside", c.eye.x, c.eye.y, c.eye.z, c.target.x, c.target.y,
                                 c.target.z, c.up.x, c.up.y, c.up.z, c.fov_y_deg);
        std::cout << fmt::format("  {:<14} {}\n", "", v.description);
      }
      if (j.contains("view_maps"))
        for (const auto& m : j["view_maps"]["views"])
          std::cout << fmt::format("view map   {:<14} {:5.1f}% of rays hit, depth {:.4g} .. {:.4g} (median {:.4g})\n",
                                   m["name"].get<std::string>(), 100.0 * m["hit_fraction"].get<double>(),
                                   m["depth_min"].get<float>(), m["depth_max"].get<float>(),
                                   m["depth_median"].get<float>());
      if (args->validate)
        std::cout << "validate   " << (j["bvh"]["valid"].get<bool>() ? std::string("all invariants hold")
                                                                      : j["bvh"]["invalid_reason"].get<std::string>())
                  << "\n";
    }
    if (args->validate && !j["bvh"]["valid"].get<bool>()) throw UserError("BVH invariant violated");
  });
}

}  // namespace ts
