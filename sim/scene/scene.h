#pragma once
// Scenes: triangles in world space, from glTF, OBJ or a procedural generator.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/vec.h"

namespace ts {

/// A pinhole camera. fov_y_deg is the full vertical field of view.
struct Camera {
  Vec3 eye{0, 0, 1};
  Vec3 target{0, 0, 0};
  Vec3 up{0, 1, 0};
  float fov_y_deg = 45.0f;
};

struct Scene {
  std::string name;               ///< file path, or procedural spec as given
  std::string source;             ///< "gltf", "obj" or "procedural"
  std::vector<Vec3> positions;    ///< 3 per triangle, world space, never indexed
  Aabb bounds;                    ///< of all positions
  std::size_t dropped_nonfinite = 0;  ///< triangles dropped for a NaN/inf vertex
  std::size_t degenerate = 0;     ///< zero-area triangles (kept, counted)
  std::optional<Camera> camera;   ///< first perspective camera of a glTF scene
  std::size_t triangle_count() const { return positions.size() / 3; }
  Vec3 vertex(std::size_t tri, int corner) const { return positions[tri * 3 + corner]; }
};

/// Names of the built-in procedural scenes, for --help and error messages.
std::vector<std::string> procedural_scene_names();

/// Loads SPEC: a path to .gltf/.glb/.obj, or a procedural scene
/// "name[:key=value,...]" (see procedural_scene_names()).
/// Throws UserError naming the file and the problem for bad input.
Scene load_scene(const std::string& spec);

Scene load_gltf(const std::string& path);
Scene load_obj(const std::string& path);
Scene make_procedural(const std::string& spec);

/// Recomputes bounds and the degenerate count, and drops triangles with a
/// non-finite vertex (counted in dropped_nonfinite). Throws UserError when no
/// triangle is left. Every loader ends with it.
void finalize_scene(Scene& scene);

}  // namespace ts
