#include "rays/rays.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <sstream>

#include "core/error.h"
#include "rays/views.h"

namespace ts {

RayType parse_ray_type(const std::string& s) {
  if (s == "primary") return RayType::Primary;
  if (s == "shadow") return RayType::Shadow;
  if (s == "diffuse") return RayType::Diffuse;
  throw UserError(fmt::format("unknown ray type '{}': use primary, shadow or diffuse", s));
}

const char* ray_type_name(RayType t) {
  switch (t) {
    case RayType::Primary: return "primary";
    case RayType::Shadow: return "shadow";
    case RayType::Diffuse: return "diffuse";
  }
  return "?";
}

namespace {

// splitmix64: a fixed generator, so rays do not depend on the standard
// library's distributions (implementation-defined).
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed) {}
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  float uniform() { return static_cast<float>(next() >> 40) * (1.0f / 16777216.0f); }  // [0, 1)
};

uint64_t ray_seed(uint64_t seed, uint64_t index, uint64_t stream) {
  return seed * 0x9e3779b97f4a7c15ull ^ (index * 0xd1b54a32d192ed03ull) ^ (stream << 56);
}

// The primary hit's leaf key becomes the secondary ray's resume point, so
// the stack method must track keys when it traces the primaries.
struct KeyHooks : NullHooks {
  static constexpr bool kTracksKeys = true;
};

Vec3 cross_safe_up(Vec3 fwd, Vec3 up) {
  Vec3 r = cross(fwd, up);
  if (length(r) < 1e-6f) r = cross(fwd, Vec3{1, 0, 0});
  if (length(r) < 1e-6f) r = cross(fwd, Vec3{0, 0, 1});
  return normalize(r);
}

}  // namespace

Camera parse_camera(const std::string& s) {
  std::vector<float> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stof(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw UserError(fmt::format("--camera: '{}' is not a number", item));
    }
  }
  if (v.size() != 10) throw UserError(fmt::format("--camera wants 10 numbers: eye x,y,z, target x,y,z, up x,y,z, fov degrees; got {}", v.size()));
  for (float f : v)
    if (!std::isfinite(f)) throw UserError("--camera: every number must be finite");
  Camera c{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}, v[9]};
  if (!(c.fov_y_deg > 0 && c.fov_y_deg < 180)) throw UserError("--camera: fov must be between 0 and 180 degrees");
  if (length(c.target - c.eye) == 0) throw UserError("--camera: eye and target are the same point");
  return c;
}

Camera auto_camera(const Aabb& b) {
  Camera c;
  const Vec3 centre = b.center();
  const float radius = std::max(0.5f * length(b.extent()), 1e-30f);
  const Vec3 dir = normalize(Vec3{0.55f, 0.45f, 0.70f});
  c.fov_y_deg = 45.0f;
  const float dist = radius / std::sin(0.5f * c.fov_y_deg * 3.14159265f / 180.0f);
  c.eye = centre + dir * dist;
  c.target = centre;
  c.up = {0, 1, 0};
  return c;
}

Vec3 auto_light(const Aabb& b) {
  const Vec3 e = b.extent();
  return b.center() + Vec3{0.3f * e.x, 0.5f * e.y + 0.5f * length(e), 0.2f * e.z};
}

RayBatch primary_rays(const Scene& scene, const RayOptions& opt) {
  if (opt.width == 0 || opt.height == 0 || opt.spp == 0) throw UserError("image size and samples per pixel must be at least 1");
  if (uint64_t(opt.width) * opt.height * opt.spp > (1ull << 31)) throw UserError("more than 2^31 rays in one batch");
  RayBatch out;
  out.type = RayType::Primary;
  out.width = opt.width;
  out.height = opt.height;
  out.spp = opt.spp;
  out.seed = opt.seed;
  out.camera = opt.camera ? *opt.camera : view_camera(scene, opt.view);
  out.light = opt.light ? *opt.light : auto_light(scene.bounds);
  const Camera& c = out.camera;
  const Vec3 fwd = normalize(c.target - c.eye);
  const Vec3 right = cross_safe_up(fwd, c.up);
  const Vec3 up = cross(right, fwd);
  const float tan_half = std::tan(0.5f * c.fov_y_deg * 3.14159265358979f / 180.0f);
  const float aspect = float(opt.width) / float(opt.height);
  const std::size_t n = std::size_t(opt.width) * opt.height * opt.spp;
  out.rays.reserve(n);
  out.pixel.reserve(n);
  for (uint32_t y = 0; y < opt.height; ++y)
    for (uint32_t x = 0; x < opt.width; ++x)
      for (uint32_t s = 0; s < opt.spp; ++s) {
        const uint32_t pix = y * opt.width + x;
        float jx = 0.5f, jy = 0.5f;
        if (opt.spp > 1) {
          Rng r(ray_seed(opt.seed, uint64_t(pix) * opt.spp + s, 1));
          jx = r.uniform();
          jy = r.uniform();
        }
        const float px = (2.0f * (float(x) + jx) / float(opt.width) - 1.0f) * tan_half * aspect;
        const float py = (1.0f - 2.0f * (float(y) + jy) / float(opt.height)) * tan_half;
        Ray r;
        r.org = c.eye;
        r.dir = normalize(fwd + right * px + up * py);
        r.tmin = 0.0f;
        r.tmax = INFINITY;
        out.rays.push_back(r);
        out.pixel.push_back(pix);
      }
  return out;
}

std::string ray_refusal(const Ray& r) {
  auto finite3 = [](Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
  if (!finite3(r.org)) return fmt::format("ray origin ({}, {}, {}) is not finite", r.org.x, r.org.y, r.org.z);
  if (!finite3(r.dir)) return fmt::format("ray direction ({}, {}, {}) is not finite", r.dir.x, r.dir.y, r.dir.z);
  if (r.dir.x == 0 && r.dir.y == 0 && r.dir.z == 0) return "ray direction is zero";
  if (!(r.tmin >= 0)) return fmt::format("ray tmin {} is negative or NaN", r.tmin);
  if (std::isnan(r.tmax) || r.tmax < r.tmin) return fmt::format("ray tmax {} is NaN or below tmin {}", r.tmax, r.tmin);
  return {};
}

Vec3 offset_ray_origin(Vec3 p, Vec3 n) {
  // Integer offset in ulps, scaled by the normal; near the origin a small
  // float offset instead (constants from the paper).
  const float origin = 1.0f / 32.0f, float_scale = 1.0f / 65536.0f, int_scale = 256.0f;
  Vec3 out;
  for (int i = 0; i < 3; ++i) {
    const int32_t of = static_cast<int32_t>(int_scale * n[i]);
    int32_t bits;
    std::memcpy(&bits, &p[i], 4);
    bits += (p[i] < 0) ? -of : of;
    float pi;
    std::memcpy(&pi, &bits, 4);
    out[i] = std::fabs(p[i]) < origin ? p[i] + float_scale * n[i] : pi;
  }
  return out;
}

RayBatch secondary_rays(RayType type, const Bvh& bvh, const SceneView& view, const RayBatch& primary,
                        const RayOptions& opt) {
  if (type == RayType::Primary) TS_PANIC("secondary_rays asked for primary rays");
  RayBatch out;
  out.type = type;
  out.width = primary.width;
  out.height = primary.height;
  out.spp = primary.spp;
  out.seed = opt.seed;
  out.camera = primary.camera;
  out.light = primary.light;
  const float scene_size = length(bvh.bounds.extent());
  KeyHooks none;
  TraversalParams prm;
  prm.method = Method::Stack;
  for (std::size_t i = 0; i < primary.rays.size(); ++i) {
    const Ray& pr = primary.rays[i];
    const Hit h = traverse(view, pr, prm, none);
    if (!h.hit()) {
      ++out.not_generated;
      continue;
    }
    const Tri& tri = [&]() -> const Tri& {
      const Leaf& lf = bvh.leaves[leaf_index(h.leaf)];
      for (uint32_t k = 0; k < lf.count; ++k)
        if (bvh.tris[lf.first + k].prim == h.prim) return bvh.tris[lf.first + k];
      TS_PANIC("hit triangle not in its leaf");
    }();
    // Hit point from barycentrics: more precise than org + t dir.
    const Vec3 hp = tri.v0 * (1.0f - h.u - h.v) + tri.v1 * h.u + tri.v2 * h.v;
    Vec3 n = cross(tri.v1 - tri.v0, tri.v2 - tri.v0);
    const float nl = length(n);
    if (!(nl > 0.0f) || !std::isfinite(nl)) {
      ++out.not_generated;  // degenerate triangle: no normal to leave along
      continue;
    }
    n = n * (1.0f / nl);
    if (dot(n, pr.dir) > 0.0f) n = n * -1.0f;  // face the incoming ray
    Rng rng(ray_seed(opt.seed, i, type == RayType::Shadow ? 2 : 3));
    Ray r;
    // Besides the offset origin, a tmin of 1e-6 of the scene's size: near a
    // shared edge the offset along one triangle's normal can leave the origin
    // within rounding of the neighbour's plane, where a hit at t ~ 1e-9 is
    // noise that two exact-enough intersectors decide differently.
    r.tmin = 1e-6f * scene_size;
    if (type == RayType::Shadow) {
      Vec3 target = primary.light;
      if (opt.light_radius > 0.0f) {
        target = target + Vec3{(2.0f * rng.uniform() - 1.0f) * opt.light_radius, 0.0f,
                               (2.0f * rng.uniform() - 1.0f) * opt.light_radius};
      }
      const Vec3 to = target - hp;
      const float dist = length(to);
      if (!(dist > 0.0f)) {
        ++out.not_generated;
        continue;
      }
      const Vec3 side = dot(to, n) >= 0.0f ? n : n * -1.0f;
      r.org = offset_ray_origin(hp, side);
      const Vec3 d = target - r.org;
      const float dl = length(d);
      r.dir = d * (1.0f / dl);
      r.tmax = dl * (1.0f - 1e-5f);
    } else {
      // Cosine-weighted direction around n (Malley's method).
      const float u1 = rng.uniform(), u2 = rng.uniform();
      const float rad = std::sqrt(u1), phi = 2.0f * 3.14159265358979f * u2;
      const float lx = rad * std::cos(phi), ly = rad * std::sin(phi);
      const float lz = std::sqrt(std::max(0.0f, 1.0f - u1));
      const Vec3 t = cross_safe_up(n, std::fabs(n.y) < 0.9f ? Vec3{0, 1, 0} : Vec3{1, 0, 0});
      const Vec3 bt = cross(n, t);
      r.org = offset_ray_origin(hp, n);
      r.dir = normalize(t * lx + bt * ly + n * lz);
      r.tmax = INFINITY;
    }
    out.rays.push_back(r);
    out.pixel.push_back(primary.pixel[i]);
    out.resume.push_back(resume_new_ray(h.leaf, h.leaf_key));
    out.origin_prim.push_back(h.prim);
  }
  return out;
}

RayBatch make_rays(RayType type, const Scene& scene, const Bvh& bvh, const SceneView& view, const RayOptions& opt) {
  RayBatch prim = primary_rays(scene, opt);
  if (type == RayType::Primary) return prim;
  return secondary_rays(type, bvh, view, prim, opt);
}

}  // namespace ts
