#pragma once
// Forward-mode dual numbers: kinegrad::Dual<T, N>.
//
// A Dual holds a value `a` and N derivative lanes `v`: x = a + sum_i v_i e_i
// with e_i e_j = 0. N is a compile-time lane count or Eigen::Dynamic. T is a
// floating-point type or itself a Dual, so Dual<Dual<double, M>, N> carries
// second derivatives.
//
// Layout and speed: for arithmetic T and fixed N the lanes are padded to the
// SIMD width (N = 7 doubles are stored as 8, N = 3 as 4; see
// detail::paddedLaneCount) and held as GCC/Clang vector-extension chunks of
// the target's native vector width (detail::LaneStore: 64 bytes with AVX-512,
// 32 with AVX, 16 with SSE2 or NEON), so each lane kernel is a few
// whole-register operations at -O2 as well as at -march=native; every scalar
// operation is force-inlined. The layout (size, alignment, lane order) is the
// same on every target. The
// lanes are declared before the value (see Dual::v) and seeds are loaded, not
// poked lane by lane, so no lane load waits on a failed store forwarding. Nested
// duals and other sizes use plain arrays with loops. Padding lanes are never read
// back: they may hold any value (including NaN after a singular operation)
// without affecting the N real lanes. Dynamic N stores the lanes in an
// Eigen::VectorX; a Dynamic dual with zero lanes (a constant such as
// `Dual(2.0)` or Eigen's `Scalar(0)`) counts as having all derivatives zero
// and adapts to the lane count of the other operand.
//
// Conventions at awkward points (documented in docs and tested in test_ad):
//  * Singular derivative factors (sqrt(0), cbrt(0), log(0), asin(+-1),
//    acos(+-1), pow(0, y<1)): the factor is +-inf, and a lane that is exactly
//    zero stays exactly zero (0 * inf := 0) while the other lanes become
//    +-inf (the one-sided limit). So sqrt(x^T x) at x = 0 has value 0 and
//    derivative 0 (not NaN), and norm() of a zero dual vector is NaN-free.
//  * abs(0) and sign: derivative sign(a) v with sign(0) = 0, i.e. zero.
//  * atan2(0, 0) and hypot(0, 0): value as std (0), derivative zero.
//  * pow(x, 0) = 1 with zero derivative (also at x = 0); pow(0, y) for y > 1
//    has zero derivative, y == 1 derivative v, 0 < y < 1 +-inf (rule above).
//    pow(b, y) with constant b = 0 has zero derivative w.r.t. y; b < 0 gives a
//    NaN derivative in lanes where y varies.
//  * fmin/fmax: ties pick the first argument; a NaN argument is ignored (as
//    std::fmin/fmax).
//  * floor/ceil: zero derivative everywhere.
//  * isfinite: value and all N derivative lanes finite; isnan / isinf: the
//    value or any lane NaN / infinite.
#include "kinegrad/ad/dual_storage.hpp"

// This header is the whole dual number: the type and its arithmetic here, the math
// functions in ad/dual_math.hpp and the Eigen/std traits in ad/dual_eigen.hpp,
// both included at the end.

namespace kinegrad {

// -----------------------------------------------------------------------------
// Dual
// -----------------------------------------------------------------------------

template <typename T, int N>
struct Dual {
  static_assert(std::is_floating_point<T>::value || detail::IsDual<T>::value,
                "kinegrad::Dual<T, N>: T must be a floating-point type or a Dual");

  using Scalar = T;                                             ///< type of `a` and of each lane
  using Real = typename detail::RealScalarOf<T>::type;          ///< innermost floating type
  using Lanes = DualLanes<T, N>;
  static constexpr int kLanes = N;                              ///< N (may be Eigen::Dynamic)

  // The lanes come first: a copy of a Dual is then split by the compiler into
  // whole lane vectors plus the value, so later vector loads of the lanes are
  // forwarded from the copy's stores. With the value first, a 72-byte copy was
  // moved as bytes [0, 64) + [64, 72) and every lane load straddled the two
  // stores (store-to-load forwarding failure; measured at -O3 and at -O2).
  Lanes v;  ///< derivatives (N lanes)
  T a;      ///< value

  /// Zero value, zero derivatives.
  KINEGRAD_AD_INLINE Dual() : v(), a(0) {}
  /// A constant: value `value`, zero derivatives. Implicit, so plain scalars
  /// mix with duals and Eigen's Scalar(0), Scalar(1) work.
  KINEGRAD_AD_INLINE Dual(const T& value) : v(), a(value) {}  // NOLINT: implicit on purpose
  /// An independent variable: value `value`, derivative 1 in lane `lane`
  /// (fixed N only; Dynamic needs the lane count, see the 3-argument form).
  KINEGRAD_AD_INLINE Dual(const T& value, int lane) : v(detail::UninitializedTag{}), a(value) {
    static_assert(N != Eigen::Dynamic,
                  "Dual<T, Eigen::Dynamic>(value, lane) needs the lane count: Dual(value, lane, lanes)");
    KINEGRAD_ASSERT(lane >= 0 && lane < N, "Dual(value, lane): lane out of range");
    v.setUnit(lane);
  }
  /// An independent variable with `lanes` derivative lanes, 1 in lane `lane`.
  /// For fixed N, `lanes` must equal N.
  Dual(const T& value, int lane, int lanes) : v(), a(value) {
    KINEGRAD_CHECK(lanes >= 0 && (N == Eigen::Dynamic || lanes == N), SizeError,
                   "Dual(value, lane, lanes): lanes: expected ", N == Eigen::Dynamic ? lanes : N,
                   ", got ", lanes);
    KINEGRAD_CHECK(lane >= 0 && lane < lanes, SizeError, "Dual(value, lane, lanes): lane: expected 0..",
                   lanes - 1, ", got ", lane);
    v.resize(lanes);
    v[lane] = T(1);
  }
  /// Value and derivative lanes.
  KINEGRAD_AD_INLINE Dual(const T& value, const Lanes& lanes) : v(lanes), a(value) {}
  template <typename Derived>
  Dual(const T& value, const Eigen::MatrixBase<Derived>& lanes) : v(lanes), a(value) {}
  /// Constant from a plain number for nested duals (e.g. 2.0 or 0 into
  /// Dual<Dual<double, 3>, 3>), which would otherwise need two conversions.
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual(const R& value) : v(), a(Real(value)) {}  // NOLINT: implicit on purpose
  /// Internal: value set, lanes to be written by the caller.
  KINEGRAD_AD_INLINE Dual(detail::UninitializedTag tag) : v(tag), a() {}

  KINEGRAD_AD_INLINE Dual& operator+=(const Dual& y) {
    a += y.a;
    Lanes::add(v, v, y.v);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator-=(const Dual& y) {
    a -= y.a;
    Lanes::sub(v, v, y.v);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator*=(const Dual& y) { return *this = *this * y; }
  KINEGRAD_AD_INLINE Dual& operator/=(const Dual& y) { return *this = *this / y; }
  KINEGRAD_AD_INLINE Dual& operator+=(const T& s) {
    a += s;
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator-=(const T& s) {
    a -= s;
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator*=(const T& s) {
    a *= s;
    Lanes::scale(v, v, s);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator/=(const T& s) { return *this *= T(1) / s; }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator+=(const R& s) {
    a += Real(s);
    return *this;
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator-=(const R& s) {
    a -= Real(s);
    return *this;
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator*=(const R& s) {
    return *this *= T(Real(s));
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator/=(const R& s) {
    return *this *= T(Real(1) / Real(s));
  }

};

// value(x), the innermost plain value of any scalar (`value(2.0) == 2.0`, and for a
// (nested) dual the value of its value), is in kinegrad/scalar.hpp.

namespace detail {

// A lane (or a coefficient) that is exactly zero, nested duals included.
template <typename T>
KINEGRAD_AD_INLINE bool isExactZero(const T& x) {
  if constexpr (std::is_arithmetic<T>::value) {
    return x == T(0);
  } else {
    if (!isExactZero(x.a)) return false;
    for (int i = 0; i < x.v.size(); ++i)
      if (!isExactZero(x.v[i])) return false;
    return true;
  }
}

// a * b with 0 * (anything) := 0, recursively through nested duals (so the
// value part of a nested lane follows the same rule as a plain lane).
template <typename T>
T singularProduct(const T& a, const T& b) {
  if constexpr (std::is_arithmetic<T>::value) {
    return (a == T(0) || b == T(0)) ? T(0) : T(a * b);
  } else {
    T r;
    r.a = singularProduct(a.a, b.a);
    const int n = std::max(a.v.size(), b.v.size());
    r.v.resize(n);
    for (int i = 0; i < n; ++i)
      r.v[i] = singularProduct(a.a, b.v.lane(i)) + singularProduct(b.a, a.v.lane(i));
    return r;
  }
}

// r = c * x where c is a derivative factor that is infinite at a singular
// point: lanes that are exactly zero stay zero instead of turning into NaN.
template <typename T, int N>
KINEGRAD_AD_INLINE void scaleSingular(DualLanes<T, N>& r, const DualLanes<T, N>& x, const T& c) {
  if (KINEGRAD_AD_LIKELY(std::isfinite(value(c)))) {
    DualLanes<T, N>::scale(r, x, c);
  } else {
    DualLanes<T, N> out;  // zeroed, padding included
    out.resize(x.size());
    for (int i = 0; i < x.size(); ++i) out[i] = singularProduct(c, x[i]);
    r = out;
  }
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chain(const T& value, const Dual<T, N>& x, const T& slope) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::scale(r.v, x.v, slope);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chainSingular(const T& value, const Dual<T, N>& x, const T& slope) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  scaleSingular(r.v, x.v, slope);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chain2(const T& value, const Dual<T, N>& x, const T& cx,
                                     const Dual<T, N>& y, const T& cy) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::combine(r.v, x.v, cx, y.v, cy);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> constantLike(const T& value, const Dual<T, N>& x) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::zero(r.v, x.v);
  return r;
}

}  // namespace detail

// -----------------------------------------------------------------------------
// Arithmetic. Scalar operands may be T (the lane type) or, for nested duals,
// the innermost real type; both convert implicitly from int/float literals.
// -----------------------------------------------------------------------------

template <typename T, int N>
KINEGRAD_AD_INLINE const Dual<T, N>& operator+(const Dual<T, N>& x) {
  return x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = -x.a;
  DualLanes<T, N>::negate(r.v, x.v);
  return r;
}

// (x + y)' = x' + y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator+(const Dual<T, N>& x, const Dual<T, N>& y) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = x.a + y.a;
  DualLanes<T, N>::add(r.v, x.v, y.v);
  return r;
}
// (x - y)' = x' - y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x, const Dual<T, N>& y) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = x.a - y.a;
  DualLanes<T, N>::sub(r.v, x.v, y.v);
  return r;
}
// (x y)' = x' y + x y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator*(const Dual<T, N>& x, const Dual<T, N>& y) {
  return detail::chain2(T(x.a * y.a), x, y.a, y, x.a);
}
// (x / y)' = (x' - (x / y) y') / y
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator/(const Dual<T, N>& x, const Dual<T, N>& y) {
  const T inv = T(1) / y.a;
  const T q = x.a * inv;
  return detail::chain2(q, x, inv, y, T(-q * inv));
}

#define KINEGRAD_AD_SCALAR_OPS(ScalarT, Enable)                                                    \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator+(const Dual<T, N>& x, const ScalarT& s) {                \
    Dual<T, N> r(x);                                                                              \
    r.a += s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator+(const ScalarT& s, const Dual<T, N>& x) {                \
    Dual<T, N> r(x);                                                                              \
    r.a += s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x, const ScalarT& s) {                \
    Dual<T, N> r(x);                                                                              \
    r.a -= s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator-(const ScalarT& s, const Dual<T, N>& x) {                \
    Dual<T, N> r(detail::UninitializedTag{});                                                     \
    r.a = s - x.a;                                                                                \
    DualLanes<T, N>::negate(r.v, x.v);                                                            \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator*(const Dual<T, N>& x, const ScalarT& s) {                \
    return detail::chain(T(x.a * s), x, T(s));                                                    \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator*(const ScalarT& s, const Dual<T, N>& x) {                \
    return detail::chain(T(x.a * s), x, T(s));                                                    \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator/(const Dual<T, N>& x, const ScalarT& s) {                \
    const T inv = T(1) / T(s);                                                                    \
    return detail::chain(T(x.a * inv), x, inv);                                                   \
  }                                                                                               \
  /* (s / x)' = -s x' / x^2 */                                                                    \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator/(const ScalarT& s, const Dual<T, N>& x) {                \
    const T inv = T(1) / x.a;                                                                     \
    const T q = s * inv;                                                                          \
    return detail::chain(q, x, T(-q * inv));                                                      \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator==(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a == s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator==(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s == x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator!=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a != s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator!=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s != x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<(const Dual<T, N>& x, const ScalarT& s) {                      \
    return x.a < s;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<(const ScalarT& s, const Dual<T, N>& x) {                      \
    return s < x.a;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a <= s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s <= x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>(const Dual<T, N>& x, const ScalarT& s) {                      \
    return x.a > s;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>(const ScalarT& s, const Dual<T, N>& x) {                      \
    return s > x.a;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a >= s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s >= x.a;                                                                              \
  }

#define KINEGRAD_AD_COMMA ,
// Dual op T (T non-deduced, so literals and implicit conversions work).
KINEGRAD_AD_SCALAR_OPS(detail::NonDeduced<T>, )
// Dual<Dual<R>> op R: the innermost real type, for nested duals only.
KINEGRAD_AD_SCALAR_OPS(
    typename Dual<T KINEGRAD_AD_COMMA N>::Real,
    KINEGRAD_AD_COMMA typename = std::enable_if_t<detail::IsDual<T>::value>)
#undef KINEGRAD_AD_COMMA
#undef KINEGRAD_AD_SCALAR_OPS

// Comparisons look at the value only.
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator==(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a == y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator!=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a != y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator<(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a < y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator<=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a <= y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator>(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a > y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator>=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a >= y.a;
}

/// Prints "a[v0, v1, ...]".
template <typename T, int N>
std::ostream& operator<<(std::ostream& os, const Dual<T, N>& x) {
  os << x.a << "[";
  for (int i = 0; i < x.v.size(); ++i) os << (i ? ", " : "") << x.v[i];
  return os << "]";
}

}  // namespace kinegrad

#include "kinegrad/ad/dual_math.hpp"
#include "kinegrad/ad/dual_eigen.hpp"
