#pragma once
// Seeded randomness for tests. Every random test starts with
//
//   KGTEST_SEEDED_RNG(rng);              // std::mt19937 rng, seed reported on failure
//   KGTEST_SEEDED_RNG_FROM(rng, 42);     // the same with the test's own default seed
//
// which INFOs the seed (shown with any failing assertion in that scope) and
// WARNs when it was overridden. The override is the KINEGRAD_TEST_SEED
// environment variable, else Catch's --rng-seed if non-zero. KGTEST_SEEDED_RNG
// uses the override, else the fixed default 20201106; reproduce a failure with
//   KINEGRAD_TEST_SEED=<seed> ./kg_test_<area> "<test name>"
// KGTEST_SEEDED_RNG_FROM(rng, s) uses s shifted by the override (s + override),
// so a test that loops over several seeds keeps them distinct; without an
// override it is exactly s.

#include <cstdint>
#include <cstdlib>
#include <random>

#include <Eigen/Core>
#include <catch2/catch.hpp>

namespace kgtest {

constexpr std::uint32_t kDefaultSeed = 20201106u;

inline std::uint32_t testSeed(bool* overridden = nullptr) {
  if (overridden) *overridden = false;
  if (const char* env = std::getenv("KINEGRAD_TEST_SEED")) {
    if (overridden) *overridden = true;
    return static_cast<std::uint32_t>(std::strtoul(env, nullptr, 10));
  }
  if (Catch::rngSeed() != 0) {
    if (overridden) *overridden = true;
    return static_cast<std::uint32_t>(Catch::rngSeed());
  }
  return kDefaultSeed;
}

/// The test's own default `seed`, shifted by the override if there is one.
inline std::uint32_t testSeedFrom(std::uint32_t seed, bool* overridden = nullptr) {
  bool shifted = false;
  const std::uint32_t offset = testSeed(&shifted);
  if (overridden) *overridden = shifted;
  return shifted ? seed + offset : seed;
}

/// Uniform double in [lo, hi).
inline double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

/// Vector of n uniform entries in [lo, hi).
inline Eigen::VectorXd uniformVector(std::mt19937& rng, Eigen::Index n, double lo, double hi) {
  Eigen::VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = uniform(rng, lo, hi);
  return v;
}

/// Matrix of uniform entries in [lo, hi).
inline Eigen::MatrixXd uniformMatrix(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols, double lo,
                                     double hi) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r) m(r, c) = uniform(rng, lo, hi);
  return m;
}

}  // namespace kgtest

#define KGTEST_CONCAT_INNER(a, b) a##b
#define KGTEST_CONCAT(a, b) KGTEST_CONCAT_INNER(a, b)

/// Declares `std::mt19937 name` seeded by kgtest::testSeed(); the seed is
/// INFOed for every assertion in the enclosing scope.
#define KGTEST_SEEDED_RNG(name)                                                                       \
  KGTEST_SEEDED_RNG_IMPL(name, ::kgtest::testSeed(&KGTEST_CONCAT(name, _seed_overridden)),           \
                         "reproduce with KINEGRAD_TEST_SEED=" << KGTEST_CONCAT(name, _seed))

/// Declares `std::mt19937 name` seeded by kgtest::testSeedFrom(seed); INFOed likewise.
#define KGTEST_SEEDED_RNG_FROM(name, seed)                                                            \
  KGTEST_SEEDED_RNG_IMPL(name, ::kgtest::testSeedFrom((seed), &KGTEST_CONCAT(name, _seed_overridden)), \
                         "the test's seed " << (seed) << (KGTEST_CONCAT(name, _seed_overridden)        \
                                                           ? " shifted by KINEGRAD_TEST_SEED/--rng-seed" \
                                                           : ""))

#define KGTEST_SEEDED_RNG_IMPL(name, seed_expression, note)                                           \
  bool KGTEST_CONCAT(name, _seed_overridden) = false;                                                 \
  const std::uint32_t KGTEST_CONCAT(name, _seed) = seed_expression;                                   \
  if (KGTEST_CONCAT(name, _seed_overridden)) WARN("random seed overridden: " << KGTEST_CONCAT(name, _seed)); \
  INFO("random seed: " << KGTEST_CONCAT(name, _seed) << " (" << note << ")");                         \
  std::mt19937 name(KGTEST_CONCAT(name, _seed))
