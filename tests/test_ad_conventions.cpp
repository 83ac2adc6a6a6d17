// Tests for kinegrad/ad: the documented conventions at awkward points (zeros,
// infinities, kinks, NaN) and identities that must hold with their derivatives.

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
// Awkward points: documented conventions
// -----------------------------------------------------------------------------

TEMPLATE_TEST_CASE("awkward points follow the documented conventions", "[ad][dual][awkward]", DualF2, DualD2,
                   DualD7, DualDX, DualDD) {
  using D = TestType;
  using P = Probe<D>;
  using std::signbit;
  const D zero0 = P::var(0.0, 0);
  const D zero1 = P::var(0.0, 1);

  SECTION("sqrt(0): value 0, +inf in seeded lanes, untouched lanes stay 0") {
    const D r = sqrt(zero0);
    CHECK(value(r) == 0.0);
    CHECK(P::d(r, 0) == kInf);
    CHECK(P::d(r, 1) == 0.0);
    CHECK_FALSE(isfinite(r));
    CHECK(isinf(r));
    if constexpr (!P::kNested) CHECK_FALSE(isnan(r));  // nested: second-order lanes may be NaN here
    const D s = sqrt(P::var(0.0, 0) * (-1.0));
    CHECK(P::d(s, 0) == -kInf);
  }
  SECTION("sqrt of a zero sum of squares and norm() of a zero vector: derivative 0, no NaN") {
    const D r = sqrt(zero0 * zero0 + zero1 * zero1);
    CHECK(value(r) == 0.0);
    CHECK(P::d(r, 0) == 0.0);
    CHECK(P::d(r, 1) == 0.0);
    Eigen::Matrix<D, 3, 1> z(zero0, zero1, D(0.0));
    const D n = z.norm();
    CHECK(value(n) == 0.0);
    CHECK(P::d(n, 0) == 0.0);
    CHECK(P::d(n, 1) == 0.0);
    const Eigen::Matrix<D, 3, 1> u = z.normalized();  // Eigen returns the zero vector unchanged
    CHECK(value(u(0)) == 0.0);
    CHECK(P::d(u(0), 0) == 1.0);
  }
  SECTION("abs(0): derivative 0; abs(-0) is +0") {
    const D r = abs(zero0);
    CHECK(value(r) == 0.0);
    CHECK(P::d(r, 0) == 0.0);
    const D m = abs(P::var(-0.0, 0));
    CHECK_FALSE(signbit(value(m)));
    CHECK(P::d(fabs(P::var(-2.0, 0)), 0) == -1.0);
  }
  SECTION("asin/acos at +-1: infinite slope in seeded lanes only") {
    const D a1 = asin(P::var(1.0, 0));
    CHECK(value(a1) == Approx(kPi / 2));
    CHECK(P::d(a1, 0) == kInf);
    CHECK(P::d(a1, 1) == 0.0);
    CHECK(P::d(asin(P::var(-1.0, 0)), 0) == kInf);
    const D c1 = acos(P::var(1.0, 0));
    CHECK(value(c1) == 0.0);
    CHECK(P::d(c1, 0) == -kInf);
    CHECK(P::d(c1, 1) == 0.0);
    const D cm = acos(P::var(-1.0, 0));
    CHECK(value(cm) == Approx(kPi));
    CHECK(P::d(cm, 0) == -kInf);
  }
  SECTION("atan2(0, 0) and hypot(0, 0): value 0, derivative 0") {
    const D a = atan2(zero0, zero1);
    CHECK(value(a) == 0.0);
    CHECK(P::d(a, 0) == 0.0);
    CHECK(P::d(a, 1) == 0.0);
    CHECK(isfinite(a));
    const D h = hypot(zero0, zero1);
    CHECK(value(h) == 0.0);
    CHECK(P::d(h, 0) == 0.0);
    CHECK(P::d(h, 1) == 0.0);
  }
  SECTION("pow(0, y) for y > 1, y == 1, 0 < y < 1, and pow(x, 0)") {
    const D p25 = pow(zero0, 2.5);
    CHECK(value(p25) == 0.0);
    CHECK(P::d(p25, 0) == 0.0);
    const D p1 = pow(zero0, 1.0);
    CHECK(value(p1) == 0.0);
    CHECK(P::d(p1, 0) == 1.0);
    const D ph = pow(zero0, 0.5);
    CHECK(value(ph) == 0.0);
    CHECK(P::d(ph, 0) == kInf);
    CHECK(P::d(ph, 1) == 0.0);
    const D p0 = pow(zero0, 0.0);
    CHECK(value(p0) == 1.0);
    CHECK(P::d(p0, 0) == 0.0);
    const D p02 = pow(P::var(2.0, 0), 0.0);
    CHECK(value(p02) == 1.0);
    CHECK(P::d(p02, 0) == 0.0);
    const D pneg = pow(P::var(-2.0, 0), 3.0);
    CHECK(value(pneg) == Approx(-8.0));
    CHECK(P::d(pneg, 0) == Approx(12.0));
    const D b0 = pow(0.0, P::var(2.0, 0));
    CHECK(value(b0) == 0.0);
    CHECK(P::d(b0, 0) == 0.0);
    const D xy = pow(zero0, P::var(2.0, 1));
    CHECK(value(xy) == 0.0);
    CHECK(P::d(xy, 0) == 0.0);
    CHECK(P::d(xy, 1) == 0.0);
    const D x0 = pow(P::var(3.0, 0), P::var(0.0, 1));
    CHECK(value(x0) == 1.0);
    CHECK(P::d(x0, 0) == 0.0);
    CHECK(P::d(x0, 1) == Approx(std::log(3.0)));
  }
  SECTION("log(0) and cbrt(0)") {
    const D l = log(zero0);
    CHECK(value(l) == -kInf);
    CHECK(P::d(l, 0) == kInf);
    CHECK(P::d(l, 1) == 0.0);
    const D c = cbrt(zero0);
    CHECK(value(c) == 0.0);
    CHECK(P::d(c, 0) == kInf);
    CHECK(P::d(c, 1) == 0.0);
  }
  SECTION("fmin/fmax: ties pick the first argument, NaN is ignored") {
    const D a = P::var(1.0, 0), b = P::var(1.0, 1);
    CHECK(P::d(fmax(a, b), 0) == 1.0);
    CHECK(P::d(fmax(a, b), 1) == 0.0);
    CHECK(P::d(fmin(b, a), 1) == 1.0);
    const D nan = D(std::numeric_limits<double>::quiet_NaN());
    CHECK(value(fmax(nan, b)) == 1.0);
    CHECK(P::d(fmax(nan, b), 1) == 1.0);
    CHECK(P::d(fmin(b, nan), 1) == 1.0);
  }
  SECTION("floor/ceil: zero derivative, also at integers") {
    CHECK(value(floor(P::var(2.0, 0))) == 2.0);
    CHECK(P::d(floor(P::var(2.0, 0)), 0) == 0.0);
    CHECK(P::d(ceil(P::var(-3.0, 0)), 0) == 0.0);
  }
  SECTION("isfinite/isnan/isinf look at value and lanes") {
    CHECK(isfinite(P::var(1.0, 0)));
    CHECK_FALSE(isnan(P::var(1.0, 0)));
    CHECK_FALSE(isinf(P::var(1.0, 0)));
    CHECK(isnan(D(std::numeric_limits<double>::quiet_NaN())));
    CHECK(isinf(D(kInf)));
    CHECK_FALSE(isfinite(D(kInf)));
  }
}

// -----------------------------------------------------------------------------
// Identities
// -----------------------------------------------------------------------------

TEMPLATE_TEST_CASE("identities hold with their derivatives", "[ad][dual][identity]", DualF2, DualD2, DualD7,
                   DualDX, DualDD) {
  using D = TestType;
  using P = Probe<D>;
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 20; ++trial) {
    const double t0 = kgtest::uniform(rng, -3.1, 3.1);
    const double r0 = kgtest::uniform(rng, 0.1, 5.0);
    INFO("t = " << t0 << ", r = " << r0);
    const D t = P::var(t0, 0), r = P::var(r0, 1);

    const D a = atan2(r * sin(t), r * cos(t));
    KG_CHECK_CLOSE(value(a), t0, P::tol);
    KG_CHECK_CLOSE(P::d(a, 0), 1.0, P::tol);
    KG_CHECK_CLOSE(P::d(a, 1), 0.0, P::tol);

    const D e = exp(log(r));
    KG_CHECK_CLOSE(value(e), r0, P::tol);
    KG_CHECK_CLOSE(P::d(e, 1), 1.0, P::tol);

    const D one = sin(t) * sin(t) + cos(t) * cos(t);
    KG_CHECK_CLOSE(value(one), 1.0, P::tol);
    KG_CHECK_CLOSE(P::d(one, 0), 0.0, P::tol);

    const D s = sqrt(r) * sqrt(r) - r + cbrt(r) * cbrt(r) * cbrt(r) - r + log1p(expm1(t)) - t;
    KG_CHECK_CLOSE(P::d(s, 0), 0.0, P::tol);
    KG_CHECK_CLOSE(P::d(s, 1), 0.0, P::tol);

    const D th = tanh(t) - (exp(2.0 * t) - 1) / (exp(2.0 * t) + 1);
    KG_CHECK_CLOSE(P::d(th, 0), 0.0, 10 * P::tol);

    if constexpr (P::kNested) {
      CHECK(P::d2(a, 0, 0) == Approx(0.0).margin(1e-9));
      CHECK(P::d2(a, 0, 1) == Approx(0.0).margin(1e-9));
      CHECK(P::d2(e, 1, 1) == Approx(0.0).margin(1e-9));
      CHECK(P::d2(one, 0, 0) == Approx(0.0).margin(1e-9));
      CHECK(P::d2(a, 1, 0) == Approx(P::d2(a, 0, 1)).margin(1e-12));  // mixed partials are symmetric
    }
  }
}

