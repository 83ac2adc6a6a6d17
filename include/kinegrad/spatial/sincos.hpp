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
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace kinegrad {
namespace detail {

/// sin and cos of |x| <= 1e5 (the caller checks): the polynomial of sinCosDouble without its
/// fallback and without a branch, so that a loop over many angles vectorises.
inline void sinCosReduced(double x, double& s, double& c) {
  constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
  constexpr double kC1 = 0x1.921fb54400000p+0;  // π/2 = kC1 + kC2 + kC3
  constexpr double kC2 = 0x1.0b4611a600000p-34;
  constexpr double kC3 = 0x1.3198a2e037073p-69;
  // k = the nearest integer to x·2/π by adding and subtracting 1.5·2^52 (exact for |k| < 2^51 in
  // the default rounding mode; std::nearbyint is a libm call without SSE4.1, i.e. at plain -O2
  // and -O3); k mod 4 is then in the low bits of the sum. -ffast-math may fold the pair away,
  // so it keeps nearbyint.
#if defined(__FAST_MATH__)
  const double k = std::nearbyint(x * kTwoOverPi);
  const std::uint64_t quadrant = static_cast<std::uint64_t>(static_cast<std::int64_t>(k));
#else
  constexpr double kRound = 0x1.8p52;
  const double shifted = x * kTwoOverPi + kRound;
  const double k = shifted - kRound;
  std::uint64_t quadrant;
  std::memcpy(&quadrant, &shifted, sizeof quadrant);
#endif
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
  // Quadrant k mod 4: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s), selected with bit masks.
  const std::uint64_t odd = std::uint64_t(0) - (quadrant & 1);  // all ones when k is odd
  const std::uint64_t negate = (quadrant & 2) << 62;             // the sign bit when k mod 4 is 2 or 3
  constexpr std::uint64_t kSign = std::uint64_t(1) << 63;
  std::uint64_t sb, cb;
  std::memcpy(&sb, &sr, sizeof sb);
  std::memcpy(&cb, &cr, sizeof cb);
  const std::uint64_t s_bits = ((cb & odd) | (sb & ~odd)) ^ negate;
  const std::uint64_t c_bits = (((sb ^ kSign) & odd) | (cb & ~odd)) ^ negate;
  std::memcpy(&s, &s_bits, sizeof s);
  std::memcpy(&c, &c_bits, sizeof c);
}

inline void sinCosDouble(double x, double& s, double& c) {
  if (!(std::abs(x) <= 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  sinCosReduced(x, s, c);
}

}  // namespace detail

template <typename T, int N>
struct Dual;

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

/// sinCos of a dual number (ad/dual.hpp): the value's sine and cosine once (by sinCos of the
/// value type: the polynomial for double), then the lanes scaled by cos and −sin. sin(x) and
/// cos(x) separately would evaluate both of libm's functions twice.
template <typename T, int N>
inline void sinCos(const Dual<T, N>& x, Dual<T, N>& s, Dual<T, N>& c) {
  T sa, ca;
  sinCos(x.a, sa, ca);
  const Dual<T, N> lanes = x - x.a;  // value 0, x's derivative lanes
  s = lanes * ca + sa;
  c = lanes * (-sa) + ca;
}

/// s[i] = sin(x[i]), c[i] = cos(x[i]) for i < n (double): the same values as sinCos, computed
/// in one loop that the compiler vectorises when every |x[i]| <= 1e5 (the forward kinematics
/// computes all its joints' sines and cosines this way, off the chain's critical path).
inline void sinCosArray(const double* x, double* s, double* c, int n) {
  bool reduced = true;
  for (int i = 0; i < n; ++i) reduced &= std::abs(x[i]) <= 1e5;
  if (reduced) {
    for (int i = 0; i < n; ++i) detail::sinCosReduced(x[i], s[i], c[i]);
  } else {
    for (int i = 0; i < n; ++i) detail::sinCosDouble(x[i], s[i], c[i]);
  }
}

}  // namespace kinegrad
