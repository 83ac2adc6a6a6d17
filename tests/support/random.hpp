#pragma once
// Seeded randomness for tests. Every random test starts with
//
//   KGTEST_SEEDED_RNG(rng);          // std::mt19937 rng, seed reported on failure
//
// which INFOs the seed (shown with any failing assertion in that scope) and
// WARNs when it was overridden. The seed is, in order of precedence: the
// KINEGRAD_TEST_SEED environment variable, Catch's --rng-seed if non-zero, or
// the fixed default 20201106. Reproduce a failure with
//   KINEGRAD_TEST_SEED=<seed> ./kg_test_<area> "<test name>"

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
#define KGTEST_SEEDED_RNG(name)                                                                  \
  bool KGTEST_CONCAT(name, _seed_overridden) = false;                                            \
  const std::uint32_t KGTEST_CONCAT(name, _seed) =                                               \
      ::kgtest::testSeed(&KGTEST_CONCAT(name, _seed_overridden));                                \
  if (KGTEST_CONCAT(name, _seed_overridden)) WARN("random seed overridden: " << KGTEST_CONCAT(name, _seed)); \
  INFO("random seed: " << KGTEST_CONCAT(name, _seed)                                             \
                       << " (reproduce with KINEGRAD_TEST_SEED=" << KGTEST_CONCAT(name, _seed) << ")"); \
  std::mt19937 name(KGTEST_CONCAT(name, _seed))
