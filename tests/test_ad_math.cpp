// Tests for kinegrad/ad: every math function of the Dual number against central
// differences, for every dual type (float, double, padded, dynamic, nested).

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

