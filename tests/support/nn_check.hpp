#pragma once
// Helpers shared by test_nn.cpp and test_nn_autoencoder.cpp: random tensors and the
// central-difference gradient checks of nn's ops.

#include <catch2/catch.hpp>

#include <functional>
#include <string>
#include <vector>

#include "kinegrad/nn/nn.hpp"
#include "kinegrad/random.hpp"
#include "support/gradient_check.hpp"

namespace kgtest {
namespace nn_check {

using kinegrad::nn::Tensor;
using kinegrad::nn::Shape;
using kinegrad::Rng;

constexpr std::uint64_t kSeed = 20240611;

template <class T>
inline Tensor<T> randomTensor(Shape s, Rng& rng, double lo = -1, double hi = 1) {
  Tensor<T> t(s);
  for (std::ptrdiff_t i = 0; i < t.size(); ++i) t[i] = T(rng.uniform(lo, hi));
  return t;
}

// Central-difference check of the listed indices only (the rest is skipped).
inline void checkGradientAt(const std::string& what, double* values, const std::vector<std::ptrdiff_t>& indices,
                     const std::function<double()>& loss, const std::vector<double>& analytic, double tol) {
  const kgtest::BufferGradientCheckResult r = kgtest::checkBufferGradient(values, indices, loss, analytic);
  INFO(what << ": seed " << kSeed << ", " << r.report());
  CHECK(r.worst_error < tol);
}

// Central-difference check of d loss / d values[i] against analytic[i] for
// all i. loss() must recompute from the current values.
inline void checkGradient(const std::string& what, double* values, std::ptrdiff_t n, const std::function<double()>& loss,
                   const std::vector<double>& analytic, double tol = 1e-6) {
  REQUIRE(std::ptrdiff_t(analytic.size()) == n);
  checkGradientAt(what, values, kgtest::allIndices(n), loss, analytic, tol);
}

inline std::vector<double> toVector(const Tensor<double>& t) { return std::vector<double>(t.data(), t.data() + t.size()); }
inline std::vector<double> toVector(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

inline double dot(const Tensor<double>& a, const Tensor<double>& b) { return (a.array() * b.array()).sum(); }


}  // namespace nn_check
}  // namespace kgtest
