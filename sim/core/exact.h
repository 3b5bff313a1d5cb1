#pragma once
// The exact edge predicate of the triangle test (core/ray.h): which side of
// a ray an edge passes, decided without rounding error, on the host and on
// the device. The float test decides almost every case by itself and calls
// this only when its own error bound cannot tell the sign.
//
// What is exact and why. For float inputs o (ray origin), d (direction) and
// an edge p -> q, the sign of
//   E = d . ((p - o) x (q - o)) = [d, p, q] + [d, q, o] + [d, o, p],
// with [x, y, z] = x . (y x z), is computed exactly: each triple product is
// six signed terms x_i y_j z_k; x_i y_j of two floats (24-bit significands)
// is exact in a double (48 bits), and times a third float it is split into
// two doubles whose sum is exact (two_product: the rounded product and its
// error, which one fused multiply-add gives exactly; fma() is a correctly
// rounded library call on the host and one instruction on the device, and
// is never a contraction the compiler chose). The 36 doubles are summed with
// Shewchuk's Grow-Expansion ("Adaptive precision floating-point arithmetic
// and fast robust geometric predicates", Discrete Comput. Geom. 18, 1997,
// Theorem 10) with zero elimination: the result is a nonoverlapping
// expansion whose largest component carries the sign of the exact sum.
// No step can overflow or lose bits to underflow for finite floats: the
// largest term is below (2^128)^3 = 2^384 and the smallest nonzero bit of any
// term is 2^(-149*3) = 2^-447, both well inside double's range.
// Requirements: IEEE double with round to nearest even and no fused or
// extended-precision evaluation other than the explicit fma()
// (-ffp-contract=off on the host, --fmad=false on the device, see
// CMakeLists.txt and cuda/CMakeLists.txt).
#include <cmath>

#include "core/platform.h"
#include "core/vec.h"

namespace ts {
namespace exact_detail {

TS_HD TS_INLINE void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bv = x - a;
  const double av = x - bv;
  y = (a - av) + (b - bv);
}

TS_HD TS_INLINE void two_product(double a, double b, double& x, double& y) {
  x = a * b;
  y = fma(a, b, -x);
}

/// e[0..n) += b; returns the new length (zero components dropped).
TS_HD TS_INLINE int grow(double* e, int n, double b) {
  int m = 0;
  double q = b;
  for (int i = 0; i < n; ++i) {
    double s, h;
    two_sum(q, e[i], s, h);
    q = s;
    if (h != 0.0) e[m++] = h;
  }
  if (q != 0.0) e[m++] = q;
  return m;
}

/// e += a * b * c (a, b, c floats; a * b is exact in a double).
TS_HD TS_INLINE int add_term(double* e, int n, float a, float b, float c) {
  double hi, lo;
  two_product(double(a) * double(b), double(c), hi, lo);
  n = grow(e, n, hi);
  return grow(e, n, lo);
}

/// Adds the six terms of [x, y, z] = x . (y x z) to e.
TS_HD TS_INLINE int add_triple(double* e, int n, Vec3 x, Vec3 y, Vec3 z) {
  n = add_term(e, n, x.x, y.y, z.z);
  n = add_term(e, n, -x.x, y.z, z.y);
  n = add_term(e, n, x.y, y.z, z.x);
  n = add_term(e, n, -x.y, y.x, z.z);
  n = add_term(e, n, x.z, y.x, z.y);
  return add_term(e, n, -x.z, y.y, z.x);
}

}  // namespace exact_detail

/// The exact evaluation: 36 doubles summed without rounding (see above).
TS_HD TS_INLINE int orient_ray_sign_exact(Vec3 o, Vec3 d, Vec3 p, Vec3 q) {
  double e[36];
  int n = 0;
  n = exact_detail::add_triple(e, n, d, p, q);
  n = exact_detail::add_triple(e, n, d, q, o);
  n = exact_detail::add_triple(e, n, d, o, p);
  return n == 0 ? 0 : (e[n - 1] > 0.0 ? 1 : -1);
}

/// Sign (-1, 0, +1) of d . ((p - o) x (q - o)), exact for any finite floats.
/// Antisymmetric in p and q exactly, so two triangles that share an edge get
/// opposite signs for it: the test stays watertight. A double evaluation
/// with a rigorous error bound decides first; what it cannot decide (an edge
/// within about 1e-15 of the ray, in practice an edge exactly through it or a
/// zero-length one) goes to the exact sum. TS_COLD: not inlined on the host,
/// where the triangle test calls it rarely and the traversal loop stays
/// small; inlined on the device, where a call costs registers (platform.h).
TS_HD TS_COLD int orient_ray_sign(Vec3 o, Vec3 d, Vec3 p, Vec3 q) {
  // p - o and q - o in double; two_sum's error term says whether each is
  // exact (it is unless a coordinate and the origin's are more than 2^28
  // apart in magnitude).
  double P[3], Q[3];
  bool exact_diff = true;
  for (int i = 0; i < 3; ++i) {
    double err;
    exact_detail::two_sum(double(p[i]), -double(o[i]), P[i], err);
    exact_diff = exact_diff && err == 0.0;
    exact_detail::two_sum(double(q[i]), -double(o[i]), Q[i], err);
    exact_diff = exact_diff && err == 0.0;
  }
  if (exact_diff) {
    // With P and Q exact, E = d . (P x Q) in double is off by at most
    // 5 eps sum_i |d_i| (|P_j Q_k| + |P_k Q_j|), eps = 2^-53 (two roundings in
    // each cross component, three in the dot product; no underflow, the
    // smallest nonzero product being 2^-447); 8 eps leaves margin for the
    // bound's own rounding.
    const double cx = P[1] * Q[2] - P[2] * Q[1], cy = P[2] * Q[0] - P[0] * Q[2], cz = P[0] * Q[1] - P[1] * Q[0];
    const double E = double(d.x) * cx + double(d.y) * cy + double(d.z) * cz;
    const double B = fabs(double(d.x)) * (fabs(P[1] * Q[2]) + fabs(P[2] * Q[1])) +
                     fabs(double(d.y)) * (fabs(P[2] * Q[0]) + fabs(P[0] * Q[2])) +
                     fabs(double(d.z)) * (fabs(P[0] * Q[1]) + fabs(P[1] * Q[0]));
    const double bound = 8.0 * 1.1102230246251565e-16 * B;
    if (E > bound) return 1;
    if (E < -bound) return -1;
  }
  return orient_ray_sign_exact(o, d, p, q);
}

}  // namespace ts
