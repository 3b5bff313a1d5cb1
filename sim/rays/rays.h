#pragma once
// Ray batches: primary (pinhole camera, pixel centres), shadow (any hit, from
// primary hit points towards a light) and diffuse (closest hit, cosine-weighted
// around the shading normal). Seeded; the same inputs give bit-identical rays.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "core/ray.h"
#include "core/traverse.h"
#include "scene/scene.h"

namespace ts {

enum class RayType : uint8_t { Primary = 0, Shadow = 1, Diffuse = 2 };
RayType parse_ray_type(const std::string& s);
const char* ray_type_name(RayType t);

struct RayOptions {
  uint32_t width = 256, height = 192, spp = 1;
  uint64_t seed = 1;
  std::optional<Camera> camera;  ///< default: the view named `view`
  std::string view = "auto";     ///< a named view (rays/views.h), used when `camera` is unset
  std::optional<Vec3> light;     ///< default: above the scene (see auto_light)
  float light_radius = 0.0f;     ///< 0: point light; else a square area light of this half size
};

/// Parses "ex,ey,ez,tx,ty,tz,ux,uy,uz,fov" into a camera; UserError otherwise.
Camera parse_camera(const std::string& s);
Camera auto_camera(const Aabb& bounds);
Vec3 auto_light(const Aabb& bounds);

struct RayBatch {
  RayType type = RayType::Primary;
  std::vector<Ray> rays;
  std::vector<uint32_t> pixel;       ///< pixel index y*width+x of each ray
  std::vector<ResumePoint> resume;   ///< secondary rays: primary hit's leaf as a resume point
  std::vector<uint32_t> origin_prim; ///< secondary rays: the triangle the ray leaves from
  uint32_t width = 0, height = 0, spp = 0;
  uint64_t seed = 0;
  uint64_t not_generated = 0;        ///< secondary rays skipped: their primary ray missed
  Camera camera;
  Vec3 light{0, 0, 0};
};

/// Primary rays, spp per pixel (pixel centre for spp 1, else seeded jitter).
RayBatch primary_rays(const Scene& scene, const RayOptions& opt);

/// Traces `primary` (closest hit, any method: results agree) and makes one
/// secondary ray of `type` per primary hit.
RayBatch secondary_rays(RayType type, const Bvh& bvh, const SceneView& view, const RayBatch& primary,
                        const RayOptions& opt);

/// The batch of `type`: primary rays, or secondaries from them.
RayBatch make_rays(RayType type, const Scene& scene, const Bvh& bvh, const SceneView& view, const RayOptions& opt);

/// Why a ray cannot be traced (NaN or infinite origin or direction, zero
/// direction, NaN or negative tmin, tmax below tmin or NaN), or empty.
std::string ray_refusal(const Ray& r);

/// Offsets p along n (facing the side to leave towards) so that a ray from it
/// does not re-hit its own surface (Waechter and Binder, Ray Tracing Gems 6).
Vec3 offset_ray_origin(Vec3 p, Vec3 n);

}  // namespace ts
