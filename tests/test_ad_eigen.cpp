// Tests for kinegrad/ad: the Dual number as an Eigen scalar: products mixing dual and double,
// norms and rotations (generic scalar code: test_ad_generic.cpp; decompositions: test_ad_solves.cpp).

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
// -----------------------------------------------------------------------------
// Eigen: products, norms, rotations
// -----------------------------------------------------------------------------

TEST_CASE("dual matrices: products mixing dual and double, both orders", "[ad][eigen]") {
  KGTEST_SEEDED_RNG(rng);
  const Eigen::Matrix3d B = kgtest::uniformMatrix(rng, 3, 3, -1, 1);
  const Eigen::Matrix3d C = kgtest::uniformMatrix(rng, 3, 3, -1, 1);
  const Eigen::VectorXd p = kgtest::uniformVector(rng, 6, -1, 1);
  const auto f = [&](const auto& q) {
    using S = typename std::decay_t<decltype(q)>::Scalar;
    Eigen::Matrix<S, 3, 3> A;
    A << q(0), q(1), q(2), q(3), q(4), q(5), q(0) * q(1), q(2) * q(3), q(4) * q(5);
    const Eigen::Matrix<S, 3, 3> P = B * A * C + A * B - C * A.transpose();
    const Eigen::Matrix<S, 3, 1> v = B * A.col(1) + (A.row(2) * C).transpose();
    Eigen::Matrix<S, 12, 1> out;
    out << Eigen::Map<const Eigen::Matrix<S, 9, 1>>(P.data()), v;
    return out;
  };
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(f, p));
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian<Eigen::Dynamic>(f, p));
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian<4>(f, p));
}


TEST_CASE("dual vectors: norm, normalized, dot, cross", "[ad][eigen]") {
  KGTEST_SEEDED_RNG(rng);
  const Eigen::VectorXd p = kgtest::uniformVector(rng, 6, -2, 2);
  const auto f = [](const auto& q) {
    using S = typename std::decay_t<decltype(q)>::Scalar;
    const Eigen::Matrix<S, 3, 1> a = q.template head<3>(), b = q.template tail<3>();
    Eigen::Matrix<S, 8, 1> out;  // 8 outputs: a 9th row was left unset
    out << a.norm(), a.normalized(), a.dot(b), a.cross(b).stableNorm(), a.squaredNorm(), b.normalized()(2);
    return out;
  };
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(f, p));
}

TEST_CASE("dual rotations: Quaternion and AngleAxis", "[ad][eigen]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 4; ++trial) {
    Eigen::VectorXd p = kgtest::uniformVector(rng, 10, -1, 1);
    p(0) = kgtest::uniform(rng, 0.2, 2.8);  // angle away from 0 and pi (axis of AngleAxis(q) is defined)
    const auto f = [](const auto& q) {
      using S = typename std::decay_t<decltype(q)>::Scalar;
      const Eigen::Matrix<S, 3, 1> axis = q.template segment<3>(1).normalized();
      const Eigen::AngleAxis<S> aa(q(0), axis);
      const Eigen::Quaternion<S> qa(aa);
      const Eigen::Quaternion<S> qb = Eigen::Quaternion<S>(q(4), q(5), q(6), S(0.5)).normalized();
      const Eigen::Quaternion<S> qc = qa * qb;
      const Eigen::Matrix<S, 3, 1> point = q.template segment<3>(7);
      const Eigen::AngleAxis<S> back(qa);                     // from a quaternion
      const Eigen::AngleAxis<S> fromR(qc.toRotationMatrix());  // from a rotation matrix
      Eigen::Matrix<S, 14, 1> out;
      out << qc * point, qc.coeffs(), back.angle(), back.axis(), fromR.angle(),
          Eigen::Quaternion<S>(qc.toRotationMatrix()).angularDistance(qb) - S(0) * fromR.axis()(0),
          qa.slerp(S(0.3), qb).w();
      return out;
    };
    KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(f, p));
    KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian<Eigen::Dynamic>(f, p));
    const auto J = kinegrad::jacobian(f, p);
    CHECK(J.value(7) == Approx(p(0)));  // AngleAxis(Quaternion(AngleAxis(t))) has angle t
  }
}
