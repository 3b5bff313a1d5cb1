#include "rays/views.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "rays/rays.h"

namespace ts {
namespace {

/// Generic views are framed for an image of this aspect (width / height), the
/// shape of the default 256x192 and of 1024x768; a wider image shows more at
/// the sides, a narrower one cuts them.
constexpr double kFrameAspect = 4.0 / 3.0;
/// Room left around the scene's image: its half width and half height are
/// at most 1/kFrameMargin of the image's.
constexpr double kFrameMargin = 1.05;
constexpr float kGenericFov = 45.0f;

/// A curated camera, as eye, target, up and vertical fov (the --camera
/// numbers).
struct CuratedView {
  const char* name;
  float cam[10];
  const char* description;
};

/// The shared scene a curated view belongs to: its file stem, and the
/// triangle count and bounding box trailsim loads from the shared file
/// (`trailsim info FILE --json`, which agree with ../shared/scenes/README.md).
struct CuratedScene {
  const char* stem;
  std::size_t triangles;
  Vec3 lo, hi;
  std::vector<CuratedView> views;
};

// How to add a view: README.md, "Camera views". Every camera here was looked
// at as a depth and facing image (`trailsim info FILE --view-maps DIR`).
const std::vector<CuratedScene>& curated_scenes() {
  // The head close-ups fill most of the image with detail (deep leaves,
  // every ray near a surface); the interiors' views stand inside the room.
  static const std::vector<CuratedView> dragon_views = {
      {"head", {-0.035f, 0.18f, 0.085f, -0.069f, 0.163f, 0.010f, 0, 1, 0, 45},
       "close-up of the head, from the front left"}};
  static const std::vector<CuratedScene> table = {
      {"conference", 331179, {-1020.13f, -2.7924f, -1055.66f}, {1685.81f, 650.293f, 668.489f},
       {{"inside", {0, 300, 0, 1000, 200, 300, 0, 1, 0, 60},
         "from the table's -x end towards the chairs along the +z wall (the camera of DESIGN.md's cost figures)"},
        {"table", {1550, 260, -113, -500, 120, -113, 0, 1, 0, 60},
         "from the +x wall along the table's length at seated eye height"},
        {"corner", {-420, 560, 540, 1500, 0, -950, 0, 1, 0, 60},
         "from high in the -x,+z corner across the whole room"}}},
      {"sponza", 66454, {-17.40276f, -0.906689f, -7.798512f}, {17.41724f, 15.653312f, 7.801489f},
       {{"nave", {-15, 1.7f, 0, 15, 4, 0, 0, 1, 0, 60},
         "from the -x end along the nave at eye height, arcades on both sides"},
        {"atrium", {-6, 1.6f, -1.5f, 5, 10, 2, 0, 1, 0, 70},
         "from the atrium floor up at the galleries and the open sky"},
        {"gallery", {-11, 6.5f, 5.8f, 8, 4, -3, 0, 1, 0, 60},
         "along the upper gallery on the +z side, the atrium to the left"}}},
      {"bunny", 69451, {-0.09469f, 0.032987f, -0.061874f}, {0.061009f, 0.187321f, 0.0588f},
       {{"head", {-0.135f, 0.175f, 0.115f, -0.05f, 0.14f, 0.01f, 0, 1, 0, 45}, "close-up of the head and ears"}}},
      {"armadillo", 86482, {-0.435275f, -0.573402f, -0.379481f}, {0.403342f, 0.426549f, 0.38333f},
       {{"head", {0.1f, 0.4f, 0.75f, -0.013f, 0.28f, 0.18f, 0, 1, 0, 45},
         "close-up of the head between the raised arms"}}},
      {"buddha", 100000, {-0.460955f, -1.002223f, -0.323877f}, {0.35222f, 0.9775f, 0.490175f},
       {{"face", {0.05f, 0.62f, 0.95f, -0.05f, 0.50f, 0.20f, 0, 1, 0, 45}, "close-up of the face and raised arms"}}},
      {"dragon", 871414, {-0.108324f, 0.0527295f, -0.0504143f}, {0.0965662f, 0.197173f, 0.0412075f}, dragon_views},
      {"dragon_res2", 202520, {-0.108188f, 0.0527392f, -0.0503454f}, {0.0964062f, 0.197139f, 0.0411367f},
       dragon_views},
  };
  return table;
}

Vec3 to_vec(const double v[3]) { return {float(v[0]), float(v[1]), float(v[2])}; }

bool strictly_inside(const Aabb& b, Vec3 p) {
  return p.x > b.lo.x && p.x < b.hi.x && p.y > b.lo.y && p.y < b.hi.y && p.z > b.lo.z && p.z < b.hi.z;
}

/// A camera looking at the centre of the scene's box along `fwd` (eye
/// towards target), with the image's up towards `up`, as close as it can
/// stand with every vertex of the scene inside a kFrameAspect image of
/// vertical fov kGenericFov (the vertices, not the box's corners: a model
/// that fills little of its box would otherwise stay small). In double, then
/// rounded once to float; the largest of per-vertex bounds does not depend on
/// the order, so the camera is the same bit for bit.
Camera framed(const Scene& scene, const double fwd_in[3], const double up_in[3]) {
  auto dot = [](const double* a, const double* c) { return a[0] * c[0] + a[1] * c[1] + a[2] * c[2]; };
  auto norm = [&](double* a) {
    const double l = std::sqrt(dot(a, a));
    for (int i = 0; i < 3; ++i) a[i] /= l;
  };
  double f[3] = {fwd_in[0], fwd_in[1], fwd_in[2]};
  norm(f);
  // The same right and up the ray generator derives (primary_rays).
  double r[3] = {f[1] * up_in[2] - f[2] * up_in[1], f[2] * up_in[0] - f[0] * up_in[2],
                 f[0] * up_in[1] - f[1] * up_in[0]};
  norm(r);
  const double u[3] = {r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]};
  const Aabb& b = scene.bounds;
  const double c[3] = {0.5 * (double(b.lo.x) + b.hi.x), 0.5 * (double(b.lo.y) + b.hi.y),
                       0.5 * (double(b.lo.z) + b.hi.z)};
  const double th = std::tan(0.5 * double(kGenericFov) * 3.14159265358979323846 / 180.0);
  const double size = double(length(b.extent()));
  // A vertex at offset d from the centre sits at depth dist + d.f in front of
  // the eye and must satisfy |d.u| <= th * depth, |d.r| <= th * aspect * depth;
  // it must also be in front of the eye, by 1% of the box's size.
  double dist = 0.0;
  for (const Vec3& p : scene.positions) {
    const double d[3] = {p.x - c[0], p.y - c[1], p.z - c[2]};
    const double z = dot(d, f);
    dist = std::max({dist, kFrameMargin * std::fabs(dot(d, u)) / th - z,
                     kFrameMargin * std::fabs(dot(d, r)) / (th * kFrameAspect) - z, 0.01 * size - z});
  }
  if (!(dist > 0)) dist = 1.0;  // one point: any distance frames it
  Camera cam;
  const double eye[3] = {c[0] - f[0] * dist, c[1] - f[1] * dist, c[2] - f[2] * dist};
  cam.eye = to_vec(eye);
  cam.target = to_vec(c);
  cam.up = to_vec(up_in);
  cam.fov_y_deg = kGenericFov;
  return cam;
}

std::string known_names(const SceneViews& v) {
  std::string s;
  for (const View& x : v.views) s += (s.empty() ? "" : ", ") + x.name;
  return s;
}

}  // namespace

bool is_view_name(const std::string& s) {
  if (s.empty() || s.find(',') != std::string::npos) return false;
  const char c = s[0];
  return !(std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.');
}

SceneViews scene_views(const Scene& scene) {
  SceneViews out;
  const Aabb& b = scene.bounds;
  auto add = [&](std::string name, const Camera& c, std::string source, std::string description) {
    out.views.push_back({std::move(name), c, strictly_inside(b, c.eye), std::move(source), std::move(description)});
  };
  // "auto" is exactly what primary_rays uses without a camera.
  if (scene.camera)
    add("auto", *scene.camera, "scene", "the scene's own camera (what the rays use without --camera)");
  else
    add("auto", auto_camera(b), "generic",
        "the bounding sphere from above, front and right, fov 45 (what the rays use without --camera)");
  const double fwd_front[3] = {0, 0, -1}, fwd_side[3] = {-1, 0, 0}, fwd_top[3] = {0, -1, 0};
  const double fwd_tq[3] = {-0.55, -0.45, -0.70};
  const double y_up[3] = {0, 1, 0}, z_back[3] = {0, 0, -1};
  add("front", framed(scene, fwd_front, y_up), "generic", "from +z looking along -z, the scene filling a 4:3 image");
  add("side", framed(scene, fwd_side, y_up), "generic", "from +x looking along -x, the scene filling a 4:3 image");
  add("top", framed(scene, fwd_top, z_back), "generic",
      "from +y looking down, -z at the top of the image, the scene filling a 4:3 image");
  add("three_quarter", framed(scene, fwd_tq, y_up), "generic",
      "auto's direction, as close as the scene fills a 4:3 image");
  if (scene.camera && scene.source == "gltf")
    add("gltf", *scene.camera, "scene", "the glTF file's first perspective camera");

  if (scene.source == "procedural") return out;
  const std::string stem = std::filesystem::path(scene.name).stem().string();
  for (const CuratedScene& cs : curated_scenes()) {
    if (stem != cs.stem) continue;
    // Within 1e-5 of the box's size on every side: the loaders agree to far
    // better than that, another model (or a cut or moved copy) does not.
    const float tol = 1e-5f * std::max(length(cs.hi - cs.lo), 1e-30f);
    bool same_box = true;
    for (int a = 0; a < 3; ++a)
      same_box = same_box && std::fabs(b.lo[a] - cs.lo[a]) <= tol && std::fabs(b.hi[a] - cs.hi[a]) <= tol;
    if (scene.triangle_count() != cs.triangles || !same_box) {
      out.curated_refused = fmt::format(
          "named like the shared scene '{}' but not that model (it has {} triangles, bounds ({}, {}, {}) - ({}, {}, "
          "{}); this file has {} triangles, bounds ({}, {}, {}) - ({}, {}, {})): only the generic views",
          cs.stem, cs.triangles, cs.lo.x, cs.lo.y, cs.lo.z, cs.hi.x, cs.hi.y, cs.hi.z, scene.triangle_count(), b.lo.x,
          b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z);
      break;
    }
    out.curated_for = cs.stem;
    for (const CuratedView& v : cs.views) {
      const float* c = v.cam;
      add(v.name, Camera{{c[0], c[1], c[2]}, {c[3], c[4], c[5]}, {c[6], c[7], c[8]}, c[9]}, "curated",
          v.description);
    }
    break;
  }
  return out;
}

Camera view_camera(const Scene& scene, const std::string& name) {
  // "auto" without building the other views: it is every capture's default.
  if (name == "auto") return scene.camera ? *scene.camera : auto_camera(scene.bounds);
  const SceneViews v = scene_views(scene);
  for (const View& x : v.views)
    if (x.name == name) return x.camera;
  throw UserError(fmt::format("--camera {}: no such view of {} (known: {}{}); or give 10 numbers "
                              "ex,ey,ez,tx,ty,tz,ux,uy,uz,fov",
                              name, scene.name, known_names(v),
                              v.curated_refused.empty() ? "" : "; " + v.curated_refused));
}

}  // namespace ts
