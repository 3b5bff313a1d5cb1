#include "golden/exact.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"

namespace ts::exact {

BigInt::BigInt(int64_t v) {
  neg_ = v < 0;
  uint64_t m = neg_ ? uint64_t(0) - static_cast<uint64_t>(v) : static_cast<uint64_t>(v);
  while (m) {
    mag_.push_back(static_cast<uint32_t>(m));
    m >>= 32;
  }
}

void BigInt::trim() {
  while (!mag_.empty() && mag_.back() == 0) mag_.pop_back();
  if (mag_.empty()) neg_ = false;
}

int BigInt::compare_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  if (a.size() != b.size()) return a.size() < b.size() ? -1 : 1;
  for (std::size_t i = a.size(); i-- > 0;)
    if (a[i] != b[i]) return a[i] < b[i] ? -1 : 1;
  return 0;
}

std::vector<uint32_t> BigInt::add_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  std::vector<uint32_t> r(std::max(a.size(), b.size()) + 1, 0);
  uint64_t carry = 0;
  for (std::size_t i = 0; i + 1 < r.size(); ++i) {
    const uint64_t s = carry + (i < a.size() ? a[i] : 0u) + (i < b.size() ? b[i] : 0u);
    r[i] = static_cast<uint32_t>(s);
    carry = s >> 32;
  }
  r.back() = static_cast<uint32_t>(carry);
  return r;
}

std::vector<uint32_t> BigInt::sub_mag(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  std::vector<uint32_t> r(a.size(), 0);
  int64_t borrow = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    int64_t s = int64_t(a[i]) - borrow - (i < b.size() ? int64_t(b[i]) : 0);
    borrow = s < 0 ? 1 : 0;
    if (s < 0) s += int64_t(1) << 32;
    r[i] = static_cast<uint32_t>(s);
  }
  if (borrow) TS_PANIC("BigInt::sub_mag with |a| < |b|");
  return r;
}

BigInt BigInt::operator-() const {
  BigInt r = *this;
  if (!r.mag_.empty()) r.neg_ = !r.neg_;
  return r;
}

BigInt operator+(const BigInt& a, const BigInt& b) {
  BigInt r;
  if (a.neg_ == b.neg_) {
    r.mag_ = BigInt::add_mag(a.mag_, b.mag_);
    r.neg_ = a.neg_;
  } else if (BigInt::compare_mag(a.mag_, b.mag_) >= 0) {
    r.mag_ = BigInt::sub_mag(a.mag_, b.mag_);
    r.neg_ = a.neg_;
  } else {
    r.mag_ = BigInt::sub_mag(b.mag_, a.mag_);
    r.neg_ = b.neg_;
  }
  r.trim();
  return r;
}

BigInt operator-(const BigInt& a, const BigInt& b) { return a + (-b); }

BigInt operator*(const BigInt& a, const BigInt& b) {
  BigInt r;
  if (a.mag_.empty() || b.mag_.empty()) return r;
  r.mag_.assign(a.mag_.size() + b.mag_.size(), 0);
  for (std::size_t i = 0; i < a.mag_.size(); ++i) {
    uint64_t carry = 0;
    for (std::size_t j = 0; j < b.mag_.size(); ++j) {
      const uint64_t cur = uint64_t(a.mag_[i]) * b.mag_[j] + r.mag_[i + j] + carry;
      r.mag_[i + j] = static_cast<uint32_t>(cur);
      carry = cur >> 32;
    }
    for (std::size_t k = i + b.mag_.size(); carry; ++k) {
      const uint64_t cur = uint64_t(r.mag_[k]) + carry;
      r.mag_[k] = static_cast<uint32_t>(cur);
      carry = cur >> 32;
    }
  }
  r.neg_ = a.neg_ != b.neg_;
  r.trim();
  return r;
}

BigInt BigInt::shifted_left(uint32_t bits) const {
  BigInt r;
  if (mag_.empty()) return r;
  const uint32_t words = bits / 32, rest = bits % 32;
  r.mag_.assign(words, 0);
  uint32_t carry = 0;
  for (uint32_t w : mag_) {
    r.mag_.push_back(rest ? (w << rest) | carry : w);
    carry = rest ? w >> (32 - rest) : 0;
  }
  r.mag_.push_back(carry);
  r.neg_ = neg_;
  r.trim();
  return r;
}

std::size_t BigInt::bits() const {
  if (mag_.empty()) return 0;
  uint32_t top = mag_.back();
  std::size_t b = 0;
  while (top) {
    ++b;
    top >>= 1;
  }
  return 32 * (mag_.size() - 1) + b;
}

double BigInt::to_double(int64_t e) const {
  // The top three words give 64 or more significant bits; each is scaled on
  // its own, so a huge magnitude with a very negative e does not overflow.
  double v = 0;
  const std::size_t n = mag_.size();
  for (std::size_t k = 0; k < 3 && k < n; ++k) {
    const int64_t x = int64_t(32) * int64_t(n - 1 - k) + e;
    v += std::ldexp(double(mag_[n - 1 - k]), static_cast<int>(std::clamp<int64_t>(x, -4000, 4000)));
  }
  return neg_ ? -v : v;
}

double Dyadic::to_double() const { return m.to_double(e); }

Dyadic from_float(float f) {
  if (!std::isfinite(f)) TS_PANIC("exact::from_float of a non-finite float");
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  const uint32_t ex = (bits >> 23) & 0xffu, man = bits & 0x7fffffu;
  Dyadic d;
  const int64_t m = ex == 0 ? int64_t(man) : int64_t(man | 0x800000u);
  d.m = BigInt((bits >> 31) ? -m : m);
  d.e = ex == 0 ? -149 : int32_t(ex) - 150;
  return d;
}

Dyadic operator+(const Dyadic& a, const Dyadic& b) {
  if (a.sign() == 0) return b;
  if (b.sign() == 0) return a;
  Dyadic r;
  if (a.e >= b.e) {
    r.m = a.m.shifted_left(static_cast<uint32_t>(a.e - b.e)) + b.m;
    r.e = b.e;
  } else {
    r.m = a.m + b.m.shifted_left(static_cast<uint32_t>(b.e - a.e));
    r.e = a.e;
  }
  return r;
}

Dyadic operator-(const Dyadic& a, const Dyadic& b) {
  Dyadic nb = b;
  nb.m = -nb.m;
  return a + nb;
}

Dyadic operator*(const Dyadic& a, const Dyadic& b) {
  Dyadic r;
  r.m = a.m * b.m;
  r.e = a.e + b.e;
  return r;
}

namespace {

struct D3 {
  Dyadic x, y, z;
};
D3 d3(Vec3 v) { return {from_float(v.x), from_float(v.y), from_float(v.z)}; }
D3 sub(const D3& a, const D3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
D3 cross(const D3& a, const D3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Dyadic dot(const D3& a, const D3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

}  // namespace

int orient_ray(Vec3 o, Vec3 d, Vec3 p, Vec3 q) {
  const D3 O = d3(o);
  return dot(d3(d), cross(sub(d3(p), O), sub(d3(q), O))).sign();
}

int orient3d(Vec3 a, Vec3 b, Vec3 c, Vec3 x) {
  const D3 A = d3(a);
  return dot(cross(sub(d3(b), A), sub(d3(c), A)), sub(d3(x), A)).sign();
}

RayTriangle ray_triangle(const Ray& r, Vec3 a, Vec3 b, Vec3 c) {
  RayTriangle out;
  const D3 O = d3(r.org), D = d3(r.dir);
  const D3 A = sub(d3(a), O), B = sub(d3(b), O), C = sub(d3(c), O);
  out.edge[0] = dot(D, cross(B, C)).sign();
  out.edge[1] = dot(D, cross(C, A)).sign();
  out.edge[2] = dot(D, cross(A, B)).sign();
  const bool pos = out.edge[0] > 0 || out.edge[1] > 0 || out.edge[2] > 0;
  const bool neg = out.edge[0] < 0 || out.edge[1] < 0 || out.edge[2] < 0;
  out.inside = !(pos && neg) && (pos || neg);
  const D3 n = cross(sub(B, A), sub(C, A));
  out.den = dot(n, D);
  out.num = dot(n, A);
  out.parallel = out.den.sign() == 0;
  if (!out.parallel) {
    const int s = out.den.sign();
    const bool above_min = (out.num - from_float(r.tmin) * out.den).sign() * s >= 0;
    const bool below_max = std::isinf(r.tmax) ? r.tmax > 0 : (out.num - from_float(r.tmax) * out.den).sign() * s < 0;
    out.in_range = above_min && below_max;
    out.t_approx = out.num.to_double() / out.den.to_double();
  }
  out.hit = out.inside && !out.parallel && out.in_range;
  return out;
}

int compare_t(const RayTriangle& x, const RayTriangle& y) {
  if (x.parallel || y.parallel) TS_PANIC("exact::compare_t of a ray parallel to a triangle's plane");
  return (x.num * y.den - y.num * x.den).sign() * x.den.sign() * y.den.sign();
}

int compare_t(const RayTriangle& x, float f) {
  if (x.parallel) TS_PANIC("exact::compare_t of a ray parallel to a triangle's plane");
  return (x.num - from_float(f) * x.den).sign() * x.den.sign();
}

}  // namespace ts::exact
