#include "rays/rays.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <sstream>
#include <thread>
#include <vector>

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

namespace {

void check_image(const RayOptions& opt) {
  if (opt.width == 0 || opt.height == 0 || opt.spp == 0) throw UserError("image size and samples per pixel must be at least 1");
  if (uint64_t(opt.width) * opt.height * opt.spp > (1ull << 31)) throw UserError("more than 2^31 rays in one batch");
}

Camera batch_camera(const Scene& scene, const RayOptions& opt) {
  return opt.camera ? *opt.camera : view_camera(scene, opt.view);
}

Vec3 batch_light(const Scene& scene, const RayOptions& opt) {
  return opt.light ? *opt.light : auto_light(scene.bounds);
}

/// The camera's frame, computed once per batch (or per range of one: the
/// same inputs give the same floats).
struct PrimaryCamera {
  Vec3 eye, fwd, right, up;
  float tan_half, aspect;
  uint32_t width, height, spp;
  uint64_t seed;

  PrimaryCamera(const Camera& c, const RayOptions& opt)
      : eye(c.eye), width(opt.width), height(opt.height), spp(opt.spp), seed(opt.seed) {
    fwd = normalize(c.target - c.eye);
    right = cross_safe_up(fwd, c.up);
    up = cross(right, fwd);
    tan_half = std::tan(0.5f * c.fov_y_deg * 3.14159265358979f / 180.0f);
    aspect = float(opt.width) / float(opt.height);
  }

  /// Sample s of pixel (x, y): its centre for spp 1, else seeded jitter.
  Ray ray(uint32_t x, uint32_t y, uint32_t s) const {
    const uint32_t pix = y * width + x;
    float jx = 0.5f, jy = 0.5f;
    if (spp > 1) {
      Rng r(ray_seed(seed, uint64_t(pix) * spp + s, 1));
      jx = r.uniform();
      jy = r.uniform();
    }
    const float px = (2.0f * (float(x) + jx) / float(width) - 1.0f) * tan_half * aspect;
    const float py = (1.0f - 2.0f * (float(y) + jy) / float(height)) * tan_half;
    Ray r;
    r.org = eye;
    r.dir = normalize(fwd + right * px + up * py);
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    return r;
  }
};

}  // namespace

RayBatch primary_rays(const Scene& scene, const RayOptions& opt) {
  check_image(opt);
  RayBatch out;
  out.type = RayType::Primary;
  out.width = opt.width;
  out.height = opt.height;
  out.spp = opt.spp;
  out.seed = opt.seed;
  out.camera = batch_camera(scene, opt);
  out.light = batch_light(scene, opt);
  const PrimaryCamera cam(out.camera, opt);
  const std::size_t n = std::size_t(opt.width) * opt.height * opt.spp;
  out.rays.reserve(n);
  out.pixel.reserve(n);
  for (uint32_t y = 0; y < opt.height; ++y)
    for (uint32_t x = 0; x < opt.width; ++x)
      for (uint32_t s = 0; s < opt.spp; ++s) {
        out.rays.push_back(cam.ray(x, y, s));
        out.pixel.push_back(y * opt.width + x);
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

namespace {

/// The secondary ray of `type` made from primary ray `pr` (number i of its
/// batch, which seeds it): false when none is made (the primary ray missed,
/// hit a degenerate triangle, or a shadow ray's hit point is the light).
/// `h` gets the primary hit. `scene_size` is the length of the BVH's extent.
bool make_secondary(RayType type, const Bvh& bvh, const SceneView& view, const Ray& pr, uint64_t i, Vec3 light,
                    const RayOptions& opt, float scene_size, Ray& r, Hit& h) {
  KeyHooks none;
  TraversalParams prm;
  prm.method = Method::Stack;
  h = traverse(view, pr, prm, none);
  if (!h.hit()) return false;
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
  if (!(nl > 0.0f) || !std::isfinite(nl)) return false;  // degenerate triangle: no normal to leave along
  n = n * (1.0f / nl);
  if (dot(n, pr.dir) > 0.0f) n = n * -1.0f;  // face the incoming ray
  Rng rng(ray_seed(opt.seed, i, type == RayType::Shadow ? 2 : 3));
  r = Ray{};
  // Besides the offset origin, a tmin of 1e-6 of the scene's size: near a
  // shared edge the offset along one triangle's normal can leave the origin
  // within rounding of the neighbour's plane, where a hit at t ~ 1e-9 is
  // noise that two exact-enough intersectors decide differently.
  r.tmin = 1e-6f * scene_size;
  if (type == RayType::Shadow) {
    Vec3 target = light;
    if (opt.light_radius > 0.0f) {
      target = target + Vec3{(2.0f * rng.uniform() - 1.0f) * opt.light_radius, 0.0f,
                             (2.0f * rng.uniform() - 1.0f) * opt.light_radius};
    }
    const Vec3 to = target - hp;
    const float dist = length(to);
    if (!(dist > 0.0f)) return false;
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
  return true;
}

}  // namespace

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
  for (std::size_t i = 0; i < primary.rays.size(); ++i) {
    Ray r;
    Hit h;
    if (!make_secondary(type, bvh, view, primary.rays[i], i, primary.light, opt, scene_size, r, h)) {
      ++out.not_generated;
      continue;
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

RayGenerator::RayGenerator(RayType type, const Scene& scene, const Bvh& bvh, const SceneView& view,
                           const RayOptions& opt)
    : type_(type), bvh_(&bvh), view_(&view), opt_(opt), camera_(batch_camera(scene, opt)),
      light_(batch_light(scene, opt)) {
  check_image(opt);
  primaries_ = uint64_t(opt.width) * opt.height * opt.spp;
}

RayBatch RayGenerator::empty_batch() const {
  RayBatch b;
  b.type = type_;
  b.width = opt_.width;
  b.height = opt_.height;
  b.spp = opt_.spp;
  b.seed = opt_.seed;
  b.camera = camera_;
  b.light = light_;
  return b;
}

void RayGenerator::append(uint64_t begin, uint64_t end, RayBatch& out) const {
  TS_ASSERT(begin <= end && end <= primaries_,
            fmt::format("primaries [{}, {}) of a batch of {}", begin, end, primaries_));
  const PrimaryCamera cam(camera_, opt_);
  const float scene_size = length(bvh_->bounds.extent());
  const uint32_t spp = opt_.spp;
  for (uint64_t i = begin; i < end; ++i) {
    const uint32_t pix = static_cast<uint32_t>(i / spp);
    const Ray pr = cam.ray(pix % opt_.width, pix / opt_.width, static_cast<uint32_t>(i % spp));
    if (type_ == RayType::Primary) {
      out.rays.push_back(pr);
      out.pixel.push_back(pix);
      continue;
    }
    Ray r;
    Hit h;
    if (!make_secondary(type_, *bvh_, *view_, pr, i, light_, opt_, scene_size, r, h)) {
      ++out.not_generated;
      continue;
    }
    out.rays.push_back(r);
    out.pixel.push_back(pix);
    out.resume.push_back(resume_new_ray(h.leaf, h.leaf_key));
    out.origin_prim.push_back(h.prim);
  }
}

RayGenerator::Count RayGenerator::count(unsigned threads) const {
  Count total;
  if (type_ == RayType::Primary) {
    total.rays = primaries_;
    return total;
  }
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  // Ranges of 4096 primaries handed out in turn; each thread keeps one batch
  // (a few hundred KB) and clears it after each range.
  constexpr uint64_t kRange = 4096;
  std::atomic<uint64_t> next{0};
  std::vector<Count> part(threads);
  auto work = [&](unsigned t) {
    RayBatch b = empty_batch();
    for (;;) {
      const uint64_t begin = next.fetch_add(kRange);
      if (begin >= primaries_) return;
      b.rays.clear();
      b.pixel.clear();
      b.resume.clear();
      b.origin_prim.clear();
      b.not_generated = 0;
      append(begin, std::min(primaries_, begin + kRange), b);
      part[t].rays += b.rays.size();
      part[t].not_generated += b.not_generated;
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
  for (const Count& c : part) {
    total.rays += c.rays;
    total.not_generated += c.not_generated;
  }
  return total;
}

}  // namespace ts
