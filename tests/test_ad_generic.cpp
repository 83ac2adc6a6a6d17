// Tests for kinegrad/ad: generic scalar code (templated on the scalar, Eigen fixed-size
// matrices, quaternions) instantiates and agrees for float, double and every dual type.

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
// Generic code compiles and agrees for every scalar: float, double, duals
// -----------------------------------------------------------------------------

namespace {

// A function written the way kinegrad's kinematics code is: templated on the
// scalar, `using std::...`, Eigen fixed-size matrices mixing S with the real type.
template <typename S>
S genericScalarFunction(const S& x) {
  using Real = typename Eigen::NumTraits<S>::Real;
  using std::atan2;
  using std::cos;
  using std::exp;
  using std::sin;
  using std::sqrt;
  using R = decltype(value(x));
  Eigen::Matrix<S, 3, 1> p(x, S(2) * x, S(1) - x);
  const Eigen::Matrix<R, 3, 3> K = (Eigen::Matrix<R, 3, 3>() << 4, 1, 0, 1, 3, 1, 0, 1, 2).finished();
  const Eigen::Matrix<S, 3, 1> Kp = K * p;
  const Eigen::Matrix<S, 1, 3> pK = p.transpose() * K;
  Eigen::Matrix<S, 3, 3> M = K.template cast<S>() + p * p.transpose();
  // A closed-form 3x3 inverse, not a decomposition: LLT/LDLT/LU of dual matrices are tested below
  // (test_ad_solves.cpp), and one LLT per scalar type here cost 0.6 GB of compiler memory under UBSan.
  const Eigen::Matrix<S, 3, 1> sol = M.inverse() * Kp;
  const Eigen::Quaternion<S> q(Eigen::AngleAxis<S>(x, Eigen::Matrix<S, 3, 1>(S(0), S(0), S(1))));
  const Eigen::Matrix<S, 3, 1> rotated = q * p;
  const Real eps = Eigen::NumTraits<S>::epsilon();
  const S lim = std::numeric_limits<S>::max();
  (void)lim;
  return sol.norm() + pK(1) + rotated(0) + sin(x) * cos(x) + exp(-x * x) + sqrt(S(1) + x * x) +
         atan2(x, S(2)) + (eps > Real(1) ? S(1) : S(0));
}

}  // namespace

TEMPLATE_TEST_CASE("generic scalar code instantiates for float, double and duals", "[ad][generic]", float, double,
                   DualD3, DualDX, DualDD) {
  using S = TestType;
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 5; ++trial) {
    const double x0 = kgtest::uniform(rng, -1.5, 1.5);
    using R = decltype(value(std::declval<S>()));
    const S x = S(static_cast<R>(x0));
    const double expected = genericScalarFunction(x0);
    const double tol = std::is_same<R, float>::value ? 1e-4 : 1e-12;
    KG_CHECK_CLOSE(value(genericScalarFunction(x)), expected, tol);
  }
}

// Outside the template test case, so that the check is compiled once rather than once per TestType.
TEST_CASE("generic scalar code: its derivative through the jacobian helper matches differences", "[ad][generic]") {
  const Eigen::Matrix<double, 1, 1> x0(0.4);
  const auto fvec = [](const auto& v) { return genericScalarFunction(v(0)); };
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(fvec, x0));
}
