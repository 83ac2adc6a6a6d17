#pragma once
// The math functions of kinegrad::Dual, each with its derivative rule in the
// comment above it (include ad/dual.hpp; this file is part of it).

#include "kinegrad/ad/dual.hpp"

namespace kinegrad {

// -----------------------------------------------------------------------------
// Math functions. Each has its derivative rule in the comment above it.
// -----------------------------------------------------------------------------

// sin(x)' = cos(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sin(const Dual<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(T(sin(x.a)), x, T(cos(x.a)));
}

// cos(x)' = -sin(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cos(const Dual<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(T(cos(x.a)), x, T(-sin(x.a)));
}

// tan(x)' = (1 + tan(x)^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> tan(const Dual<T, N>& x) {
  using std::tan;
  const T t = tan(x.a);
  return detail::chain(t, x, T(T(1) + t * t));
}

// asin(x)' = x' / sqrt(1 - x^2)   (|x| = 1: +inf slope, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> asin(const Dual<T, N>& x) {
  using std::asin;
  using std::sqrt;
  return detail::chainSingular(T(asin(x.a)), x, T(T(1) / sqrt(T(1) - x.a * x.a)));
}

// acos(x)' = -x' / sqrt(1 - x^2)  (|x| = 1: -inf slope, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> acos(const Dual<T, N>& x) {
  using std::acos;
  using std::sqrt;
  return detail::chainSingular(T(acos(x.a)), x, T(T(-1) / sqrt(T(1) - x.a * x.a)));
}

// atan(x)' = x' / (1 + x^2)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan(const Dual<T, N>& x) {
  using std::atan;
  return detail::chain(T(atan(x.a)), x, T(T(1) / (T(1) + x.a * x.a)));
}

// atan2(y, x)' = (x y' - y x') / (x^2 + y^2)   (at (0, 0): zero derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const Dual<T, N>& y, const Dual<T, N>& x) {
  using std::atan2;
  const T r2 = x.a * x.a + y.a * y.a;
  if (r2 == T(0)) return detail::chain2(T(atan2(y.a, x.a)), y, T(0), x, T(0));
  const T inv = T(1) / r2;
  return detail::chain2(T(atan2(y.a, x.a)), y, T(x.a * inv), x, T(-y.a * inv));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const Dual<T, N>& y, const detail::NonDeduced<T>& x) {
  return atan2(y, Dual<T, N>(x));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const detail::NonDeduced<T>& y, const Dual<T, N>& x) {
  return atan2(Dual<T, N>(y), x);
}

// sinh(x)' = cosh(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sinh(const Dual<T, N>& x) {
  using std::cosh;
  using std::sinh;
  return detail::chain(T(sinh(x.a)), x, T(cosh(x.a)));
}

// cosh(x)' = sinh(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cosh(const Dual<T, N>& x) {
  using std::cosh;
  using std::sinh;
  return detail::chain(T(cosh(x.a)), x, T(sinh(x.a)));
}

// tanh(x)' = (1 - tanh(x)^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> tanh(const Dual<T, N>& x) {
  using std::tanh;
  const T t = tanh(x.a);
  return detail::chain(t, x, T(T(1) - t * t));
}

// exp(x)' = exp(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> exp(const Dual<T, N>& x) {
  using std::exp;
  const T e = exp(x.a);
  return detail::chain(e, x, e);
}

// expm1(x)' = exp(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> expm1(const Dual<T, N>& x) {
  using std::exp;
  using std::expm1;
  return detail::chain(T(expm1(x.a)), x, T(exp(x.a)));
}

// log(x)' = x' / x   (x = 0: value -inf, slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log(const Dual<T, N>& x) {
  using std::log;
  return detail::chainSingular(T(log(x.a)), x, T(T(1) / (x.a + T(0))));
}

// log1p(x)' = x' / (1 + x)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log1p(const Dual<T, N>& x) {
  using std::log1p;
  return detail::chainSingular(T(log1p(x.a)), x, T(T(1) / (T(1) + x.a)));
}

// log10(x)' = x' / (x ln 10)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log10(const Dual<T, N>& x) {
  using std::log;
  using std::log10;
  return detail::chainSingular(T(log10(x.a)), x, T(T(1) / (x.a * T(log(T(10))))));
}

// sqrt(x)' = x' / (2 sqrt(x))   (x = 0: value 0, slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sqrt(const Dual<T, N>& x) {
  using std::sqrt;
  const T s = sqrt(x.a);
  // s + 0 turns sqrt(-0) = -0 into +0, so the slope at 0 is +inf for either zero.
  return detail::chainSingular(s, x, T(T(0.5) / (s + T(0))));
}

// cbrt(x)' = x' / (3 cbrt(x)^2)   (x = 0: slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cbrt(const Dual<T, N>& x) {
  using std::cbrt;
  const T c = cbrt(x.a);
  return detail::chainSingular(c, x, T(T(1) / (T(3) * c * c)));
}

// pow(x, y)' = y x^(y-1) x'   (y = 0: zero derivative; x = 0: 0 for y > 1,
// x' for y = 1, +-inf for y < 1 with zero lanes staying zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  using std::pow;
  if (y == T(0)) return detail::constantLike(T(1), x);
  return detail::chainSingular(T(pow(x.a, y)), x, T(y * pow(x.a, T(y - T(1)))));
}

// pow(b, y)' = b^y log(b) y'   (b = 0: zero derivative; b < 0: NaN derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const detail::NonDeduced<T>& b, const Dual<T, N>& y) {
  using std::log;
  using std::pow;
  const T p = pow(b, y.a);
  if (b == T(0)) return detail::constantLike(p, y);
  return detail::chainSingular(p, y, T(p * log(b)));
}

// pow(x, y)' = y x^(y-1) x' + x^y log(x) y'   (the two rules above, per term)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::log;
  using std::pow;
  const T p = pow(x.a, y.a);
  Dual<T, N> dx(detail::UninitializedTag{});
  if (y.a == T(0)) {
    DualLanes<T, N>::zero(dx.v, x.v);
  } else {
    detail::scaleSingular(dx.v, x.v, T(y.a * pow(x.a, T(y.a - T(1)))));
  }
  Dual<T, N> dy(detail::UninitializedTag{});
  if (x.a == T(0)) {
    DualLanes<T, N>::zero(dy.v, y.v);
  } else {
    detail::scaleSingular(dy.v, y.v, T(p * log(x.a)));
  }
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = p;
  DualLanes<T, N>::add(r.v, dx.v, dy.v);
  return r;
}

// hypot(x, y)' = (x x' + y y') / hypot(x, y)   (at (0, 0): zero derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::hypot;
  const T h = hypot(x.a, y.a);
  if (h == T(0)) return detail::chain2(h, x, T(0), y, T(0));
  const T inv = T(1) / h;
  return detail::chain2(h, x, T(x.a * inv), y, T(y.a * inv));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return hypot(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return hypot(Dual<T, N>(x), y);
}

// abs(x)' = sign(x) x'   (sign(0) = 0: zero derivative at 0)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> abs(const Dual<T, N>& x) {
  using std::abs;
  const T s = x.a > T(0) ? T(1) : (x.a < T(0) ? T(-1) : T(0));
  return detail::chain(T(abs(x.a)), x, s);
}

// fabs(x)' = sign(x) x'   (same as abs)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fabs(const Dual<T, N>& x) {
  return abs(x);
}

// fmax(x, y)' = x' if x >= y else y'   (ties: x; NaN operands ignored)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::isnan;
  if (isnan(value(x.a))) return y;
  if (isnan(value(y.a))) return x;
  return x.a < y.a ? y : x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return fmax(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return fmax(Dual<T, N>(x), y);
}

// fmin(x, y)' = x' if x <= y else y'   (ties: x; NaN operands ignored)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::isnan;
  if (isnan(value(x.a))) return y;
  if (isnan(value(y.a))) return x;
  return y.a < x.a ? y : x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return fmin(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return fmin(Dual<T, N>(x), y);
}

// floor(x)' = 0
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> floor(const Dual<T, N>& x) {
  using std::floor;
  return detail::constantLike(T(floor(x.a)), x);
}

// ceil(x)' = 0
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> ceil(const Dual<T, N>& x) {
  using std::ceil;
  return detail::constantLike(T(ceil(x.a)), x);
}

// erf(x)' = 2 / sqrt(pi) exp(-x^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> erf(const Dual<T, N>& x) {
  using std::erf;
  using std::exp;
  const T k = T(typename Dual<T, N>::Real(1.1283791670955125738961589031215452));  // 2/sqrt(pi)
  return detail::chain(T(erf(x.a)), x, T(k * exp(-x.a * x.a)));
}

// erfc(x)' = -2 / sqrt(pi) exp(-x^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> erfc(const Dual<T, N>& x) {
  using std::erfc;
  using std::exp;
  const T k = T(typename Dual<T, N>::Real(-1.1283791670955125738961589031215452));
  return detail::chain(T(erfc(x.a)), x, T(k * exp(-x.a * x.a)));
}

/// Value and all N derivative lanes finite.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isfinite(const Dual<T, N>& x) {
  using std::isfinite;
  if (!isfinite(x.a)) return false;
  for (int i = 0; i < x.v.size(); ++i)
    if (!isfinite(x.v[i])) return false;
  return true;
}

/// Value or any derivative lane NaN.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isnan(const Dual<T, N>& x) {
  using std::isnan;
  if (isnan(x.a)) return true;
  for (int i = 0; i < x.v.size(); ++i)
    if (isnan(x.v[i])) return true;
  return false;
}

/// Value or any derivative lane infinite.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isinf(const Dual<T, N>& x) {
  using std::isinf;
  if (isinf(x.a)) return true;
  for (int i = 0; i < x.v.size(); ++i)
    if (isinf(x.v[i])) return true;
  return false;
}

// square(x)' = 2 x x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> square(const Dual<T, N>& x) {
  return detail::chain(T(x.a * x.a), x, T(T(2) * x.a));
}

}  // namespace kinegrad
