// Tests for kinegrad/ad: Eigen's decompositions (LLT, LDLT, PartialPivLU) of dual matrices,
// fixed and dynamic lanes, against finite differences (a file of its own: these instantiations
// alone take about 1 GB of compiler memory under the sanitizers).

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <catch2/catch.hpp>

#include "kinegrad/ad/derivatives.hpp"
#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"
#include "support/eigen_matchers.hpp"
#include "support/gradient_check.hpp"
#include "support/random.hpp"
#include "support/ad_probe.hpp"

using namespace kgtest_ad;

namespace {

// Builds an SPD 3x3 matrix and a right-hand side from 6 parameters.
template <typename V>
auto spdSystem(const V& p) {
  using S = typename V::Scalar;
  using std::sin;
  Eigen::Matrix<S, 3, 3> A;
  A << p(0), p(1), p(2), p(3), p(4), p(5), p(1) * p(2), S(0.5), p(0) - p(5);
  Eigen::Matrix<S, 3, 3> M = A * A.transpose();
  M.diagonal().array() += S(2);
  const Eigen::Matrix<S, 3, 1> b(p(0) + p(3), sin(p(4)), p(2) * p(5));
  return std::make_pair(M, b);
}

}  // namespace

TEST_CASE("dual matrices: LLT, LDLT and PartialPivLU solves", "[ad][eigen]") {
  KGTEST_SEEDED_RNG(rng);
  const Eigen::VectorXd p = kgtest::uniformVector(rng, 6, -1, 1);
  const auto f = [](const auto& q) {
    const auto [M, b] = spdSystem(q);
    using S = typename std::decay_t<decltype(q)>::Scalar;
    Eigen::Matrix<S, 3, 3> N = M;
    N(0, 2) += q(0);  // not symmetric: for LU
    Eigen::Matrix<S, 9, 1> out;
    out << M.llt().solve(b), M.ldlt().solve(b), N.partialPivLu().solve(b);
    return out;
  };
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(f, p));
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian<Eigen::Dynamic>(f, p));
  // the three solves agree on the symmetric system
  const auto J = kinegrad::jacobian(f, p);
  REQUIRE_THAT(J.value.segment<3>(0), kgtest::isApprox(J.value.segment<3>(3), 1e-12));
  REQUIRE_THAT(J.jacobian.topRows<3>(), kgtest::isApprox(J.jacobian.middleRows<3>(3), 1e-10));
}
