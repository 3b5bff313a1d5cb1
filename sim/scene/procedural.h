#pragma once
// Building blocks of the procedural scenes, exposed for tests: a fixed PRNG,
// its float conversion and libm-free sine and cosine, so that every scene is
// the same bit for bit on every platform and compiler (no
// std::uniform_real_distribution, whose output is implementation-defined, and
// no std::sin, whose last bit differs between C libraries).
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace ts::procedural {

/// splitmix64 (Steele, Lea and Flood 2014): a 64-bit state, full period.
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1): the top 53 bits, exactly representable.
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), n > 0 (Lemire's multiply, no modulo bias worth
  /// measuring for the small n used here).
  uint32_t below(uint32_t n) { return uint32_t(((next() >> 32) * uint64_t(n)) >> 32); }

 private:
  uint64_t s_;
};

/// sin and cos from + - * / only (Cody-Waite reduction to [-pi/4, pi/4],
/// Taylor polynomials): about 1e-16 accurate and identical everywhere as long
/// as FMA contraction is off (the project builds with -ffp-contract=off).
double det_sin(double x);
double det_cos(double x);

/// The key=value parameters of a procedural spec "name:key=value,...".
/// Each getter declares a key with its default and range; finish() rejects
/// keys no getter asked for. Errors name the spec and the key.
class Params {
 public:
  /// Parses SPEC; throws UserError for an item that is not key=value or a key
  /// given twice.
  explicit Params(const std::string& spec);
  const std::string& name() const { return name_; }
  int64_t integer(const std::string& key, int64_t def, int64_t lo, int64_t hi);
  double real(const std::string& key, double def, double lo, double hi);
  uint64_t seed(const std::string& key = "seed", uint64_t def = 0);
  /// Throws UserError naming the first unknown key and the known ones.
  void finish() const;

 private:
  std::string spec_, name_;
  std::map<std::string, std::string> values_;
  std::set<std::string> known_;
};

/// Tetrahedra per object of the `deep` scene, smallest object first (see
/// procedural.cpp). Exposed so a test can check the table's length.
const std::vector<uint32_t>& deep_object_counts();

}  // namespace ts::procedural
