#pragma once
// Minimal float vector math shared by host and device code. Every operation is
// written out so that, with FMA contraction off on both compilers
// (-ffp-contract=off, nvcc --fmad=false), host and device round identically.
#include <cmath>

#include "core/platform.h"

namespace ts {

struct Vec3 {
  float x, y, z;
  TS_HD float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  TS_HD float& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
};
static_assert(sizeof(Vec3) == 12);

TS_HD TS_INLINE Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
TS_HD TS_INLINE Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
TS_HD TS_INLINE Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
TS_HD TS_INLINE Vec3 operator*(float s, Vec3 a) { return {a.x * s, a.y * s, a.z * s}; }
TS_HD TS_INLINE float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
TS_HD TS_INLINE Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
TS_HD TS_INLINE float length(Vec3 a) { return sqrtf(dot(a, a)); }
TS_HD TS_INLINE Vec3 normalize(Vec3 a) { return a * (1.0f / length(a)); }
TS_HD TS_INLINE Vec3 vmin(Vec3 a, Vec3 b) { return {fminf(a.x, b.x), fminf(a.y, b.y), fminf(a.z, b.z)}; }
TS_HD TS_INLINE Vec3 vmax(Vec3 a, Vec3 b) { return {fmaxf(a.x, b.x), fmaxf(a.y, b.y), fmaxf(a.z, b.z)}; }

/// Axis-aligned box; an empty box has lo > hi.
struct Aabb {
  Vec3 lo{INFINITY, INFINITY, INFINITY};
  Vec3 hi{-INFINITY, -INFINITY, -INFINITY};
  TS_HD void grow(Vec3 p) { lo = vmin(lo, p); hi = vmax(hi, p); }
  TS_HD void grow(const Aabb& b) { lo = vmin(lo, b.lo); hi = vmax(hi, b.hi); }
  TS_HD bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
  TS_HD bool contains(const Aabb& b) const {
    return lo.x <= b.lo.x && lo.y <= b.lo.y && lo.z <= b.lo.z && hi.x >= b.hi.x && hi.y >= b.hi.y &&
           hi.z >= b.hi.z;
  }
  TS_HD Vec3 extent() const { return hi - lo; }
  TS_HD Vec3 center() const { return (lo + hi) * 0.5f; }
};

}  // namespace ts
