// Procedural scenes: default, hairball, deep, grid, tetra, plates. Every one is a pure
// function of its spec: geometry is computed in double from a fixed PRNG and
// libm-free trigonometry (procedural.h), then rounded to float once per vertex,
// so two builds are byte-identical and a vertex shared by two triangles has
// the same bits in both.
#include "scene/procedural.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "scene/scene.h"

namespace ts {
namespace procedural {

// ---------------------------------------------------------------------------
// Deterministic sine and cosine.

namespace {
constexpr double kPi = 3.14159265358979323846;
// pi/2 split so that k * kPio2Hi is exact for |k| < 2^20 (Cody and Waite).
constexpr double kPio2Hi = 1.57079632673412561417e+00;
constexpr double kPio2Lo = 6.07710050650619224932e-11;
constexpr double kTwoOverPi = 6.36619772367581382433e-01;

double sin_poly(double r) {  // |r| <= pi/4: r - r^3/3! + r^5/5! - ... + r^15/15!
  const double r2 = r * r;
  double p = -1.0 / 1307674368000.0;  // -1/15!
  p = p * r2 + 1.0 / 6227020800.0;    // 1/13!
  p = p * r2 - 1.0 / 39916800.0;      // -1/11!
  p = p * r2 + 1.0 / 362880.0;        // 1/9!
  p = p * r2 - 1.0 / 5040.0;          // -1/7!
  p = p * r2 + 1.0 / 120.0;           // 1/5!
  p = p * r2 - 1.0 / 6.0;             // -1/3!
  return r + r * r2 * p;
}

double cos_poly(double r) {  // |r| <= pi/4: 1 - r^2/2! + ... + r^16/16!
  const double r2 = r * r;
  double p = 1.0 / 20922789888000.0;  // 1/16!
  p = p * r2 - 1.0 / 87178291200.0;   // 1/14!
  p = p * r2 + 1.0 / 479001600.0;     // 1/12!
  p = p * r2 - 1.0 / 3628800.0;       // 1/10!
  p = p * r2 + 1.0 / 40320.0;         // 1/8!
  p = p * r2 - 1.0 / 720.0;
  p = p * r2 + 1.0 / 24.0;
  p = p * r2 - 0.5;
  return 1.0 + r2 * p;
}

/// x = k * pi/2 + r with |r| <= pi/4 (up to rounding); returns k mod 4.
int reduce(double x, double& r) {
  const double k = std::floor(x * kTwoOverPi + 0.5);
  r = (x - k * kPio2Hi) - k * kPio2Lo;
  return int(int64_t(k) & 3);
}
}  // namespace

double det_sin(double x) {
  double r;
  switch (reduce(x, r)) {
    case 0: return sin_poly(r);
    case 1: return cos_poly(r);
    case 2: return -sin_poly(r);
    default: return -cos_poly(r);
  }
}

double det_cos(double x) {
  double r;
  switch (reduce(x, r)) {
    case 0: return cos_poly(r);
    case 1: return -sin_poly(r);
    case 2: return -cos_poly(r);
    default: return sin_poly(r);
  }
}

// ---------------------------------------------------------------------------
// Parameters.

Params::Params(const std::string& spec) : spec_(spec) {
  const std::size_t colon = spec.find(':');
  name_ = spec.substr(0, colon);
  if (colon == std::string::npos) return;
  const std::string rest = spec.substr(colon + 1);
  std::size_t pos = 0;
  while (pos <= rest.size()) {
    std::size_t comma = rest.find(',', pos);
    if (comma == std::string::npos) comma = rest.size();
    const std::string item = rest.substr(pos, comma - pos);
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw UserError(fmt::format("{}: parameter '{}' is not key=value", spec_, item));
    }
    const std::string key = item.substr(0, eq);
    if (values_.count(key)) throw UserError(fmt::format("{}: parameter '{}' given twice", spec_, key));
    values_[key] = item.substr(eq + 1);
    pos = comma + 1;
  }
}

int64_t Params::integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) {
  known_.insert(key);
  const auto it = values_.find(key);
  if (it == values_.end()) return def;
  const std::string& s = it->second;
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty() || v < lo || v > hi) {
    throw UserError(fmt::format("{}: parameter '{}' must be an integer in {}..{}, got '{}'", spec_, key,
                                lo, hi, s));
  }
  return v;
}

double Params::real(const std::string& key, double def, double lo, double hi) {
  known_.insert(key);
  const auto it = values_.find(key);
  if (it == values_.end()) return def;
  const std::string& s = it->second;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty() || !std::isfinite(v) || v < lo ||
      v > hi) {
    throw UserError(fmt::format("{}: parameter '{}' must be a number in [{:g}, {:g}], got '{}'", spec_,
                                key, lo, hi, s));
  }
  return v;
}

uint64_t Params::seed(const std::string& key, uint64_t def) {
  known_.insert(key);
  const auto it = values_.find(key);
  if (it == values_.end()) return def;
  const std::string& s = it->second;
  uint64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
    throw UserError(fmt::format("{}: parameter '{}' must be an unsigned 64-bit integer, got '{}'",
                                spec_, key, s));
  }
  return v;
}

void Params::finish() const {
  for (const auto& [key, value] : values_) {
    if (!known_.count(key)) {
      std::string known;
      for (const std::string& k : known_) known += (known.empty() ? "" : ", ") + k;
      throw UserError(fmt::format("{}: unknown parameter '{}' for scene '{}' (known: {})", spec_, key,
                                  name_, known));
    }
  }
}

namespace {

// ---------------------------------------------------------------------------
// Geometry helpers, all in double.

struct D3 {
  double x, y, z;
};
D3 operator+(D3 a, D3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
D3 operator-(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
D3 operator*(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 cross(D3 a, D3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
D3 normalized(D3 a) { return a * (1.0 / std::sqrt(dot(a, a))); }

/// A random unit vector by rejection from the cube (no trigonometry).
D3 random_unit(Rng& rng) {
  for (;;) {
    const D3 v{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const double l2 = dot(v, v);
    if (l2 > 1e-4 && l2 <= 1.0) return v * (1.0 / std::sqrt(l2));
  }
}

/// An indexed mesh: vertices are rounded to float once, so triangles that
/// share a vertex index share its bits.
struct Mesh {
  std::vector<D3> v;
  std::vector<std::array<uint32_t, 3>> f;
  uint32_t add(D3 p) {
    v.push_back(p);
    return uint32_t(v.size() - 1);
  }
  void tri(uint32_t a, uint32_t b, uint32_t c) { f.push_back({a, b, c}); }
  void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {  // a b c d counter-clockwise
    tri(a, b, c);
    tri(a, c, d);
  }
};

/// Rotation about the y axis by angle a, then translation.
struct Placement {
  double cos_a = 1, sin_a = 0;
  D3 t{0, 0, 0};
  D3 apply(D3 p) const {
    return {cos_a * p.x + sin_a * p.z + t.x, p.y + t.y, -sin_a * p.x + cos_a * p.z + t.z};
  }
};

class Out {
 public:
  Out(Scene& scene, double scale) : scene_(scene), scale_(scale) {}
  Vec3 round(D3 p) const {
    return {float(p.x * scale_), float(p.y * scale_), float(p.z * scale_)};
  }
  /// Appends MESH, each vertex mapped by XFORM (in double) and rounded once.
  template <class Xform>
  void add(const Mesh& mesh, const Xform& xform) {
    std::vector<Vec3> fv(mesh.v.size());
    for (std::size_t i = 0; i < mesh.v.size(); ++i) fv[i] = round(xform(mesh.v[i]));
    auto& out = scene_.positions;
    for (const auto& t : mesh.f) {
      out.push_back(fv[t[0]]);
      out.push_back(fv[t[1]]);
      out.push_back(fv[t[2]]);
    }
  }
  void add(const Mesh& mesh) {
    add(mesh, [](D3 p) { return p; });
  }
  void camera(D3 eye, D3 target, D3 up, double fov_deg) {
    Camera c;
    c.eye = round(eye);
    c.target = round(target);
    c.up = {float(up.x), float(up.y), float(up.z)};
    c.fov_y_deg = float(fov_deg);
    scene_.camera = c;
  }

 private:
  Scene& scene_;
  double scale_;
};

/// Unit icosphere: an icosahedron with each face split into 4, SUBDIV times,
/// new vertices pushed onto the sphere. Edge midpoints are cached so that
/// neighbouring faces share them.
Mesh icosphere(int subdiv) {
  Mesh m;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  const D3 base[12] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                       {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const D3& p : base) m.add(normalized(p));
  m.f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
         {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
         {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int s = 0; s < subdiv; ++s) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      const uint32_t i = m.add(normalized(m.v[key.first] + m.v[key.second]));
      mid.emplace(key, i);
      return i;
    };
    std::vector<std::array<uint32_t, 3>> faces;
    faces.reserve(m.f.size() * 4);
    for (const auto& f : m.f) {
      const uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      faces.push_back({f[0], a, c});
      faces.push_back({f[1], b, a});
      faces.push_back({f[2], c, b});
      faces.push_back({a, b, c});
    }
    m.f = std::move(faces);
  }
  return m;
}

/// Box [lo, hi] with each face an n x n grid of quads, outward winding.
/// Vertices sit on an integer lattice, so faces that meet share them.
Mesh box(D3 lo, D3 hi, int n) {
  Mesh m;
  std::map<std::array<int, 3>, uint32_t> index;
  auto vert = [&](int i, int j, int k) {
    const std::array<int, 3> key{i, j, k};
    const auto it = index.find(key);
    if (it != index.end()) return it->second;
    const D3 p{lo.x + (hi.x - lo.x) * (double(i) / n), lo.y + (hi.y - lo.y) * (double(j) / n),
               lo.z + (hi.z - lo.z) * (double(k) / n)};
    const uint32_t id = m.add(p);
    index.emplace(key, id);
    return id;
  };
  // For each axis a and side s (0: low, 1: high), the face's two in-plane axes
  // (u, v) ordered so that u x v points outward.
  for (int a = 0; a < 3; ++a) {
    for (int s = 0; s < 2; ++s) {
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          auto at = [&](int du, int dv) {
            std::array<int, 3> c{};
            c[a] = s * n;
            c[u] = i + du;
            c[v] = j + dv;
            return vert(c[0], c[1], c[2]);
          };
          if (s == 1) {
            m.quad(at(0, 0), at(1, 0), at(1, 1), at(0, 1));
          } else {
            m.quad(at(0, 0), at(0, 1), at(1, 1), at(1, 0));
          }
        }
      }
    }
  }
  return m;
}

/// Closed cylinder along +y from y = 0 to HEIGHT: SIDES around, SEGS rings
/// high, capped by fans.
Mesh cylinder(double radius, double height, int sides, int segs) {
  Mesh m;
  std::vector<double> cs(sides), sn(sides);
  for (int i = 0; i < sides; ++i) {
    const double a = 2.0 * kPi * i / sides;
    cs[i] = det_cos(a);
    sn[i] = det_sin(a);
  }
  for (int h = 0; h <= segs; ++h) {
    const double y = height * h / segs;
    for (int i = 0; i < sides; ++i) m.add({radius * cs[i], y, radius * sn[i]});
  }
  auto ring = [&](int h, int i) { return uint32_t(h * sides + (i % sides)); };
  for (int h = 0; h < segs; ++h) {
    for (int i = 0; i < sides; ++i) m.quad(ring(h, i), ring(h + 1, i), ring(h + 1, i + 1), ring(h, i + 1));
  }
  const uint32_t bottom = m.add({0, 0, 0}), top = m.add({0, height, 0});
  for (int i = 0; i < sides; ++i) {
    m.tri(bottom, ring(0, i), ring(0, i + 1));
    m.tri(top, ring(segs, i + 1), ring(segs, i));
  }
  return m;
}

/// A flat n x n grid of quads in the plane y = 0 over [-half, half]^2, facing +y.
Mesh ground(double half, int n) {
  Mesh m;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) m.add({-half + 2 * half * i / n, 0, -half + 2 * half * j / n});
  }
  auto at = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) m.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
  }
  return m;
}

// ---------------------------------------------------------------------------
// The scenes.

/// Ground plane with a seeded field of spheres, boxes and thin columns.
void make_default(Params& p, Scene& scene) {
  const uint64_t seed = p.seed();
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  p.finish();
  Out out(scene, scale);
  Rng rng(seed ^ 0x64656661756c74ull);  // "default"

  out.add(ground(50.0, 48));

  struct Disk {
    double x, z, r;
  };
  std::vector<Disk> taken;
  // A free spot of footprint radius R inside the field, tried a fixed number
  // of times; the last try is kept when none is free, so the PRNG sequence
  // (and hence the scene) is the same whatever happens.
  auto place = [&](double r, double extent) {
    double x = 0, z = 0;
    for (int attempt = 0; attempt < 64; ++attempt) {
      x = rng.uniform(-extent, extent);
      z = rng.uniform(-extent, extent);
      bool free = true;
      for (const Disk& d : taken) {
        const double dx = d.x - x, dz = d.z - z, rr = d.r + r + 0.2;
        if (dx * dx + dz * dz < rr * rr) {
          free = false;
          break;
        }
      }
      if (free) break;
    }
    taken.push_back({x, z, r});
    return std::pair<double, double>(x, z);
  };

  const Mesh sphere3 = icosphere(3), sphere2 = icosphere(2);
  // Columns first (they are few and tall), then big spheres, boxes, small spheres.
  for (int i = 0; i < 16; ++i) {
    const double r = rng.uniform(0.15, 0.35), h = rng.uniform(8.0, 20.0);
    const auto spot = place(r, 42.0);
    const double x = spot.first, z = spot.second;
    const Mesh c = cylinder(r, h, 24, 16);
    out.add(c, [&](D3 q) { return D3{q.x + x, q.y, q.z + z}; });
  }
  for (int i = 0; i < 60; ++i) {
    const double u = rng.uniform();
    const double r = 0.6 + 2.8 * u * u;  // many small, a few big
    const auto spot = place(r, 44.0);
    const double x = spot.first, z = spot.second;
    out.add(sphere3, [&](D3 q) { return D3{q.x * r + x, q.y * r + r, q.z * r + z}; });
  }
  for (int i = 0; i < 120; ++i) {
    const double sx = rng.uniform(0.5, 4.0), sy = rng.uniform(0.3, 3.0), sz = rng.uniform(0.5, 4.0);
    const double yaw = rng.uniform(0.0, kPi);
    const auto spot = place(0.5 * std::sqrt(sx * sx + sz * sz), 44.0);
    const double x = spot.first, z = spot.second;
    const Mesh b = box({-sx / 2, 0, -sz / 2}, {sx / 2, sy, sz / 2}, 4);
    Placement pl;
    pl.cos_a = det_cos(yaw);
    pl.sin_a = det_sin(yaw);
    pl.t = {x, 0, z};
    out.add(b, [&](D3 q) { return pl.apply(q); });
  }
  for (int i = 0; i < 80; ++i) {
    const double r = rng.uniform(0.25, 0.9);
    const auto spot = place(r, 46.0);
    const double x = spot.first, z = spot.second;
    // One in four floats above the ground.
    const double lift = rng.below(4) == 0 ? rng.uniform(2.0, 10.0) : 0.0;
    out.add(sphere2, [&](D3 q) { return D3{q.x * r + x, q.y * r + r + lift, q.z * r + z}; });
  }
  out.camera({0, 18, 62}, {0, 2, 0}, {0, 1, 0}, 45.0);
}

/// Thin tubes wandering inside the unit cube.
void make_hairball(Params& p, Scene& scene) {
  const uint64_t seed = p.seed();
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  const int tubes = int(p.integer("tubes", 1024, 1, 1000000));
  const int segments = int(p.integer("segments", 8, 1, 1000));
  const int sides = int(p.integer("sides", 6, 3, 64));
  const double radius = p.real("radius", 0.003, 1e-6, 0.1);
  p.finish();
  if (double(tubes) * segments * sides * 2 > 50e6) {
    throw UserError(fmt::format("{}: {} tubes x {} segments x {} sides is over 50 million triangles",
                                scene.name, tubes, segments, sides));
  }
  Out out(scene, scale);
  Rng rng(seed ^ 0x68616972ull);  // "hair"
  const double seg_len = 0.12;
  std::vector<double> cs(sides), sn(sides);
  for (int i = 0; i < sides; ++i) {
    cs[i] = det_cos(2.0 * kPi * i / sides);
    sn[i] = det_sin(2.0 * kPi * i / sides);
  }
  std::vector<D3> pts(segments + 1), dirs(segments);
  for (int t = 0; t < tubes; ++t) {
    // A random walk that turns a little each step and bounces off the walls.
    pts[0] = {rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.95)};
    D3 dir = random_unit(rng);
    for (int s = 0; s < segments; ++s) {
      dir = normalized(dir + random_unit(rng) * 0.6);
      D3 q = pts[s] + dir * seg_len;
      double* qc[3] = {&q.x, &q.y, &q.z};
      double* dc[3] = {&dir.x, &dir.y, &dir.z};
      const double lo = radius, hi = 1.0 - radius;
      for (int a = 0; a < 3; ++a) {
        if (*qc[a] < lo) {
          *qc[a] = 2 * lo - *qc[a];
          *dc[a] = -*dc[a];
        } else if (*qc[a] > hi) {
          *qc[a] = 2 * hi - *qc[a];
          *dc[a] = -*dc[a];
        }
        *qc[a] = std::clamp(*qc[a], lo, hi);
      }
      pts[s + 1] = q;
      dirs[s] = normalized(pts[s + 1] - pts[s]);
    }
    // Rings with a parallel-transported frame, so the tube does not twist.
    Mesh m;
    D3 u{0, 0, 0};
    for (int k = 0; k <= segments; ++k) {
      D3 tan = k == 0 ? dirs[0] : (k == segments ? dirs[segments - 1] : dirs[k - 1] + dirs[k]);
      if (dot(tan, tan) < 1e-20) tan = dirs[std::min(k, segments - 1)];
      tan = normalized(tan);
      if (k == 0) {
        const D3 ref = std::fabs(tan.x) < 0.9 ? D3{1, 0, 0} : D3{0, 1, 0};
        u = normalized(cross(tan, ref));
      } else {
        D3 w = u - tan * dot(u, tan);
        if (dot(w, w) < 1e-20) w = cross(tan, std::fabs(tan.x) < 0.9 ? D3{1, 0, 0} : D3{0, 1, 0});
        u = normalized(w);
      }
      const D3 v = cross(tan, u);
      for (int i = 0; i < sides; ++i) m.add(pts[k] + u * (radius * cs[i]) + v * (radius * sn[i]));
    }
    auto ring = [&](int k, int i) { return uint32_t(k * sides + (i % sides)); };
    for (int k = 0; k < segments; ++k) {
      for (int i = 0; i < sides; ++i) m.quad(ring(k, i), ring(k, i + 1), ring(k + 1, i + 1), ring(k + 1, i));
    }
    out.add(m);
  }
  out.camera({0.5, 0.5, 2.6}, {0.5, 0.5, 0.5}, {0, 1, 0}, 40.0);
}

}  // namespace

// Tetrahedra per object of `deep`, smallest object (b = 0) first. Object b is
// a cluster of that many small tetrahedra at distance kDeepRatio^-b (times a
// common factor) from the origin along axis b % 3. The counts were found by a
// bottom-up search against Embree 3.13.5's binned SAH builder
// (rtcBuildBVH, RTC_BUILD_QUALITY_MEDIUM, sahBlockSize 1, leaves of up to 4,
// as sim/bvh builds): for each b the smallest count with which the split of
// the node holding objects 0..b peels off object b alone, checked at ratios
// 0.59, 0.60 and 0.61 and three absolute scales. A node's split depends only
// on the primitives in it, so the tree is a chain of one object per level and
// levels + 1 objects give depth levels (checked with build_bvh for every
// levels = 1..120 at scales 1e-9..1e9 where the range check below lets them
// through). With equal counts the SAH soon splits off two or more objects at
// once unless the ratio shrinks as the number of objects below grows (about
// 0.4 for 70 levels, 1e-28 of range: too much for float SAH areas once scale=
// moves it by 1e6); growing the counts of the larger objects keeps it at 0.6.
const std::vector<uint32_t>& deep_object_counts() {
  static const std::vector<uint32_t> counts = {
      1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 3, 3, 7,
      4, 4, 7, 4, 5, 5, 5, 5, 8, 6, 6, 5, 11, 7, 15, 8,
      13, 20, 13, 15, 39, 17, 20, 5, 34, 20, 57, 20, 44, 50, 34, 34,
      84, 39, 50, 20, 95, 50, 121, 50, 107, 50, 137, 84, 250, 84, 155, 121,
      175, 107, 250, 137, 250, 250, 250, 197, 250, 318, 318, 282, 282, 403, 454, 454,
      454, 454, 511, 511, 647, 575, 647, 728, 728, 728, 819, 1038, 922, 1314, 819, 1314,
      1168, 1664, 1168, 1664, 1168, 2106, 1872, 2370, 1479, 2667, 2106, 3377, 3377, 3001, 2106, 3377,
      4275, 4275, 4275, 3377, 4810, 4810, 6851, 4275, 9756, 3377,
  };
  return counts;
}

namespace {

constexpr double kDeepRatio = 0.6;
constexpr double kDeepCluster = 0.35;  // cluster size / distance from the origin

void make_deep(Params& p, Scene& scene) {
  const uint64_t seed = p.seed();
  (void)seed;  // the chain is fixed; seed is accepted like every scene's
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  const std::vector<uint32_t>& counts = deep_object_counts();
  const int max_levels = std::min(120, int(counts.size()) - 1);
  const int levels = int(p.integer("levels", 70, 1, max_levels));
  p.finish();
  const int objects = levels + 1;
  // Distances from the origin: d_b = top * ratio^(objects-1-b), by repeated
  // multiplication (std::pow may differ in the last bit between libraries).
  std::vector<double> dist(objects);
  dist[objects - 1] = 1.0;
  for (int b = objects - 2; b >= 0; --b) dist[b] = dist[b + 1] * kDeepRatio;
  // Centre the range on 1 (geometric mean) so that scale= has room both ways.
  const double top = 1.0 / std::sqrt(dist[0]);
  for (double& d : dist) d *= top;
  const double smallest = dist[0] * kDeepCluster * scale, largest = dist[objects - 1] * scale;
  // Embree computes SAH costs in float as area x count: a box side under
  // ~1e-18 underflows (Embree flushes denormals), one over ~1e16 overflows
  // once multiplied by 1e5 primitives.
  if (smallest < 1e-18 || largest > 1e16) {
    throw UserError(fmt::format(
        "{}: {} levels at scale {:g} span sizes {:.1e}..{:.1e}, outside 1e-18..1e16 where float "
        "SAH areas stay finite and non-zero; use fewer levels or a scale nearer 1",
        scene.name, levels, scale, smallest, largest));
  }
  Out out(scene, scale);
  Mesh m;
  for (int b = 0; b < objects; ++b) {
    // A cluster of counts[b] tetrahedra on a k x k x k lattice filling the cube
    // of side d * kDeepCluster in the corner of [0, d] along axis b % 3.
    const double d = dist[b];
    const int axis = b % 3;
    const double size = d * kDeepCluster;
    double lo[3] = {0, 0, 0};
    lo[axis] = d - size;
    const uint32_t cnt = counts[b];
    int k = 1;
    while (uint32_t(k) * k * k < cnt) ++k;
    const double cell = size / k, s = cell * 0.8;
    uint32_t placed = 0;
    for (int a = 0; a < k && placed < cnt; ++a) {
      for (int bb = 0; bb < k && placed < cnt; ++bb) {
        for (int c = 0; c < k && placed < cnt; ++c, ++placed) {
          const D3 o{lo[0] + a * cell, lo[1] + bb * cell, lo[2] + c * cell};
          const uint32_t v0 = m.add(o), v1 = m.add(o + D3{s, 0, 0}), v2 = m.add(o + D3{0, s, 0}),
                         v3 = m.add(o + D3{0, 0, s});
          m.tri(v0, v2, v1);
          m.tri(v0, v1, v3);
          m.tri(v0, v3, v2);
          m.tri(v1, v2, v3);
        }
      }
    }
  }
  out.add(m);
  // From just off the corner every chain node's box (all have their low corner
  // at the origin) contains the eye, so primary rays start inside the whole
  // chain and walk it down.
  const double eps = 0.05 * dist[0] * kDeepCluster;
  out.camera({eps, eps, eps}, {eps + 1, eps + 1, eps + 1}, {0, 1, 0}, 100.0);
}

/// n x n separated small quads in the plane z = 0 over [0, 1]^2: a balanced tree.
void make_grid(Params& p, Scene& scene) {
  (void)p.seed();  // a regular grid: seed is accepted and changes nothing
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  const int n = int(p.integer("n", 256, 1, 2048));
  p.finish();
  Out out(scene, scale);
  Mesh m;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x0 = (i + 0.25) / n, x1 = (i + 0.75) / n, y0 = (j + 0.25) / n, y1 = (j + 0.75) / n;
      const uint32_t a = m.add({x0, y0, 0}), b = m.add({x1, y0, 0}), c = m.add({x1, y1, 0}),
                     d = m.add({x0, y1, 0});
      m.quad(a, b, c, d);
    }
  }
  out.add(m);
  out.camera({0.5, 0.5, 1.8}, {0.5, 0.5, 0}, {0, 1, 0}, 40.0);
}

/// A regular tetrahedron inscribed in the unit sphere; subdiv=s splits each
/// face into 4^s and pushes the new vertices onto the sphere. Closed and
/// watertight: every edge's vertices are shared bit for bit.
void make_tetra(Params& p, Scene& scene) {
  const uint64_t seed = p.seed();
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  const int subdiv = int(p.integer("subdiv", 0, 0, 9));
  p.finish();
  Out out(scene, scale);
  Mesh m;
  const double k = 1.0 / std::sqrt(3.0);
  m.add({k, k, k});
  m.add({k, -k, -k});
  m.add({-k, k, -k});
  m.add({-k, -k, k});
  m.f = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};  // outward
  for (int s = 0; s < subdiv; ++s) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      const uint32_t i = m.add(normalized(m.v[key.first] + m.v[key.second]));
      mid.emplace(key, i);
      return i;
    };
    std::vector<std::array<uint32_t, 3>> faces;
    faces.reserve(m.f.size() * 4);
    for (const auto& f : m.f) {
      const uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      faces.push_back({f[0], a, c});
      faces.push_back({f[1], b, a});
      faces.push_back({f[2], c, b});
      faces.push_back({a, b, c});
    }
    m.f = std::move(faces);
  }
  if (seed == 0) {
    out.add(m);
  } else {
    // A random rotation: a uniform unit quaternion by rejection from the 4-ball.
    Rng rng(seed ^ 0x7465747261ull);  // "tetra"
    double q[4];
    for (;;) {
      double l2 = 0;
      for (double& c : q) {
        c = rng.uniform(-1, 1);
        l2 += c * c;
      }
      if (l2 > 1e-4 && l2 <= 1.0) {
        const double inv = 1.0 / std::sqrt(l2);
        for (double& c : q) c *= inv;
        break;
      }
    }
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                            {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                            {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    out.add(m, [&](D3 v) {
      return D3{r[0][0] * v.x + r[0][1] * v.y + r[0][2] * v.z, r[1][0] * v.x + r[1][1] * v.y + r[1][2] * v.z,
                r[2][0] * v.x + r[2][1] * v.y + r[2][2] * v.z};
    });
  }
  out.camera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 45.0);
}

/// Flat axis-aligned plates, the way CAD assemblies have them (the
/// 2CylinderEngine sample model is full of such parts): a grid of n x n
/// rectangular plates in a plane x = const, each tessellated on its own as a
/// fan around its centre with 1 to 3 segments per side, so that neighbouring
/// rims meet in T-junctions instead of shared vertices; `layers` such grids
/// stacked behind one another in x; and `copies` instanced copies of the whole
/// stack, copy c turned by c quarter turns about the y axis (plates in
/// x = const become plates in z = const) and moved by an offset that floats
/// cannot hold exactly, so that copies never share vertex bits. With dup=1
/// every plate is there twice with the same floats (an exactly overlapping
/// instance); with overlap=1 every other plate has a coplanar partner moved by
/// half a plate within its plane (faces sharing a plane and overlapping
/// partly). The scene's camera looks at it from `distance` times its radius,
/// so that primary rays start far from plates about one unit across, as in a
/// whole-assembly view of a CAD model.
void make_plates(Params& p, Scene& scene) {
  const uint64_t seed = p.seed();
  const double scale = p.real("scale", 1.0, 1e-9, 1e9);
  const int n = int(p.integer("n", 12, 1, 200));
  const int layers = int(p.integer("layers", 3, 1, 16));
  const int copies = int(p.integer("copies", 2, 1, 4));
  const bool dup = p.integer("dup", 0, 0, 1) != 0;
  const bool overlap = p.integer("overlap", 0, 0, 1) != 0;
  const double distance = p.real("distance", 30.0, 2.0, 1e4);
  p.finish();
  Out out(scene, scale);
  Rng rng(seed ^ 0x706c61746573ull);  // "plates"
  const double gap = 0.1;  // between layers, in plate widths
  struct Plate {
    double x, y0, y1, z0, z1;
    int segs;
  };
  std::vector<Plate> plates;
  for (int l = 0; l < layers; ++l) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        // Every plate reaches its right and upper neighbour's rim exactly;
        // some start a little after the left one's end (a gap to see through).
        Plate pl;
        pl.x = -gap * l;
        pl.y0 = i + (rng.below(3) == 0 ? rng.uniform(0.0, 0.08) : 0.0);
        pl.y1 = i + 1.0;
        pl.z0 = j + (rng.below(3) == 0 ? rng.uniform(0.0, 0.08) : 0.0);
        pl.z1 = j + 1.0;
        pl.segs = 1 + int(rng.below(3));
        plates.push_back(pl);
        if (overlap && ((i + j) & 1)) {
          Plate o = pl;
          o.y0 += 0.5;
          o.y1 += 0.5;
          o.z0 += 0.5;
          o.z1 += 0.5;
          o.segs = 1 + int(rng.below(3));
          plates.push_back(o);
        }
      }
    }
  }
  Mesh m;
  for (const Plate& pl : plates) {
    // Boundary points counter-clockwise (seen from +x), segs per side, then a
    // fan around the centre.
    std::vector<uint32_t> ring;
    const double ys[4] = {pl.y0, pl.y1, pl.y1, pl.y0}, zs[4] = {pl.z0, pl.z0, pl.z1, pl.z1};
    for (int side = 0; side < 4; ++side) {
      const int nxt = (side + 1) % 4;
      for (int k = 0; k < pl.segs; ++k) {
        const double f = double(k) / pl.segs;
        ring.push_back(m.add({pl.x, ys[side] + (ys[nxt] - ys[side]) * f, zs[side] + (zs[nxt] - zs[side]) * f}));
      }
    }
    const uint32_t c = m.add({pl.x, 0.5 * (pl.y0 + pl.y1), 0.5 * (pl.z0 + pl.z1)});
    for (std::size_t k = 0; k < ring.size(); ++k) m.tri(c, ring[k], ring[(k + 1) % ring.size()]);
  }
  for (int cpy = 0; cpy < copies; ++cpy) {
    // c quarter turns about y, exact in double; then an offset of thirds.
    const int q = cpy % 4;
    const double ca = q == 0 ? 1 : (q == 2 ? -1 : 0), sa = q == 1 ? 1 : (q == 3 ? -1 : 0);
    const D3 t{cpy * (n + 1.0) / 3.0, cpy / 3.0, cpy * (n + 2.0) / 3.0};
    auto place = [&](D3 v) { return D3{ca * v.x + sa * v.z + t.x, v.y + t.y, -sa * v.x + ca * v.z + t.z}; };
    out.add(m, place);
    if (dup) out.add(m, place);
  }
  // Camera: from the direction of auto_camera, `distance` radii away, with a
  // field of view that frames the radius (2 atan(1/distance) is about
  // 114.6 / distance degrees; 120 / distance leaves a margin and needs no
  // library trigonometry).
  Aabb b;
  for (const Vec3& v : scene.positions) b.grow(v);
  const D3 lo{b.lo.x, b.lo.y, b.lo.z}, hi{b.hi.x, b.hi.y, b.hi.z};
  const D3 centre = (lo + hi) * (0.5 / scale);
  const double radius = 0.5 * std::sqrt(dot(hi - lo, hi - lo)) / scale;
  const D3 dir = normalized(D3{0.55, 0.45, 0.70});
  out.camera(centre + dir * (distance * radius), centre, {0, 1, 0}, std::min(120.0, 120.0 / distance));
}

using Maker = void (*)(Params&, Scene&);
const std::vector<std::pair<std::string, Maker>>& makers() {
  static const std::vector<std::pair<std::string, Maker>> m = {
      {"default", make_default}, {"hairball", make_hairball}, {"deep", make_deep},
      {"grid", make_grid},       {"tetra", make_tetra},       {"plates", make_plates}};
  return m;
}

}  // namespace
}  // namespace procedural

std::vector<std::string> procedural_scene_names() {
  std::vector<std::string> names;
  for (const auto& [name, maker] : procedural::makers()) names.push_back(name);
  return names;
}

Scene make_procedural(const std::string& spec) {
  procedural::Params params(spec);
  for (const auto& [name, maker] : procedural::makers()) {
    if (name != params.name()) continue;
    Scene scene;
    scene.name = spec;
    scene.source = "procedural";
    maker(params, scene);
    finalize_scene(scene);
    return scene;
  }
  std::string names;
  for (const std::string& n : procedural_scene_names()) names += (names.empty() ? "" : ", ") + n;
  throw UserError(fmt::format(
      "{}: no such file, and not a procedural scene (procedural scenes: {}; files: .gltf, .glb, .obj)",
      spec, names));
}

}  // namespace ts
