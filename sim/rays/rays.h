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

/// Makes a batch's rays a range of primary rays at a time, so that a batch of
/// any length can be traced in bounded memory. Primary ray i is sample
/// i % spp of pixel i / spp (pixels in rows, top row first); a secondary ray
/// made from primary i is seeded by i alone. Contract: the rays appended for
/// primaries [0, a), [a, b), ... [z, primary_count()), whatever the cuts,
/// are the rays of make_rays with the same arguments, bit for bit and in the
/// same order, and their not_generated counts add up to its count. Holds
/// references to `bvh` and `view`, which must outlive it; const members may
/// be called from several threads at once.
class RayGenerator {
 public:
  /// Checks the image size as primary_rays does (UserError).
  RayGenerator(RayType type, const Scene& scene, const Bvh& bvh, const SceneView& view, const RayOptions& opt);
  RayType type() const { return type_; }
  /// width * height * spp.
  uint64_t primary_count() const { return primaries_; }
  /// A batch of this type, image, seed, camera and light, with no rays.
  RayBatch empty_batch() const;
  /// Appends the rays made from primaries [begin, end) to `out` (rays,
  /// pixel and, for secondary rays, resume and origin_prim) and adds the
  /// secondary rays not made to out.not_generated. For secondary rays this
  /// traces each primary ray (closest hit).
  void append(uint64_t begin, uint64_t end, RayBatch& out) const;
  struct Count {
    uint64_t rays = 0;           ///< rays of the whole batch
    uint64_t not_generated = 0;  ///< secondary rays not made (their primary ray missed)
  };
  /// The counts of the whole batch, its rays made and dropped: for
  /// secondary rays one pass over every primary ray, on `threads` threads
  /// (0: all cores). A trace's header needs them before its first ray.
  Count count(unsigned threads) const;

 private:
  RayType type_;
  const Bvh* bvh_;
  const SceneView* view_;
  RayOptions opt_;
  Camera camera_;
  Vec3 light_;
  uint64_t primaries_;
};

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
