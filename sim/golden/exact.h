#pragma once
// Exact arithmetic on float inputs, for judging a ray's answer (host only).
//
// Every finite float is a dyadic rational m * 2^e with an integer m of at
// most 24 bits and e >= -149. Sums, differences and products of dyadic
// rationals are dyadic rationals again, so the predicates below are computed
// with no rounding at all: an arbitrary-precision integer mantissa and an
// integer exponent (Dyadic). Quotients are never formed: a distance
// t = num / den is kept as the pair and compared by cross-multiplying. This
// is slow (a few microseconds a predicate) and is used only where the check
// must decide who is right; the traversal core has its own, fast, exact
// predicate (core/exact.h), which the tests compare against this one.
#include <cstdint>
#include <string>
#include <vector>

#include "core/ray.h"
#include "core/vec.h"

namespace ts::exact {

/// A signed integer of any size: sign and magnitude, base 2^32, little endian.
class BigInt {
 public:
  BigInt() = default;
  explicit BigInt(int64_t v);
  int sign() const { return mag_.empty() ? 0 : (neg_ ? -1 : 1); }
  BigInt operator-() const;
  friend BigInt operator+(const BigInt& a, const BigInt& b);
  friend BigInt operator-(const BigInt& a, const BigInt& b);
  friend BigInt operator*(const BigInt& a, const BigInt& b);
  BigInt shifted_left(uint32_t bits) const;
  /// This times 2^e as a double, to within about one unit in its last place
  /// (and without overflow on the way); for words and filters, never for a
  /// decision.
  double to_double(int64_t e = 0) const;
  std::size_t bits() const;

 private:
  static int compare_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b);
  static std::vector<uint32_t> add_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b);
  static std::vector<uint32_t> sub_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b);  // |a| >= |b|
  void trim();
  bool neg_ = false;
  std::vector<uint32_t> mag_;
};

/// m * 2^e, exactly.
struct Dyadic {
  BigInt m;
  int32_t e = 0;
  int sign() const { return m.sign(); }
  double to_double() const;
};
Dyadic from_float(float f);  ///< f must be finite
Dyadic operator+(const Dyadic& a, const Dyadic& b);
Dyadic operator-(const Dyadic& a, const Dyadic& b);
Dyadic operator*(const Dyadic& a, const Dyadic& b);

/// Sign of d . ((p - o) x (q - o)): which side of the ray (origin o,
/// direction d) the directed edge p -> q passes. All inputs are the floats
/// as given, taken exactly.
int orient_ray(Vec3 o, Vec3 d, Vec3 p, Vec3 q);

/// Sign of ((b - a) x (c - a)) . (x - a): which side of the plane through
/// a, b, c the point x lies (0: in the plane).
int orient3d(Vec3 a, Vec3 b, Vec3 c, Vec3 x);

/// The ray against one triangle, exactly: hit when the three edge functions
/// orient_ray of the edges bc, ca, ab have no two opposite signs and are not
/// all zero (the line meets the closed triangle, the triangle is not seen
/// edge-on), and the plane's distance t = num / den lies in [tmin, tmax).
struct RayTriangle {
  int edge[3] = {0, 0, 0};  ///< signs of the edge functions of bc, ca, ab
  bool inside = false;      ///< the line meets the closed triangle
  bool parallel = false;    ///< den == 0: the ray is parallel to the plane
  bool in_range = false;    ///< tmin <= t < tmax
  bool hit = false;         ///< inside, not parallel and in range
  Dyadic num, den;          ///< t = num / den (den != 0 unless parallel)
  double t_approx = 0;      ///< num / den to double precision, for words
};
RayTriangle ray_triangle(const Ray& r, Vec3 a, Vec3 b, Vec3 c);

/// Sign of t(x) - t(y) for two non-parallel results.
int compare_t(const RayTriangle& x, const RayTriangle& y);
/// Sign of t(x) - f.
int compare_t(const RayTriangle& x, float f);

}  // namespace ts::exact
