#pragma once
// Finite-difference derivatives, the reference that tests (and users) compare
// analytic and AD derivatives against.
//
// f takes an Eigen column vector of S (centralDifferenceDerivative: a single
// S) and returns an S or an Eigen column vector of S. Coordinate i is stepped
// by h_i = h * max(1, |x_i|). order = 2 is the classic central difference
//   (f(x + h) - f(x - h)) / 2h,                       error O(h^2);
// order = 4 the five-point stencil
//   (-f(x + 2h) + 8 f(x + h) - 8 f(x - h) + f(x - 2h)) / 12h,  error O(h^4).
// The default step (h <= 0) is eps^(1/3) for order 2 and eps^(1/5) for order 4,
// which balances truncation against rounding.

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "kinegrad/errors.hpp"

namespace kinegrad {

namespace detail {

template <typename S>
S defaultDifferenceStep(int order) {
  using std::pow;
  const S eps = std::numeric_limits<S>::epsilon();
  return order == 4 ? S(pow(eps, S(0.2))) : S(pow(eps, S(1) / S(3)));
}

template <typename Y>
constexpr int numericOutputRows() {
  if constexpr (std::is_arithmetic<Y>::value) {
    return 1;
  } else {
    static_assert(Y::ColsAtCompileTime == 1 || Y::ColsAtCompileTime == Eigen::Dynamic,
                  "kinegrad::centralDifferenceJacobian: f must return a scalar or a column vector");
    return Y::RowsAtCompileTime;
  }
}

template <typename S, int Rows, typename Y>
Eigen::Matrix<S, Rows, 1> asColumn(const Y& y) {
  if constexpr (std::is_arithmetic<Y>::value) {
    Eigen::Matrix<S, Rows, 1> c;
    c.resize(1);
    c(0) = y;
    return c;
  } else {
    return y;
  }
}

inline void checkOrder(int order, const char* who) {
  KINEGRAD_CHECK(order == 2 || order == 4, ValueError, who, ": order: expected 2 or 4, got ", order);
}

}  // namespace detail

/// d f / d x of a scalar function of one scalar.
template <typename F, typename S, typename = std::enable_if_t<std::is_floating_point<S>::value>>
auto centralDifferenceDerivative(F&& f, S x, S h = S(0), int order = 2) {
  using std::abs;
  detail::checkOrder(order, "centralDifferenceDerivative");
  if (!(h > S(0))) h = detail::defaultDifferenceStep<S>(order);
  const S step = h * std::max(S(1), S(abs(x)));
  if (order == 2) return (f(x + step) - f(x - step)) / (S(2) * step);
  return (-f(x + S(2) * step) + S(8) * f(x + step) - S(8) * f(x - step) + f(x - S(2) * step)) /
         (S(12) * step);
}

/// J_f_x by central differences: rows are outputs (a scalar f gives one row).
template <typename F, typename Derived,
          typename Y = std::decay_t<decltype(std::declval<F&>()(
              std::declval<const Eigen::Matrix<typename Derived::Scalar, Derived::RowsAtCompileTime, 1>&>()))>>
Eigen::Matrix<typename Derived::Scalar, detail::numericOutputRows<Y>(), Derived::RowsAtCompileTime>
centralDifferenceJacobian(F&& f, const Eigen::MatrixBase<Derived>& x,
                          typename Derived::Scalar h = typename Derived::Scalar(0), int order = 2) {
  using S = typename Derived::Scalar;
  using std::abs;
  constexpr int Size = Derived::RowsAtCompileTime;
  constexpr int Rows = detail::numericOutputRows<Y>();
  static_assert(std::is_floating_point<S>::value,
                "kinegrad::centralDifferenceJacobian: x must hold float or double");
  KINEGRAD_CHECK(x.cols() == 1, SizeError, "centralDifferenceJacobian: x: expected 1 column, got ",
                 x.cols());
  detail::checkOrder(order, "centralDifferenceJacobian");
  if (!(h > S(0))) h = detail::defaultDifferenceStep<S>(order);

  Eigen::Matrix<S, Size, 1> xp = x;
  const Eigen::Index n = xp.rows();
  auto eval = [&](Eigen::Index i, S offset) {
    const S saved = xp(i);
    xp(i) = saved + offset;
    Eigen::Matrix<S, Rows, 1> y = detail::asColumn<S, Rows>(f(std::as_const(xp)));
    xp(i) = saved;
    return y;
  };
  // One evaluation at x fixes the output size, so J is allocated once.
  const Eigen::Index m = detail::asColumn<S, Rows>(f(std::as_const(xp))).rows();
  Eigen::Matrix<S, Rows, Size> J(m, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const S step = h * std::max(S(1), S(abs(xp(i))));
    Eigen::Matrix<S, Rows, 1> column;
    if (order == 2) {
      column = (eval(i, step) - eval(i, -step)) / (S(2) * step);
    } else {
      column = (S(8) * (eval(i, step) - eval(i, -step)) - (eval(i, S(2) * step) - eval(i, S(-2) * step))) /
               (S(12) * step);
    }
    KINEGRAD_CHECK(column.rows() == m, SizeError,
                   "centralDifferenceJacobian: f changed its output size: expected ", m, ", got ",
                   column.rows());
    J.col(i) = column;
  }
  return J;
}

/// Gradient of a scalar f by central differences (the transposed one-row Jacobian).
template <typename F, typename Derived>
Eigen::Matrix<typename Derived::Scalar, Derived::RowsAtCompileTime, 1> centralDifferenceGradient(
    F&& f, const Eigen::MatrixBase<Derived>& x, typename Derived::Scalar h = typename Derived::Scalar(0),
    int order = 2) {
  return centralDifferenceJacobian(std::forward<F>(f), x, h, order).transpose();
}

/// Hessian of a scalar f by second central differences:
///   H_ij = (f(x + h_i e_i + h_j e_j) - f(x + h_i e_i - h_j e_j)
///           - f(x - h_i e_i + h_j e_j) + f(x - h_i e_i - h_j e_j)) / (4 h_i h_j),
/// error O(h^2). The default step is eps^(1/4). The result is symmetric.
template <typename F, typename Derived>
Eigen::Matrix<typename Derived::Scalar, Derived::RowsAtCompileTime, Derived::RowsAtCompileTime>
centralDifferenceHessian(F&& f, const Eigen::MatrixBase<Derived>& x,
                         typename Derived::Scalar h = typename Derived::Scalar(0)) {
  using S = typename Derived::Scalar;
  using std::abs;
  using std::pow;
  constexpr int Size = Derived::RowsAtCompileTime;
  KINEGRAD_CHECK(x.cols() == 1, SizeError, "centralDifferenceHessian: x: expected 1 column, got ",
                 x.cols());
  if (!(h > S(0))) h = S(pow(std::numeric_limits<S>::epsilon(), S(0.25)));
  Eigen::Matrix<S, Size, 1> xp = x;
  const Eigen::Index n = xp.rows();
  Eigen::Matrix<S, Size, 1> step;
  step.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) step(i) = h * std::max(S(1), S(abs(xp(i))));
  auto at = [&](Eigen::Index i, S di, Eigen::Index j, S dj) {
    const S si = xp(i), sj = xp(j);
    xp(i) += di;
    xp(j) += dj;
    const S y = f(std::as_const(xp));
    xp(i) = si;
    xp(j) = sj;
    return y;
  };
  Eigen::Matrix<S, Size, Size> H(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i; j < n; ++j) {
      const S hi = step(i), hj = step(j);
      S value;
      if (i == j) {
        value = (at(i, S(2) * hi, i, S(0)) - S(2) * at(i, S(0), i, S(0)) + at(i, S(-2) * hi, i, S(0))) /
                (S(4) * hi * hi);
      } else {
        value = (at(i, hi, j, hj) - at(i, hi, j, -hj) - at(i, -hi, j, hj) + at(i, -hi, j, -hj)) /
                (S(4) * hi * hj);
      }
      H(i, j) = value;
      H(j, i) = value;
    }
  }
  return H;
}

}  // namespace kinegrad
