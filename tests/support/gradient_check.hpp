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
// Numeric Jacobians use kinegrad's five-point central difference (order 4).
// An element passes if |analytic - numeric| <= absTol + relTol * max(|analytic|, |numeric|).

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "kinegrad/ad/derivatives.hpp"
#include "kinegrad/ad/numeric_diff.hpp"

namespace kgtest {

struct GradientCheckOptions {
  double step = 0.0;     ///< finite-difference step; <= 0: kinegrad's default for `order`
  int order = 4;         ///< 2 (central) or 4 (five-point)
  double absTol = 1e-6;  ///< absolute tolerance per element
  double relTol = 1e-6;  ///< relative tolerance per element
};

struct GradientCheckResult {
  bool ok = false;
  double maxAbsError = 0.0;  ///< max |analytic - numeric|
  Eigen::Index worstRow = -1, worstCol = -1;
  Eigen::MatrixXd analytic, numeric;

  std::string report() const {
    std::ostringstream os;
    os.precision(12);
    os << (ok ? "gradient check passed" : "gradient check FAILED") << ": max |analytic - numeric| = "
       << maxAbsError;
    if (worstRow >= 0)
      os << " at (" << worstRow << ", " << worstCol << "): analytic " << analytic(worstRow, worstCol)
         << ", numeric " << numeric(worstRow, worstCol);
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
    r.maxAbsError = std::numeric_limits<double>::infinity();
    return r;
  }
  r.ok = true;
  double worstExcess = -std::numeric_limits<double>::infinity();
  for (Eigen::Index c = 0; c < analytic.cols(); ++c) {
    for (Eigen::Index i = 0; i < analytic.rows(); ++i) {
      const double a = analytic(i, c), n = numeric(i, c);
      const double err = std::abs(a - n);
      const double allowed = opts.absTol + opts.relTol * std::max(std::abs(a), std::abs(n));
      const bool good = err <= allowed;  // false for NaN
      const double excess = std::isnan(err) ? std::numeric_limits<double>::infinity() : err - allowed;
      if (!good) r.ok = false;
      r.maxAbsError = std::max(r.maxAbsError, std::isnan(err) ? std::numeric_limits<double>::infinity() : err);
      if (excess > worstExcess) {
        worstExcess = excess;
        r.worstRow = i;
        r.worstCol = c;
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
