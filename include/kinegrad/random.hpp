#pragma once
// kinegrad's one random generator (scenes, noise, data sets, network
// initialisation): a small seeded generator with a fixed, documented algorithm,
// so that results are identical on every standard library
// (std::normal_distribution and friends are not specified bit-for-bit).
//
// Generator: SplitMix64 (Steele, Lea, Flood 2014). Uniform doubles take the top
// 53 bits; normals use the Box–Muller transform (std::log/std::cos/std::sin from
// the platform libm, so results are bit-identical for one platform and build).

#include <cmath>
#include <cstdint>

#include "kinegrad/port.hpp"

namespace kinegrad {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) : state_(seed) {}

  /// A generator for sub-stream `stream` of `seed` (e.g. one per sequence or frame):
  /// streams are decorrelated by passing the pair through the mixer twice.
  static Rng forStream(std::uint64_t seed, std::uint64_t stream) {
    Rng a(seed ^ 0x6a09e667f3bcc909ULL);
    const std::uint64_t s1 = a.next();
    Rng b(s1 ^ (stream * 0x9e3779b97f4a7c15ULL + 0xbb67ae8584caa73bULL));
    return Rng(b.next());
  }

  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Standard normal (Box–Muller; the second value of each pair is cached).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * kPi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  std::uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace kinegrad
