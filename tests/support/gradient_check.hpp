#pragma once
// Finite-difference gradient checks shared by every test area.
//
// Two entry points, both returning a GradientCheckResult (ok flag, worst
// element, both Jacobians and a printable report):
//
//   // an analytic Jacobian J_f_x (e.g. a layer's backward pass) of f: R^n -> R^m in double
//   auto r = kgtest::checkJacobian(f, x, J);
//   // a generic f (templated on the scalar): its AD Jacobian vs central differences of f<double>
//   auto r = kgtest::checkAutodiffJacobian(f, x);
//   KGTEST_REQUIRE_GRADIENT(r);   // INFOs r.report(), then REQUIRE(r.ok)
//
// and, for a scalar loss of parameters held in a raw buffer (nn layers),
//
//   auto b = kgtest::checkBufferGradient(values, indices, loss, analytic);  // worst relative error
//
// Numeric Jacobians use kinegrad's five-point central difference (order 4).
// An element passes if |analytic - numeric| <= abs_tol + rel_tol * max(|analytic|, |numeric|).

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "kinegrad/ad/derivatives.hpp"
#include "kinegrad/ad/numeric_diff.hpp"

namespace kgtest {

struct GradientCheckOptions {
  double step = 0.0;     ///< finite-difference step; <= 0: kinegrad's default for `order`
  int order = 4;         ///< 2 (central) or 4 (five-point)
  double abs_tol = 1e-6;  ///< absolute tolerance per element
  double rel_tol = 1e-6;  ///< relative tolerance per element
};

struct GradientCheckResult {
  bool ok = false;
  double max_abs_error = 0.0;  ///< max |analytic - numeric|
  Eigen::Index worst_row = -1, worst_col = -1;
  Eigen::MatrixXd analytic, numeric;

  std::string report() const {
    std::ostringstream os;
    os.precision(12);
    os << (ok ? "gradient check passed" : "gradient check FAILED") << ": max |analytic - numeric| = "
       << max_abs_error;
    if (worst_row >= 0)
      os << " at (" << worst_row << ", " << worst_col << "): analytic " << analytic(worst_row, worst_col)
         << ", numeric " << numeric(worst_row, worst_col);
    os << "\nanalytic:\n" << analytic << "\nnumeric:\n" << numeric;
    return os.str();
  }
};

/// Compares two Jacobians element-wise (used by both checks).
inline GradientCheckResult compareJacobians(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric,
                                            const GradientCheckOptions& opts) {
  GradientCheckResult r;
  r.analytic = analytic;
  r.numeric = numeric;
  if (analytic.rows() != numeric.rows() || analytic.cols() != numeric.cols()) {
    r.ok = false;
    r.max_abs_error = std::numeric_limits<double>::infinity();
    return r;
  }
  r.ok = true;
  double worst_excess = -std::numeric_limits<double>::infinity();
  for (Eigen::Index c = 0; c < analytic.cols(); ++c) {
    for (Eigen::Index i = 0; i < analytic.rows(); ++i) {
      const double a = analytic(i, c), n = numeric(i, c);
      const double err = std::abs(a - n);
      const double allowed = opts.abs_tol + opts.rel_tol * std::max(std::abs(a), std::abs(n));
      const bool good = err <= allowed;  // false for NaN
      const double excess = std::isnan(err) ? std::numeric_limits<double>::infinity() : err - allowed;
      if (!good) r.ok = false;
      r.max_abs_error = std::max(r.max_abs_error, std::isnan(err) ? std::numeric_limits<double>::infinity() : err);
      if (excess > worst_excess) {
        worst_excess = excess;
        r.worst_row = i;
        r.worst_col = c;
      }
    }
  }
  return r;
}

/// Checks an analytic Jacobian J (m x n) of f: R^n -> R^m (f takes an Eigen
/// vector of double, returns a double or an Eigen vector of double).
template <typename F, typename DerivedX, typename DerivedJ>
GradientCheckResult checkJacobian(F&& f, const Eigen::MatrixBase<DerivedX>& x,
                                  const Eigen::MatrixBase<DerivedJ>& J,
                                  const GradientCheckOptions& opts = GradientCheckOptions()) {
  const Eigen::VectorXd xd = x.template cast<double>();
  const Eigen::MatrixXd numeric = kinegrad::centralDifferenceJacobian(f, xd, opts.step, opts.order);
  return compareJacobians(J.template cast<double>(), numeric, opts);
}

/// Checks kinegrad's AD Jacobian of a generic f (callable with an Eigen vector of
/// double and of Dual) against central differences of f in double.
template <int Lanes = 0, typename F, typename DerivedX>
GradientCheckResult checkAutodiffJacobian(F&& f, const Eigen::MatrixBase<DerivedX>& x,
                                          const GradientCheckOptions& opts = GradientCheckOptions()) {
  const Eigen::VectorXd xd = x.template cast<double>();
  const auto ad = kinegrad::jacobian<Lanes>(f, xd);
  const Eigen::MatrixXd numeric = kinegrad::centralDifferenceJacobian(f, xd, opts.step, opts.order);
  return compareJacobians(ad.jacobian, numeric, opts);
}

/// The worst element of checkBufferGradient.
struct BufferGradientCheckResult {
  double worst_error = 0.0;  ///< max over the indices of |numeric − analytic| / max(1, |numeric|)
  std::ptrdiff_t worst_index = -1;
  double worst_numeric = 0.0, worst_analytic = 0.0;

  std::string report() const {
    std::ostringstream os;
    os.precision(12);
    os << "worst relative error " << worst_error << " at " << worst_index << " (numeric " << worst_numeric
       << ", analytic " << worst_analytic << ")";
    return os.str();
  }
};

/// Central differences (step h) of a scalar loss() with respect to values[i], for each listed i,
/// against analytic[i]. loss() must recompute from the current values; each is restored.
template <typename Loss>
BufferGradientCheckResult checkBufferGradient(double* values, const std::vector<std::ptrdiff_t>& indices, Loss&& loss,
                                              const std::vector<double>& analytic, double h = 1e-6) {
  BufferGradientCheckResult r;
  for (const std::ptrdiff_t i : indices) {
    const double v = values[i];
    values[i] = v + h;
    const double lp = loss();
    values[i] = v - h;
    const double lm = loss();
    values[i] = v;
    const double numeric = (lp - lm) / (2 * h);
    const double a = analytic.at(static_cast<std::size_t>(i));
    const double err = std::abs(numeric - a) / std::max(1.0, std::abs(numeric));
    if (err > r.worst_error || std::isnan(err)) {
      r.worst_error = std::isnan(err) ? std::numeric_limits<double>::infinity() : err;
      r.worst_index = i;
      r.worst_numeric = numeric;
      r.worst_analytic = a;
    }
  }
  return r;
}

/// 0, 1, …, n − 1: every index of a buffer of n values.
inline std::vector<std::ptrdiff_t> allIndices(std::ptrdiff_t n) {
  std::vector<std::ptrdiff_t> all(static_cast<std::size_t>(n));
  for (std::ptrdiff_t i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  return all;
}

}  // namespace kgtest

/// INFOs the report, then REQUIREs the check passed.
#define KGTEST_REQUIRE_GRADIENT(result)  \
  do {                                   \
    const auto& kgtest_r_ = (result);    \
    INFO(kgtest_r_.report());            \
    REQUIRE(kgtest_r_.ok);               \
  } while (false)

/// INFOs the report, then CHECKs the check passed.
#define KGTEST_CHECK_GRADIENT(result)    \
  do {                                   \
    const auto& kgtest_r_ = (result);    \
    INFO(kgtest_r_.report());            \
    CHECK(kgtest_r_.ok);                 \
  } while (false)
