// Tests for kinegrad/ad: the Dual number's layout, construction and arithmetic,
// the gradient/jacobian/hessian helpers, central differences and the shared test
// support helpers (matcher, seeded RNG, gradient check). The math functions, the
// documented conventions and the Eigen integration are in test_ad_math.cpp,
// test_ad_conventions.cpp and test_ad_eigen.cpp (split so that no file needs more
// than 1.5 GB of compiler memory).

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

