// load_scene (dispatch by file extension or procedural spec) and
// finalize_scene (the clean-up every loader ends with).
#include "scene/scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "core/error.h"

namespace ts {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// ".glb" etc. in lower case, or "" when the last path component has none.
std::string extension_of(const std::string& spec) {
  return lower(std::filesystem::path(spec).extension().string());
}

bool is_scene_extension(const std::string& ext) {
  return ext == ".gltf" || ext == ".glb" || ext == ".obj";
}

bool is_procedural_name(const std::string& spec) {
  const std::string name = spec.substr(0, spec.find(':'));
  const auto names = procedural_scene_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

bool finite3(Vec3 p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

}  // namespace

Scene load_scene(const std::string& spec) {
  if (spec.empty()) {
    std::string names;
    for (const std::string& n : procedural_scene_names()) names += (names.empty() ? "" : ", ") + n;
    throw UserError(fmt::format(
        "no scene given: name a .gltf, .glb or .obj file or a procedural scene ({})", names));
  }
  const std::string ext = extension_of(spec);
  // A scene extension always means a file. Otherwise a known procedural name
  // wins over a file of the same name in the working directory (so that
  // "default" keeps meaning the built-in scene); any other existing path is a
  // file with an extension we cannot read.
  if (!is_scene_extension(ext) && is_procedural_name(spec)) return make_procedural(spec);
  std::error_code ec;
  const bool exists = std::filesystem::exists(std::filesystem::path(spec), ec);
  if (is_scene_extension(ext) || exists) {
    if (!exists) throw UserError(fmt::format("{}: no such file", spec));
    if (ext == ".gltf" || ext == ".glb") return load_gltf(spec);
    if (ext == ".obj") return load_obj(spec);
    throw UserError(fmt::format(
        "{}: unknown scene file extension '{}' (supported: .gltf, .glb, .obj)", spec, ext));
  }
  return make_procedural(spec);  // throws, naming the procedural scenes
}

void finalize_scene(Scene& scene) {
  std::vector<Vec3>& p = scene.positions;
  if (p.size() % 3 != 0) {
    TS_PANIC(fmt::format("scene {}: {} positions, not a multiple of 3", scene.name, p.size()));
  }
  // Compact in place, keeping the order of the triangles that stay.
  std::size_t kept = 0, dropped = 0, degenerate = 0;
  Aabb bounds;
  const std::size_t n = p.size() / 3;
  for (std::size_t t = 0; t < n; ++t) {
    const Vec3 a = p[3 * t], b = p[3 * t + 1], c = p[3 * t + 2];
    if (!finite3(a) || !finite3(b) || !finite3(c)) {
      ++dropped;
      continue;
    }
    // Zero area: cross product exactly zero, computed in double from the
    // float positions (the rule the scene library README counts with).
    const double e1x = double(b.x) - a.x, e1y = double(b.y) - a.y, e1z = double(b.z) - a.z;
    const double e2x = double(c.x) - a.x, e2y = double(c.y) - a.y, e2z = double(c.z) - a.z;
    const double cx = e1y * e2z - e1z * e2y;
    const double cy = e1z * e2x - e1x * e2z;
    const double cz = e1x * e2y - e1y * e2x;
    if (cx == 0.0 && cy == 0.0 && cz == 0.0) ++degenerate;
    bounds.grow(a);
    bounds.grow(b);
    bounds.grow(c);
    if (kept != t) {
      p[3 * kept] = a;
      p[3 * kept + 1] = b;
      p[3 * kept + 2] = c;
    }
    ++kept;
  }
  p.resize(3 * kept);
  scene.dropped_nonfinite += dropped;
  scene.degenerate = degenerate;
  scene.bounds = bounds;
  if (dropped > 0) {
    std::fprintf(stderr, "%s: dropped %zu triangles with non-finite vertices\n", scene.name.c_str(),
                 dropped);
  }
  if (kept == 0) {
    if (dropped > 0) {
      throw UserError(fmt::format(
          "{}: no triangles (all {} had non-finite vertices)", scene.name, dropped));
    }
    throw UserError(fmt::format("{}: no triangles", scene.name));
  }
}

}  // namespace ts
