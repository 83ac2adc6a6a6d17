#pragma once
// Shared by the tests of kinegrad/ad (test_ad*.cpp): the dual types under test, a
// uniform probe for seeding and reading lanes, and the noinline close/difference
// checks (compiled once per file, which keeps the many instantiations light).

#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <type_traits>
#include <utility>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"

namespace kgtest_ad {

using kinegrad::Dual;
using kinegrad::value;

using DualF2 = Dual<float, 2>;
using DualD2 = Dual<double, 2>;
using DualD3 = Dual<double, 3>;
using DualD7 = Dual<double, 7>;  // padded storage (8 lanes)
using DualDX = Dual<double, Eigen::Dynamic>;
using DualDD = Dual<Dual<double, 2>, 2>;  // nested: second derivatives

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kPi = 3.14159265358979323846;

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
inline __attribute__((noinline)) void checkClose(double actual, double expected, double tol, const char* what) {
  INFO(what);
  CHECK_THAT(actual, Catch::Matchers::WithinAbs(expected, tol * (1.0 + std::abs(expected))));
}

inline __attribute__((noinline)) double fivePoint(const std::function<double(double)>& f, double x) {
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

}  // namespace kgtest_ad
