#pragma once
// Gradients, Jacobians and Hessians of generic functions by forward-mode AD.
//
// f is a generic callable, typically `[](const auto& x) { ... }`, taking an
// Eigen column vector of some scalar S (here a Dual) and returning an S
// (gradient, hessian) or an Eigen column vector of S (jacobian).
//
// Lanes: the number of derivative lanes per pass. The default (0) picks the
// input size when it is known at compile time and small (<= 16 for
// gradient/jacobian, <= 8 for hessian), and 8 otherwise (one AVX-512 register
// of doubles). An input larger than the lane count is handled in chunks: f is
// evaluated ceil(n / Lanes) times (the Hessian: once per pair of chunks,
// upper triangle only). Lanes = Eigen::Dynamic differentiates all inputs in one
// pass with heap-allocated lanes.

#include <algorithm>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/errors.hpp"

namespace kinegrad {

/// f(x) and its gradient.
template <typename Scalar, int Size>
struct GradientResult {
  Scalar value;
  Eigen::Matrix<Scalar, Size, 1> gradient;
};

/// f(x) and its Jacobian (J_f_x: rows are outputs, columns inputs).
template <typename Scalar, int Rows, int Cols>
struct JacobianResult {
  Eigen::Matrix<Scalar, Rows, 1> value;
  Eigen::Matrix<Scalar, Rows, Cols> jacobian;
};

/// f(x), its gradient and its Hessian.
template <typename Scalar, int Size>
struct HessianResult {
  Scalar value;
  Eigen::Matrix<Scalar, Size, 1> gradient;
  Eigen::Matrix<Scalar, Size, Size> hessian;
};

namespace detail {

template <int Lanes, int Size, int AutoMax>
constexpr int resolveLanes() {
  static_assert(Lanes == 0 || Lanes == Eigen::Dynamic || Lanes > 0,
                "kinegrad: Lanes must be 0 (automatic), positive or Eigen::Dynamic");
  if constexpr (Lanes != 0) {
    return Lanes;
  } else if constexpr (Size != Eigen::Dynamic && Size > 0 && Size <= AutoMax) {
    return Size;
  } else {
    return 8;
  }
}

template <typename Derived>
void checkColumnVector(const Eigen::MatrixBase<Derived>& x, const char* who) {
  static_assert(Derived::ColsAtCompileTime == 1 || Derived::ColsAtCompileTime == Eigen::Dynamic,
                "kinegrad: x must be a column vector");
  KINEGRAD_CHECK(x.cols() == 1, SizeError, who, ": x: expected a column vector (1 column), got ",
                 x.cols(), " columns");
}

// Seeds input i of a pass covering inputs [begin, begin + lanes) of n.
template <typename D>
D seedVariable(const typename D::Scalar& value, Eigen::Index i, Eigen::Index begin, Eigen::Index n) {
  if constexpr (D::kLanes == Eigen::Dynamic) {
    return D(value, static_cast<int>(i), static_cast<int>(n));
  } else {
    (void)n;
    return D(value, static_cast<int>(i - begin));
  }
}

template <typename D>
Eigen::Index passWidth(Eigen::Index n) {
  if constexpr (D::kLanes == Eigen::Dynamic) {
    return n > 0 ? n : 1;
  } else {
    return D::kLanes;
  }
}

template <typename D>
D unseededConstant(const typename D::Scalar& value, Eigen::Index n) {
  if constexpr (D::kLanes == Eigen::Dynamic) {
    D d(value);
    d.v.resize(static_cast<int>(n));
    return d;
  } else {
    (void)n;
    return D(value);
  }
}

template <typename Y>
constexpr int outputRows() {
  if constexpr (detail::IsDual<Y>::value) {
    return 1;
  } else {
    static_assert(std::is_base_of<Eigen::EigenBase<Y>, Y>::value,
                  "kinegrad::jacobian: f must return a Dual or an Eigen column vector of Dual");
    static_assert(Y::ColsAtCompileTime == 1 || Y::ColsAtCompileTime == Eigen::Dynamic,
                  "kinegrad::jacobian: f must return a column vector");
    return Y::RowsAtCompileTime;
  }
}

}  // namespace detail

/// Value and gradient of scalar f at x.
template <int Lanes = 0, typename F, typename Derived>
GradientResult<typename Derived::Scalar, Derived::RowsAtCompileTime> gradient(
    F&& f, const Eigen::MatrixBase<Derived>& x) {
  using S = typename Derived::Scalar;
  constexpr int Size = Derived::RowsAtCompileTime;
  using D = Dual<S, detail::resolveLanes<Lanes, Size, 16>()>;
  detail::checkColumnVector(x, "gradient");
  const Eigen::Index n = x.rows();
  const Eigen::Index width = detail::passWidth<D>(n);

  Eigen::Matrix<D, Size, 1> xd;
  xd.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) xd(i) = detail::unseededConstant<D>(x(i), n);

  GradientResult<S, Size> out;
  out.gradient.resize(n);
  Eigen::Index begin = 0;
  do {
    const Eigen::Index end = std::min(n, begin + width);
    for (Eigen::Index i = begin; i < end; ++i) xd(i) = detail::seedVariable<D>(x(i), i, begin, n);
    const D y = f(std::as_const(xd));
    out.value = y.a;
    for (Eigen::Index i = begin; i < end; ++i) out.gradient(i) = y.v.lane(static_cast<int>(i - begin));
    for (Eigen::Index i = begin; i < end; ++i) xd(i) = detail::unseededConstant<D>(x(i), n);
    begin = end;
  } while (begin < n);
  return out;
}

/// Value and Jacobian of vector f at x (f may also return a single Dual: one row).
template <int Lanes = 0, typename F, typename Derived,
          typename D = Dual<typename Derived::Scalar,
                            detail::resolveLanes<Lanes, Derived::RowsAtCompileTime, 16>()>,
          typename Y = std::decay_t<decltype(std::declval<F&>()(
              std::declval<const Eigen::Matrix<D, Derived::RowsAtCompileTime, 1>&>()))>>
JacobianResult<typename Derived::Scalar, detail::outputRows<Y>(), Derived::RowsAtCompileTime> jacobian(
    F&& f, const Eigen::MatrixBase<Derived>& x) {
  using S = typename Derived::Scalar;
  constexpr int Size = Derived::RowsAtCompileTime;
  constexpr int Rows = detail::outputRows<Y>();
  detail::checkColumnVector(x, "jacobian");
  const Eigen::Index n = x.rows();
  const Eigen::Index width = detail::passWidth<D>(n);

  Eigen::Matrix<D, Size, 1> xd;
  xd.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) xd(i) = detail::unseededConstant<D>(x(i), n);

  JacobianResult<S, Rows, Size> out;
  Eigen::Index begin = 0;
  bool first = true;
  do {
    const Eigen::Index end = std::min(n, begin + width);
    for (Eigen::Index i = begin; i < end; ++i) xd(i) = detail::seedVariable<D>(x(i), i, begin, n);
    Eigen::Matrix<D, Rows, 1> y;
    if constexpr (detail::IsDual<Y>::value) {
      y(0) = f(std::as_const(xd));
    } else {
      y = f(std::as_const(xd));
    }
    if (first) {
      out.value.resize(y.rows());
      out.jacobian.resize(y.rows(), n);
      for (Eigen::Index r = 0; r < y.rows(); ++r) out.value(r) = y(r).a;
      first = false;
    } else {
      KINEGRAD_CHECK(y.rows() == out.value.rows(), SizeError,
                     "jacobian: f returned a different number of rows between passes: expected ",
                     out.value.rows(), ", got ", y.rows());
    }
    for (Eigen::Index r = 0; r < y.rows(); ++r)
      for (Eigen::Index i = begin; i < end; ++i)
        out.jacobian(r, i) = y(r).v.lane(static_cast<int>(i - begin));
    for (Eigen::Index i = begin; i < end; ++i) xd(i) = detail::unseededConstant<D>(x(i), n);
    begin = end;
  } while (begin < n);
  return out;
}

/// Value, gradient and Hessian of scalar f at x, through nested duals
/// Dual<Dual<S, Lanes>, Lanes>. Chunked inputs take one pass per pair of
/// chunks (I <= J); the lower triangle is filled by symmetry.
template <int Lanes = 0, typename F, typename Derived>
HessianResult<typename Derived::Scalar, Derived::RowsAtCompileTime> hessian(
    F&& f, const Eigen::MatrixBase<Derived>& x) {
  using S = typename Derived::Scalar;
  constexpr int Size = Derived::RowsAtCompileTime;
  constexpr int L = detail::resolveLanes<Lanes, Size, 8>();
  using Inner = Dual<S, L>;
  using D = Dual<Inner, L>;
  detail::checkColumnVector(x, "hessian");
  const Eigen::Index n = x.rows();
  const Eigen::Index width = detail::passWidth<Inner>(n);

  HessianResult<S, Size> out;
  out.gradient.resize(n);
  out.hessian.resize(n, n);
  Eigen::Matrix<D, Size, 1> xd;
  xd.resize(n);
  auto reset = [&]() {
    for (Eigen::Index i = 0; i < n; ++i)
      xd(i) = detail::unseededConstant<D>(detail::unseededConstant<Inner>(x(i), n), n);
  };
  reset();
  Eigen::Index outer_begin = 0;
  do {
    const Eigen::Index outer_end = std::min(n, outer_begin + width);
    Eigen::Index inner_begin = outer_begin;
    do {
      const Eigen::Index inner_end = std::min(n, inner_begin + width);
      reset();
      for (Eigen::Index i = inner_begin; i < inner_end; ++i)
        xd(i).a = detail::seedVariable<Inner>(x(i), i, inner_begin, n);
      for (Eigen::Index i = outer_begin; i < outer_end; ++i) {
        const Inner inner = xd(i).a;
        xd(i) = detail::seedVariable<D>(inner, i, outer_begin, n);
      }
      const D y = f(std::as_const(xd));
      out.value = y.a.a;
      for (Eigen::Index i = outer_begin; i < outer_end; ++i) {
        const Inner dyi = y.v.lane(static_cast<int>(i - outer_begin));
        if (inner_begin == outer_begin) out.gradient(i) = dyi.a;
        for (Eigen::Index j = inner_begin; j < inner_end; ++j) {
          const S h = dyi.v.lane(static_cast<int>(j - inner_begin));
          out.hessian(i, j) = h;
          out.hessian(j, i) = h;
        }
      }
      inner_begin = inner_end;
    } while (inner_begin < n);
    outer_begin = outer_end;
  } while (outer_begin < n);
  return out;
}

}  // namespace kinegrad
