#include "cli/common.h"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "rays/views.h"

namespace ts {

void add_build_options(CLI::App* app, BuildArgs& a, bool scene_positional) {
  if (scene_positional) {
    app->add_option("scene", a.scene,
                    "scene file (.gltf, .glb, .obj) or procedural scene name[:key=value,...]; "
                    "procedural scenes: " + fmt::format("{}", fmt::join(procedural_scene_names(), ", ")))
        ->capture_default_str();
  }
  auto* g = app->add_option_group("BVH and hash");
  g->add_option("--quality", a.quality, "Embree build quality: low, medium, high (spatial splits)")
      ->check(CLI::IsMember({"low", "medium", "high"}))
      ->capture_default_str();
  g->add_option("--leaf-size", a.bvh.max_leaf_size, "largest leaf, in triangles")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  g->add_option("--max-depth", a.bvh.max_depth, "Embree's maximum tree depth")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  g->add_option("--build-threads", a.bvh.threads, "threads for the Embree build (0: all cores)")
      ->capture_default_str();
  g->add_option("--hash", a.hash_scheme, "hash scheme: chd (default, per-bucket multiplier) or plain (k mod |T| + D[k mod |D|])")
      ->check(CLI::IsMember({"chd", "plain"}))
      ->capture_default_str();
  g->add_option("--hash-ratio", a.hash.d_ratio, "starting |D|/|T| of the hash map")
      ->check(CLI::Range(0.01, 4.0))
      ->capture_default_str();
}

void add_ray_options(CLI::App* app, RayArgs& a) {
  auto* g = app->add_option_group("Rays");
  g->add_option("--rays", a.type, "ray type: primary, shadow (any hit) or diffuse (closest hit)")
      ->check(CLI::IsMember({"primary", "shadow", "diffuse"}))
      ->capture_default_str();
  g->add_option("--width", a.opt.width, "image width in pixels")->check(CLI::Range(1, 16384))->capture_default_str();
  g->add_option("--height", a.opt.height, "image height in pixels")->check(CLI::Range(1, 16384))->capture_default_str();
  g->add_option("--spp", a.opt.spp, "samples per pixel")->check(CLI::Range(1, 1024))->capture_default_str();
  g->add_option("--seed", a.opt.seed, "seed of every random choice (jitter, light samples, directions)")
      ->capture_default_str();
  g->add_option("--camera", a.camera,
                "a named view of the scene: auto, front, side, top, three_quarter, gltf (a glTF file's camera) "
                "and, for the shared scenes, curated ones (`trailsim info SCENE` lists them); or the numbers "
                "ex,ey,ez,tx,ty,tz,ux,uy,uz,fov (default: auto, the scene's own camera, else its bounding sphere "
                "seen from above, front and right)");
  g->add_option("--light", a.light, "point light position x,y,z (default: above the scene)");
  g->add_option("--light-radius", a.opt.light_radius, "half size of a square area light (0: point light)")
      ->check(CLI::Range(0.0f, 1e30f))
      ->capture_default_str();
}

void finish_ray_options(RayArgs& a) {
  // A view name is resolved when the rays are made: which names exist
  // depends on the scene (rays/views.h).
  if (is_view_name(a.camera))
    a.opt.view = a.camera;
  else if (!a.camera.empty())
    a.opt.camera = parse_camera(a.camera);
  if (!a.light.empty()) {
    // Reuse the camera parser's number handling: pad to a camera string.
    const Camera c = parse_camera(a.light + ",0,0,0,0,1,0,45");
    a.opt.light = c.eye;
  }
}

namespace {

// A shell word: quoted when it holds anything but plain characters.
std::string shell_word(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=/.,:@") ==
                        std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::string check_explain_command(const BuildArgs& build, const RayArgs& rays, const MethodConfig& cfg, uint64_t ray) {
  const BuildArgs b;
  const RayArgs r;
  std::string c = "trailsim check " + shell_word(build.scene);
  if (build.quality != b.quality) c += " --quality " + build.quality;
  if (build.bvh.max_leaf_size != b.bvh.max_leaf_size) c += fmt::format(" --leaf-size {}", build.bvh.max_leaf_size);
  if (build.bvh.max_depth != b.bvh.max_depth) c += fmt::format(" --max-depth {}", build.bvh.max_depth);
  if (build.hash_scheme != b.hash_scheme) c += " --hash " + build.hash_scheme;
  if (build.hash.d_ratio != b.hash.d_ratio) c += fmt::format(" --hash-ratio {}", build.hash.d_ratio);
  c += " --rays " + rays.type;
  c += fmt::format(" --width {} --height {}", rays.opt.width, rays.opt.height);
  if (rays.opt.spp != r.opt.spp) c += fmt::format(" --spp {}", rays.opt.spp);
  if (rays.opt.seed != r.opt.seed) c += fmt::format(" --seed {}", rays.opt.seed);
  if (!rays.camera.empty()) c += " --camera " + shell_word(rays.camera);
  if (!rays.light.empty()) c += " --light " + shell_word(rays.light);
  if (rays.opt.light_radius != r.opt.light_radius) c += fmt::format(" --light-radius {}", rays.opt.light_radius);
  c += " --method " + std::string(method_name(cfg.method));
  if (cfg.method == Method::Hash) c += " --blocks " + blocks_name(cfg.blocks);
  return c + fmt::format(" --ray {} --explain", ray);
}

SceneView Prepared::view() const {
  const HashView h = hash ? hash->view() : HashView{};
  return scene_view(bvh, hash ? &h : nullptr);
}

void progress_line(const std::string& s) { std::fprintf(stderr, "trailsim: %s\n", s.c_str()); }

Prepared prepare(BuildArgs& a, bool progress) {
  a.bvh.quality = parse_quality(a.quality);
  a.hash.scheme = parse_hash_scheme(a.hash_scheme);
  Prepared p;
  const auto t0 = std::chrono::steady_clock::now();
  p.scene = load_scene(a.scene);
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) progress_line(fmt::format("{}: {} triangles loaded in {:.2f} s", a.scene, p.scene.triangle_count(), load_s));
  p.bvh = build_bvh(p.scene, a.bvh);
  if (progress)
    progress_line(fmt::format("BVH: {} inner nodes, {} leaves, depth {}, built in {:.2f} s", p.bvh.nodes.size(),
                              p.bvh.leaves.size(), p.bvh.depth, p.bvh.build_seconds));
  try {
    p.hash = build_bvh_hash(p.bvh, a.hash);
    if (progress)
      progress_line(fmt::format("hash: {} keys, |D|/|T| = {:.3f}, {} attempt(s), {:.3f} s", p.hash->keys(),
                                p.hash->d_over_t(), p.hash->attempts, p.hash->build_seconds));
  } catch (const UserError& e) {
    p.hash_error = e.what();
    if (progress) progress_line(fmt::format("no hash map: {}", e.what()));
  }
  return p;
}

nlohmann::json describe(const Prepared& p) {
  using nlohmann::json;
  json j;
  const Aabb& b = p.scene.bounds;
  j["scene"] = {{"name", p.scene.name},
                {"source", p.scene.source},
                {"has_camera", p.scene.camera.has_value()},
                {"triangles", p.scene.triangle_count()},
                {"bounds", {{"min", {b.lo.x, b.lo.y, b.lo.z}}, {"max", {b.hi.x, b.hi.y, b.hi.z}}}},
                {"dropped_nonfinite", p.scene.dropped_nonfinite},
                {"degenerate", p.scene.degenerate}};
  const Bvh& t = p.bvh;
  j["bvh"] = {{"nodes", t.node_count()},
              {"inner_nodes", t.nodes.size()},
              {"leaves", t.leaves.size()},
              {"triangle_refs", t.tris.size()},
              {"depth", t.depth},
              {"quality", quality_name(t.options.quality)},
              {"max_leaf_size", t.options.max_leaf_size},
              {"max_depth", t.options.max_depth},
              {"keys_valid", t.keys_valid},
              {"bytes", {{"nodes", t.nodes.size() * sizeof(Node)},
                         {"leaves", t.leaves.size() * sizeof(Leaf)},
                         {"triangles", t.tris.size() * sizeof(Tri)}}},
              {"fingerprint", fmt::format("{:016x}", fingerprint(t))},
              {"build_seconds", t.build_seconds}};
  if (p.hash) {
    const PerfectHash& h = *p.hash;
    j["hash"] = {{"scheme", hash_scheme_name(h.scheme)},
                 {"keys", h.keys()},
                 {"table_size", h.t.size()},
                 {"displacement_size", h.d.size()},
                 {"d_over_t", h.d_over_t()},
                 {"d_entry_bits", h.d_entry_bits},
                 {"t_entry_bits", h.t_entry_bits},
                 {"bits_per_key", h.bits_per_key()},
                 {"table_bits_per_key", h.t_entry_bits},
                 {"attempts", h.attempts},
                 {"failed_attempts", h.log},
                 {"build_seconds", h.build_seconds},
                 {"verify_seconds", h.verify_seconds},
                 {"build_ns_per_key", h.build_seconds * 1e9 / double(h.keys())},
                 {"verified", h.verified}};
  } else {
    j["hash"] = {{"error", p.hash_error}, {"verified", false}};
  }
  return j;
}

std::string temp_path_for(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  return (dir / fmt::format(".{}.tmp{}", target.filename().string(), ::getpid())).string();
}

void commit_temp(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw UserError(fmt::format("{}: cannot rename the finished file into place: {}", path, ec.message()));
  }
}

void write_file_atomic(const std::string& path, std::string_view text) {
  const std::string tmp = temp_path_for(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw UserError(fmt::format("{}: cannot write: {}", path, std::strerror(errno)));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw UserError(fmt::format("{}: write failed (disk full?)", path));
  }
  commit_temp(tmp, path);
}

}  // namespace ts
