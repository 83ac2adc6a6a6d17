// Tests for kinegrad/ad: the Dual number, its Eigen integration, the
// gradient/jacobian/hessian helpers, central differences and the shared test
// support helpers (matcher, seeded RNG, gradient check).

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

using kinegrad::Dual;
using kinegrad::value;

namespace {

using DualF2 = Dual<float, 2>;
using DualD2 = Dual<double, 2>;
using DualD3 = Dual<double, 3>;
using DualD7 = Dual<double, 7>;  // padded storage (8 lanes)
using DualDX = Dual<double, Eigen::Dynamic>;
using DualDD = Dual<Dual<double, 2>, 2>;  // nested: second derivatives

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// |actual - expected| <= tol * (1 + |expected|)
#define KG_CHECK_CLOSE(actual, expected, tol) \
  checkClose(static_cast<double>(actual), static_cast<double>(expected), (tol), #actual)

// Uniform access to the dual types under test: make an input seeded in a lane,
// read first (and for nested duals second) derivatives back as double.
template <typename D>
struct Probe;

template <typename T, int N>
struct Probe<Dual<T, N>> {
  using D = Dual<T, N>;
  static constexpr bool kNested = false;
  static constexpr double tol = std::is_same<T, float>::value ? 2e-4 : 1e-6;
  static D var(double x, int lane) {
    if constexpr (N == Eigen::Dynamic) {
      return D(T(x), lane, 3);
    } else {
      return D(T(x), lane);
    }
  }
  static double d(const D& y, int lane) { return static_cast<double>(y.v.lane(lane)); }
  static double d2(const D&, int, int) { return 0.0; }
};

template <typename T, int M, int N>
struct Probe<Dual<Dual<T, M>, N>> {
  using Inner = Dual<T, M>;
  using D = Dual<Inner, N>;
  static constexpr bool kNested = true;
  static constexpr double tol = 1e-6;
  static D var(double x, int lane) { return D(Inner(T(x), lane), lane); }
  static double d(const D& y, int lane) { return static_cast<double>(y.v.lane(lane).a); }
  // Same derivative through the inner level (a check of the nesting).
  static double dInner(const D& y, int lane) { return static_cast<double>(y.a.v.lane(lane)); }
  static double d2(const D& y, int i, int j) { return static_cast<double>(y.v.lane(i).v.lane(j)); }
};

// Non-template pieces, compiled once (keeps the many instantiations below light).
__attribute__((noinline)) void checkClose(double actual, double expected, double tol, const char* what) {
  INFO(what);
  CHECK_THAT(actual, Catch::Matchers::WithinAbs(expected, tol * (1.0 + std::abs(expected))));
}

__attribute__((noinline)) double fivePoint(const std::function<double(double)>& f, double x) {
  return kinegrad::centralDifferenceDerivative(f, x, 0.0, 4);
}

// f'(x) of a generic unary f evaluated in double (reference for second derivatives).
template <typename F>
double adDerivative(const F& f, double x) {
  return f(Dual<double, 1>(x, 0)).v[0];
}

template <typename D, typename F>
__attribute__((noinline)) void checkUnary(const char* name, const F& f, std::initializer_list<double> points) {
  using P = Probe<D>;
  for (const double x0 : points) {
    INFO(name << " at x = " << x0);
    const D y = f(P::var(x0, 0));
    const double fd = fivePoint([&](double t) { return double(f(t)); }, x0);
    checkClose(value(y), f(x0), P::tol, "value");
    checkClose(P::d(y, 0), fd, P::tol, "derivative");
    CHECK(P::d(y, 1) == 0.0);  // a lane the input does not touch stays zero
    if constexpr (P::kNested) {
      checkClose(P::dInner(y, 0), fd, P::tol, "derivative through the inner level");
      const double fd2 = fivePoint([&](double t) { return adDerivative(f, t); }, x0);
      checkClose(P::d2(y, 0, 0), fd2, 1e-5, "second derivative");
    }
  }
}

template <typename D, typename F>
__attribute__((noinline)) void checkBinary(const char* name, const F& f,
                                           std::initializer_list<std::pair<double, double>> points) {
  using P = Probe<D>;
  for (const auto& p : points) {
    const double x0 = p.first, y0 = p.second;
    INFO(name << " at (" << x0 << ", " << y0 << ")");
    const D r = f(P::var(x0, 0), P::var(y0, 1));
    checkClose(value(r), f(x0, y0), P::tol, "value");
    checkClose(P::d(r, 0), fivePoint([&](double t) { return double(f(t, y0)); }, x0), P::tol, "d/dx");
    checkClose(P::d(r, 1), fivePoint([&](double t) { return double(f(x0, t)); }, y0), P::tol, "d/dy");
    if constexpr (P::kNested) {
      // Mixed second derivative d2f/dxdy against differences of df/dx.
      auto dfdx = [&](double t) { return f(Dual<double, 1>(x0, 0), Dual<double, 1>(t)).v[0]; };
      checkClose(P::d2(r, 0, 1), fivePoint(dfdx, y0), 1e-5, "d2/dxdy");
    }
  }
}

}  // namespace

// -----------------------------------------------------------------------------
// Layout and construction
// -----------------------------------------------------------------------------

TEST_CASE("Dual layout: padded lanes for fixed N, exact count for nested", "[ad][dual]") {
  STATIC_REQUIRE(Dual<double, 7>::Lanes::kStorage == 8);
  STATIC_REQUIRE(Dual<double, 8>::Lanes::kStorage == 8);
  STATIC_REQUIRE(Dual<double, 3>::Lanes::kStorage == 4);
  STATIC_REQUIRE(Dual<double, 2>::Lanes::kStorage == 2);
  STATIC_REQUIRE(Dual<double, 9>::Lanes::kStorage == 12);
  STATIC_REQUIRE(Dual<float, 7>::Lanes::kStorage == 8);
  STATIC_REQUIRE(Dual<float, 9>::Lanes::kStorage == 16);
  STATIC_REQUIRE(Dual<Dual<double, 3>, 3>::Lanes::kStorage == 3);
  STATIC_REQUIRE(Dual<double, 7>::Lanes::size() == 7);
  STATIC_REQUIRE(std::is_same<Dual<DualD2, 2>::Real, double>::value);
}

TEST_CASE("Dual construction, seeding and lane access", "[ad][dual]") {
  const Dual<double, 4> c(2.5);
  CHECK(c.a == 2.5);
  for (int i = 0; i < 4; ++i) CHECK(c.v[i] == 0.0);
  const Dual<double, 4> x(1.5, 2);
  CHECK(x.v.matrix() == Eigen::Vector4d(0, 0, 1, 0));
  const Dual<double, 4> y(3.0, Eigen::Vector4d(1, 2, 3, 4));
  CHECK(y.v(3) == 4.0);
  CHECK(y.v.lane(7) == 0.0);
  Dual<double, 4> z;
  CHECK(z.a == 0.0);
  z.v = Eigen::Vector4d(4, 3, 2, 1);
  CHECK(z.v[0] == 4.0);
  CHECK_THROWS_AS(z.v = Eigen::Vector3d(1, 2, 3), kinegrad::SizeError);
  CHECK_THROWS_AS((Dual<double, 4>(1.0, 0, 5)), kinegrad::SizeError);

  const DualDX d(2.0, 1, 3);
  CHECK(d.v.size() == 3);
  CHECK(d.v[1] == 1.0);
  const DualDX k(5.0);  // a constant has no lanes and mixes with any count
  CHECK(k.v.size() == 0);
  const DualDX s = d * k + k;
  CHECK(s.a == 15.0);
  CHECK(s.v.size() == 3);
  CHECK(s.v[1] == 5.0);
  CHECK_THROWS_AS(d + DualDX(1.0, 0, 4), kinegrad::SizeError);
  CHECK_THROWS_AS(DualDX(1.0, 3, 3), kinegrad::SizeError);

  const DualDD n(2.0);  // plain numbers convert into nested duals directly
  CHECK(value(n) == 2.0);
  CHECK(value(3.0) == 3.0);
  CHECK(value(2.0f) == 2.0f);
  CHECK(kinegrad::value(DualDD(DualD2(4.0, 1), 0)) == 4.0);
}

TEST_CASE("Dual arithmetic with plain scalars on either side", "[ad][dual]") {
  const Dual<double, 3> x(2.0, 0), y(5.0, 1);
  const auto lanes = [](const Dual<double, 3>& r) { return Eigen::Vector3d(r.v.matrix()); };
  CHECK(lanes(x + y) == Eigen::Vector3d(1, 1, 0));
  CHECK(lanes(x - y) == Eigen::Vector3d(1, -1, 0));
  CHECK(lanes(x * y) == Eigen::Vector3d(5, 2, 0));
  REQUIRE_THAT(lanes(x / y), kgtest::isApprox(Eigen::Vector3d(0.2, -2.0 / 25.0, 0), 1e-15));
  CHECK((x + 1).a == 3.0);
  CHECK((1 + x).a == 3.0);
  CHECK((x - 1.0).a == 1.0);
  CHECK(lanes(1.0 - x) == Eigen::Vector3d(-1, 0, 0));
  CHECK(lanes(3 * x) == Eigen::Vector3d(3, 0, 0));
  CHECK(lanes(x * 3.0) == Eigen::Vector3d(3, 0, 0));
  CHECK(lanes(x / 2) == Eigen::Vector3d(0.5, 0, 0));
  REQUIRE_THAT(lanes(1.0 / x), kgtest::isApprox(Eigen::Vector3d(-0.25, 0, 0), 1e-15));
  CHECK(lanes(-x) == Eigen::Vector3d(-1, 0, 0));
  CHECK((+x).a == 2.0);

  Dual<double, 3> z = x;
  z += y;
  z -= 1.0;
  z *= 2;
  z /= y;
  z += 1;
  z -= x;
  z *= x;
  const Dual<double, 3> expect = ((((x + y) - 1.0) * 2) / y + 1 - x) * x;
  CHECK(z.a == expect.a);
  CHECK(lanes(z) == lanes(expect));

  // comparisons look at the value only
  CHECK(x < y);
  CHECK(x <= 2.0);
  CHECK(2 >= x);
  CHECK(x == 2);
  CHECK(x != y);
  CHECK(1.0 < x);
  CHECK(y > 4.9);
  CHECK(x == Dual<double, 3>(2.0));

  // nested duals mix with the inner dual and the plain real type
  const DualDD a(DualD2(2.0, 0), 1);
  const DualDD b = 2.0 * a * DualD2(3.0) + 1 - a / 4;
  CHECK(value(b) == 2.0 * 2.0 * 3.0 + 1 - 0.5);
  DualDD c = a;
  c *= 3;
  c += 1;
  c /= 2.0;
  CHECK(value(c) == 3.5);
}

// -----------------------------------------------------------------------------
// Math functions against central differences, for every dual type
// -----------------------------------------------------------------------------

TEMPLATE_TEST_CASE("math functions match central differences", "[ad][dual][math]", DualF2, DualD2, DualD7,
                   DualDX, DualDD) {
  using D = TestType;
  using std::abs;
  using std::acos;
  using std::asin;
  using std::atan;
  using std::atan2;
  using std::cbrt;
  using std::ceil;
  using std::cos;
  using std::cosh;
  using std::erf;
  using std::erfc;
  using std::exp;
  using std::expm1;
  using std::fabs;
  using std::floor;
  using std::fmax;
  using std::fmin;
  using std::hypot;
  using std::log;
  using std::log10;
  using std::log1p;
  using std::pow;
  using std::sin;
  using std::sinh;
  using std::sqrt;
  using std::tan;
  using std::tanh;

  checkUnary<D>("sin", [](const auto& x) { return sin(x); }, {-2.0, -0.3, 0.0, 0.7, 3.0});
  checkUnary<D>("cos", [](const auto& x) { return cos(x); }, {-2.0, -0.3, 0.0, 0.7, 3.0});
  checkUnary<D>("tan", [](const auto& x) { return tan(x); }, {-1.0, -0.3, 0.0, 0.7, 1.3});
  checkUnary<D>("asin", [](const auto& x) { return asin(x); }, {-0.9, -0.3, 0.0, 0.5, 0.9});
  checkUnary<D>("acos", [](const auto& x) { return acos(x); }, {-0.9, -0.3, 0.0, 0.5, 0.9});
  checkUnary<D>("atan", [](const auto& x) { return atan(x); }, {-3.0, -0.5, 0.0, 0.5, 3.0});
  checkUnary<D>("sinh", [](const auto& x) { return sinh(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("cosh", [](const auto& x) { return cosh(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("tanh", [](const auto& x) { return tanh(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("exp", [](const auto& x) { return exp(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("expm1", [](const auto& x) { return expm1(x); }, {-2.0, -1e-3, 0.0, 0.5, 2.0});
  checkUnary<D>("log", [](const auto& x) { return log(x); }, {0.1, 0.5, 1.0, 3.0, 100.0});
  checkUnary<D>("log10", [](const auto& x) { return log10(x); }, {0.1, 0.5, 1.0, 3.0, 100.0});
  checkUnary<D>("log1p", [](const auto& x) { return log1p(x); }, {-0.8, -0.1, 0.0, 0.5, 10.0});
  checkUnary<D>("sqrt", [](const auto& x) { return sqrt(x); }, {0.1, 0.25, 1.0, 4.0, 100.0});
  checkUnary<D>("cbrt", [](const auto& x) { return cbrt(x); }, {-8.0, -0.5, 0.2, 2.0, 27.0});
  checkUnary<D>("pow(x, 2.5)", [](const auto& x) { return pow(x, 2.5); }, {0.1, 0.5, 1.0, 3.0});
  checkUnary<D>("pow(x, -1.5)", [](const auto& x) { return pow(x, -1.5); }, {0.2, 0.5, 1.0, 3.0});
  checkUnary<D>("pow(x, 3)", [](const auto& x) { return pow(x, 3.0); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("pow(2, x)", [](const auto& x) { return pow(2.0, x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("pow(x, x)", [](const auto& x) { return pow(x, x); }, {0.3, 1.0, 2.0});
  checkUnary<D>("abs", [](const auto& x) { return abs(x); }, {-2.0, -0.3, 0.3, 2.0});
  checkUnary<D>("fabs", [](const auto& x) { return fabs(x); }, {-2.0, -0.3, 0.3, 2.0});
  checkUnary<D>("floor", [](const auto& x) { return floor(x); }, {-1.3, 0.5, 2.7});
  checkUnary<D>("ceil", [](const auto& x) { return ceil(x); }, {-1.3, 0.5, 2.7});
  checkUnary<D>("erf", [](const auto& x) { return erf(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("erfc", [](const auto& x) { return erfc(x); }, {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("polynomial and scalar mix",
                [](const auto& x) { return 3.0 * x * x * x - x / 2 + 1 - 2.0 / (x + 4) - (2 - x) * 0.5; },
                {-2.0, -0.5, 0.0, 0.5, 2.0});
  checkUnary<D>("atan2(x, 2)", [](const auto& x) { return atan2(x, 2.0); }, {-2.0, 0.0, 0.5});
  checkUnary<D>("atan2(2, x)", [](const auto& x) { return atan2(2.0, x); }, {-2.0, 0.0, 0.5});
  checkUnary<D>("hypot(x, 1.5)", [](const auto& x) { return hypot(x, 1.5); }, {-2.0, 0.0, 0.5});
  checkUnary<D>("fmax(x, 0.25)", [](const auto& x) { return fmax(x, 0.25); }, {-1.0, 1.0});
  checkUnary<D>("fmin(0.25, x)", [](const auto& x) { return fmin(0.25, x); }, {-1.0, 1.0});

  checkBinary<D>("x * y", [](const auto& x, const auto& y) { return x * y; }, {{2.0, 3.0}, {-0.5, 4.0}});
  checkBinary<D>("x / y", [](const auto& x, const auto& y) { return x / y; }, {{2.0, 3.0}, {-0.5, -4.0}});
  checkBinary<D>("x - y", [](const auto& x, const auto& y) { return x - y + x; }, {{2.0, 3.0}});
  checkBinary<D>("atan2(y, x)", [](const auto& x, const auto& y) { return atan2(y, x); },
                 {{1.0, 0.5}, {-1.0, 0.3}, {-0.5, -2.0}, {0.2, 3.0}, {-1.0, 0.05}});
  checkBinary<D>("hypot", [](const auto& x, const auto& y) { return hypot(x, y); },
                 {{1.0, 0.5}, {-3.0, 0.3}, {0.0, -2.0}});
  checkBinary<D>("pow(x, y)", [](const auto& x, const auto& y) { return pow(x, y); },
                 {{0.5, 1.5}, {2.0, -0.7}, {3.0, 2.0}});
  checkBinary<D>("fmax", [](const auto& x, const auto& y) { return fmax(x, y); }, {{0.5, 1.5}, {2.0, -0.7}});
  checkBinary<D>("fmin", [](const auto& x, const auto& y) { return fmin(x, y); }, {{0.5, 1.5}, {2.0, -0.7}});
  checkBinary<D>("sin(x y) exp(y)", [](const auto& x, const auto& y) { return sin(x * y) * exp(y); },
                 {{0.5, 1.5}, {2.0, -0.7}});
}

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
  const Eigen::Matrix<S, 3, 1> sol = M.llt().solve(Kp);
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
  // the derivative of the same function through the helpers, against differences
  const Eigen::Matrix<double, 1, 1> x0(0.4);
  const auto fvec = [](const auto& v) { return genericScalarFunction(v(0)); };
  KGTEST_REQUIRE_GRADIENT(kgtest::checkAutodiffJacobian(fvec, x0));
}

// -----------------------------------------------------------------------------
// Eigen: products, norms, decompositions, rotations
// -----------------------------------------------------------------------------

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

// -----------------------------------------------------------------------------
// Helpers: gradient, jacobian (chunking), hessian (nesting)
// -----------------------------------------------------------------------------

namespace {

// f(x) = sum_i (i + 1) x_i^2 + sin(x_0 x_{n-1}) + (sum_i x_i)^3 / 10, with closed-form gradient and Hessian.
struct TestObjective {
  template <typename V>
  typename V::Scalar operator()(const V& x) const {
    using std::sin;
    using S = typename V::Scalar;
    const Eigen::Index n = x.size();
    S f = S(0);
    for (Eigen::Index i = 0; i < n; ++i) f += double(i + 1) * x(i) * x(i);
    const S s = x.sum();
    return f + sin(x(0) * x(n - 1)) + s * s * s / 10.0;
  }
  static Eigen::VectorXd gradient(const Eigen::VectorXd& x) {
    const Eigen::Index n = x.size();
    Eigen::VectorXd g(n);
    const double s = x.sum(), c = std::cos(x(0) * x(n - 1));
    for (Eigen::Index i = 0; i < n; ++i) g(i) = 2.0 * double(i + 1) * x(i) + 0.3 * s * s;
    g(0) += c * x(n - 1);
    g(n - 1) += c * x(0);
    return g;
  }
  static Eigen::MatrixXd hessian(const Eigen::VectorXd& x) {
    const Eigen::Index n = x.size();
    const double s = x.sum(), a = x(0), b = x(n - 1);
    Eigen::MatrixXd H = Eigen::MatrixXd::Constant(n, n, 0.6 * s);
    for (Eigen::Index i = 0; i < n; ++i) H(i, i) += 2.0 * double(i + 1);
    const double sn = std::sin(a * b), c = std::cos(a * b);
    H(0, 0) += -sn * b * b;
    H(n - 1, n - 1) += -sn * a * a;
    H(0, n - 1) += c - sn * a * b;
    H(n - 1, 0) += c - sn * a * b;
    return H;
  }
};

}  // namespace

TEST_CASE("gradient helper: chunked passes match the closed form", "[ad][helpers]") {
  KGTEST_SEEDED_RNG(rng);
  const Eigen::VectorXd x = kgtest::uniformVector(rng, 13, -1, 1);
  const TestObjective f;
  const Eigen::VectorXd g = TestObjective::gradient(x);
  const double fx = f(x);

  const auto g8 = kinegrad::gradient(f, x);  // dynamic size: 8 lanes, 2 passes
  CHECK(g8.value == Approx(fx));
  REQUIRE_THAT(g8.gradient, kgtest::isApprox(g, 1e-12));
  const auto g4 = kinegrad::gradient<4>(f, x);  // 4 passes, the last partial
  REQUIRE_THAT(g4.gradient, kgtest::isApprox(g, 1e-12));
  const auto gd = kinegrad::gradient<Eigen::Dynamic>(f, x);  // one pass, 13 heap lanes
  REQUIRE_THAT(gd.gradient, kgtest::isApprox(g, 1e-12));
  const Eigen::Matrix<double, 13, 1> xf = x;
  const auto gf = kinegrad::gradient(f, xf);  // fixed size: 13 lanes, one pass
  STATIC_REQUIRE(std::is_same<std::decay_t<decltype(gf.gradient)>, Eigen::Matrix<double, 13, 1>>::value);
  REQUIRE_THAT(gf.gradient, kgtest::isApprox(g, 1e-12));
  const Eigen::VectorXf xs = x.cast<float>();
  const auto gs = kinegrad::gradient(f, xs);  // float
  REQUIRE_THAT(gs.gradient, kgtest::isApprox(g, 1e-4));

  CHECK_THROWS_AS(kinegrad::gradient(f, Eigen::MatrixXd::Ones(3, 2)), kinegrad::SizeError);
}

TEST_CASE("jacobian helper: vector and scalar outputs, chunked and dynamic", "[ad][helpers]") {
  KGTEST_SEEDED_RNG(rng);
  const Eigen::VectorXd x = kgtest::uniformVector(rng, 11, -1, 1);
  const auto f = [](const auto& v) {
    using S = typename std::decay_t<decltype(v)>::Scalar;
    using std::exp;
    using std::sin;
    Eigen::Matrix<S, 4, 1> y;
    y << v.sum(), sin(v(3)) * v(10), exp(v.head(5).squaredNorm() / 10.0), v(7) / (2.0 + v(2) * v(2));
    return y;
  };
  const Eigen::MatrixXd Jfd = kinegrad::centralDifferenceJacobian(f, x, 0.0, 4);
  const auto J = kinegrad::jacobian(f, x);
  STATIC_REQUIRE(std::decay_t<decltype(J.jacobian)>::RowsAtCompileTime == 4);
  REQUIRE_THAT(J.value, kgtest::isApprox(f(x), 1e-14));
  REQUIRE_THAT(J.jacobian, kgtest::isApprox(Jfd, 1e-8));
  REQUIRE_THAT(kinegrad::jacobian<3>(f, x).jacobian, kgtest::isApprox(J.jacobian, 1e-14));
  REQUIRE_THAT(kinegrad::jacobian<Eigen::Dynamic>(f, x).jacobian, kgtest::isApprox(J.jacobian, 1e-14));

  const auto scalarF = [](const auto& v) { return v.squaredNorm(); };
  const auto Js = kinegrad::jacobian<4>(scalarF, x);
  REQUIRE(Js.jacobian.rows() == 1);
  REQUIRE_THAT(Js.jacobian, kgtest::isApprox((2.0 * x).transpose(), 1e-14));
}

TEST_CASE("hessian helper: nested duals against closed form and finite differences", "[ad][helpers][hessian]") {
  KGTEST_SEEDED_RNG(rng);
  const TestObjective f;
  const Eigen::VectorXd x = kgtest::uniformVector(rng, 5, -1, 1);
  const Eigen::MatrixXd H = TestObjective::hessian(x);

  const auto h = kinegrad::hessian(f, x);  // 8 lanes >= 5: one pass
  CHECK(h.value == Approx(f(x)));
  REQUIRE_THAT(h.gradient, kgtest::isApprox(TestObjective::gradient(x), 1e-12));
  REQUIRE_THAT(h.hessian, kgtest::isApprox(H, 1e-12));
  const auto h2 = kinegrad::hessian<2>(f, x);  // 3 chunks: 6 block passes
  REQUIRE_THAT(h2.hessian, kgtest::isApprox(H, 1e-12));
  REQUIRE_THAT(h2.gradient, kgtest::isApprox(h.gradient, 1e-12));
  const auto hd = kinegrad::hessian<Eigen::Dynamic>(f, x);
  REQUIRE_THAT(hd.hessian, kgtest::isApprox(H, 1e-12));
  const Eigen::Matrix<double, 5, 1> xf = x;
  REQUIRE_THAT(kinegrad::hessian(f, xf).hessian, kgtest::isApprox(H, 1e-12));

  // a function without closed form: against differences of the AD gradient and second differences
  const auto g = [](const auto& v) {
    using std::exp;
    using std::log;
    using std::sin;
    using S = typename std::decay_t<decltype(v)>::Scalar;
    S s = exp(0.1 * v.squaredNorm());
    for (Eigen::Index i = 0; i + 1 < v.size(); ++i) s += sin(v(i) * v(i + 1)) + log(1.0 + v(i) * v(i));
    return s;
  };
  const auto hg = kinegrad::hessian<2>(g, x);
  const auto adGradient = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return kinegrad::gradient<3>(g, v).gradient;
  };
  REQUIRE_THAT(hg.hessian, kgtest::isApprox(kinegrad::centralDifferenceJacobian(adGradient, x, 0.0, 4), 1e-8));
  REQUIRE_THAT(hg.hessian, kgtest::isApprox(kinegrad::centralDifferenceHessian(g, x), 1e-5));
  REQUIRE_THAT(hg.hessian, kgtest::isApprox(hg.hessian.transpose(), 1e-13));
}

// -----------------------------------------------------------------------------
// Central differences and the shared test helpers
// -----------------------------------------------------------------------------

TEST_CASE("central differences: accuracy, orders, errors", "[ad][numeric]") {
  const auto f = [](double t) { return std::exp(std::sin(t)); };
  const double exact = std::cos(0.7) * std::exp(std::sin(0.7));
  const double e2 = std::abs(kinegrad::centralDifferenceDerivative(f, 0.7) - exact);
  const double e4 = std::abs(kinegrad::centralDifferenceDerivative(f, 0.7, 0.0, 4) - exact);
  CHECK(e2 < 1e-9);
  CHECK(e4 < 1e-11);
  CHECK(std::abs(kinegrad::centralDifferenceDerivative(f, 0.7, 1e-2, 4) - exact) <
        std::abs(kinegrad::centralDifferenceDerivative(f, 0.7, 1e-2, 2) - exact));

  const Eigen::Vector2d x(0.3, -1.2);
  const auto vf = [](const auto& v) { return Eigen::Vector3d(v(0) * v(1), std::sin(v(0)), v(1) * v(1)); };
  Eigen::Matrix<double, 3, 2> J;
  J << x(1), x(0), std::cos(x(0)), 0, 0, 2 * x(1);
  REQUIRE_THAT(kinegrad::centralDifferenceJacobian(vf, x), kgtest::isApprox(J, 1e-9));
  const auto sf = [](const auto& v) { return v(0) * v(0) * v(1); };
  REQUIRE_THAT(kinegrad::centralDifferenceGradient(sf, x),
               kgtest::isApprox(Eigen::Vector2d(2 * x(0) * x(1), x(0) * x(0)), 1e-9));
  Eigen::Matrix2d H;
  H << 2 * x(1), 2 * x(0), 2 * x(0), 0;
  REQUIRE_THAT(kinegrad::centralDifferenceHessian(sf, x), kgtest::isApprox(H, 1e-7));
  CHECK_THROWS_AS(kinegrad::centralDifferenceJacobian(vf, x, 0.0, 3), kinegrad::ValueError);
  CHECK_THROWS_AS(kinegrad::centralDifferenceDerivative(f, 0.5, 0.0, 1), kinegrad::ValueError);
}

TEST_CASE("test support: Eigen matcher, gradient check, seeded RNG", "[ad][support]") {
  const Eigen::Matrix2d a = (Eigen::Matrix2d() << 1, 2, 3, 4).finished();
  Eigen::Matrix2d b = a;
  b(1, 0) += 1e-7;
  CHECK(kgtest::isApprox(a, 1e-6).match(b));
  CHECK_FALSE(kgtest::isApprox(a, 1e-9).match(b));
  CHECK_FALSE(kgtest::isApprox(a, 1e-6).match(Eigen::Matrix3d::Identity()));
  b(0, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(kgtest::isApprox(a, 1.0).match(b));
  CHECK(kgtest::isApprox(a, 0.0, 1e-6).match(a * (1 + 1e-7)));

  const auto f = [](const auto& v) { return Eigen::Vector2d(v(0) * v(1), v(0) + 3 * v(1)); };
  const Eigen::Vector2d x(0.5, 2.0);
  Eigen::Matrix2d J;
  J << x(1), x(0), 1, 3;
  const auto good = kgtest::checkJacobian(f, x, J);
  KGTEST_CHECK_GRADIENT(good);
  J(1, 1) = 3.01;
  const auto bad = kgtest::checkJacobian(f, x, J);
  CHECK_FALSE(bad.ok);
  CHECK(bad.worst_row == 1);
  CHECK(bad.worst_col == 1);
  CHECK(bad.max_abs_error == Approx(0.01).epsilon(1e-6));
  CHECK(bad.report().find("FAILED") != std::string::npos);

  std::mt19937 r1(kgtest::testSeed()), r2(kgtest::testSeed());
  CHECK(r1() == r2());
}
