#pragma once
// sinCos(x, s, c): sine and cosine of one angle together.
//
// For double it is an inline polynomial (no libm call), so forward kinematics
// can interleave it with the matrix arithmetic: |x| ≤ 1e5 is reduced by
// x = k·π/2 + r with a three-part Cody–Waite split of π/2 (k·C1 and k·C2 are
// exact for |k| < 2^20), then sin r and cos r on |r| ≤ π/4 from their Taylor
// series to r^17 and r^18 (truncation error < 1e-19). Accuracy is within a
// few ulp of std::sin / std::cos (tested); larger |x|, inf and NaN fall back
// to std. Every other scalar (float, dual numbers) uses sin/cos found by ADL.

#include <cmath>
#include <type_traits>

namespace kinegrad {
namespace detail {

inline void sinCosDouble(double x, double& s, double& c) {
  if (!(std::abs(x) <= 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
  constexpr double kC1 = 0x1.921fb54400000p+0;  // π/2 = kC1 + kC2 + kC3
  constexpr double kC2 = 0x1.0b4611a600000p-34;
  constexpr double kC3 = 0x1.3198a2e037073p-69;
  const double k = std::nearbyint(x * kTwoOverPi);
  const double r = ((x - k * kC1) - k * kC2) - k * kC3;
  const double r2 = r * r;
  // sin r = r − r³/3! + r⁵/5! − …, cos r = 1 − r²/2! + r⁴/4! − … (Horner in r²).
  double ps = 1.0 / 355687428096000.0;       // 1/17!
  ps = ps * r2 - 1.0 / 1307674368000.0;      // 1/15!
  ps = ps * r2 + 1.0 / 6227020800.0;         // 1/13!
  ps = ps * r2 - 1.0 / 39916800.0;           // 1/11!
  ps = ps * r2 + 1.0 / 362880.0;             // 1/9!
  ps = ps * r2 - 1.0 / 5040.0;               // 1/7!
  ps = ps * r2 + 1.0 / 120.0;                // 1/5!
  ps = ps * r2 - 1.0 / 6.0;                  // 1/3!
  const double sr = r + r * r2 * ps;
  double pc = 1.0 / 6402373705728000.0;      // 1/18!
  pc = pc * r2 - 1.0 / 20922789888000.0;     // 1/16!
  pc = pc * r2 + 1.0 / 87178291200.0;        // 1/14!
  pc = pc * r2 - 1.0 / 479001600.0;          // 1/12!
  pc = pc * r2 + 1.0 / 3628800.0;            // 1/10!
  pc = pc * r2 - 1.0 / 40320.0;              // 1/8!
  pc = pc * r2 + 1.0 / 720.0;                // 1/6!
  pc = pc * r2 - 1.0 / 24.0;                 // 1/4!
  const double cr = (1.0 - 0.5 * r2) - r2 * r2 * pc;
  // Quadrant k mod 4: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
  switch (static_cast<long long>(k) & 3) {
    case 0: s = sr; c = cr; break;
    case 1: s = cr; c = -sr; break;
    case 2: s = -sr; c = -cr; break;
    default: s = -cr; c = sr; break;
  }
}

}  // namespace detail

/// s = sin(x), c = cos(x).
template <class S>
inline void sinCos(const S& x, S& s, S& c) {
  if constexpr (std::is_same<S, double>::value) {
    detail::sinCosDouble(x, s, c);
  } else {
    using std::cos;
    using std::sin;
    s = sin(x);
    c = cos(x);
  }
}

}  // namespace kinegrad
