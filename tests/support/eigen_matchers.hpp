#pragma once
// Catch2 matcher for Eigen matrices: same shape and, element by element,
//   |actual - expected| <= abs_tol + rel_tol * max(|actual|, |expected|).
// NaN never matches (a NaN where a number is expected is a bug); equal
// infinities do.
//
//   REQUIRE_THAT(J, kgtest::isApprox(J_expected, 1e-9));          // abs and rel 1e-9
//   REQUIRE_THAT(J, kgtest::isApprox(J_expected, 1e-6, 1e-5));    // abs 1e-6, rel 1e-5
//
// Works for any real Eigen expression (float or double); dual matrices can be
// compared after mapping to their values.

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include <Eigen/Core>
#include <catch2/catch.hpp>

namespace kgtest {

class EigenApproxMatcher : public Catch::Matchers::Impl::MatcherUntypedBase {
 public:
  EigenApproxMatcher(Eigen::MatrixXd expected, double abs_tol, double rel_tol)
      : expected_(std::move(expected)), abs_tol_(abs_tol), rel_tol_(rel_tol) {}

  template <typename Derived>
  bool match(const Eigen::MatrixBase<Derived>& actualIn) const {
    const Eigen::MatrixXd actual = actualIn.template cast<double>();
    worst_.clear();
    if (actual.rows() != expected_.rows() || actual.cols() != expected_.cols()) {
      std::ostringstream os;
      os << "shape " << actual.rows() << "x" << actual.cols() << " differs from expected "
         << expected_.rows() << "x" << expected_.cols();
      worst_ = os.str();
      return false;
    }
    double worst_excess = -1.0;
    bool ok = true;
    for (Eigen::Index c = 0; c < actual.cols(); ++c) {
      for (Eigen::Index r = 0; r < actual.rows(); ++r) {
        const double a = actual(r, c), e = expected_(r, c);
        bool good;
        double excess;
        if (std::isnan(a) || std::isnan(e)) {
          good = false;
          excess = std::numeric_limits<double>::infinity();
        } else if (std::isinf(a) || std::isinf(e)) {
          good = a == e;
          excess = good ? 0.0 : std::numeric_limits<double>::infinity();
        } else {
          const double err = std::abs(a - e);
          const double allowed = abs_tol_ + rel_tol_ * std::max(std::abs(a), std::abs(e));
          good = err <= allowed;
          excess = err - allowed;
        }
        if (!good) ok = false;
        if (!good && excess > worst_excess) {
          worst_excess = excess;
          std::ostringstream os;
          os.precision(17);
          os << "worst element (" << r << ", " << c << "): actual " << a << ", expected " << e
             << ", difference " << std::abs(a - e);
          worst_ = os.str();
        }
      }
    }
    return ok;
  }

  std::string describe() const override {
    std::ostringstream os;
    os.precision(10);
    os << "\nis approx. (abs " << abs_tol_ << ", rel " << rel_tol_ << ")\n" << expected_;
    if (!worst_.empty()) os << "\n" << worst_;
    return os.str();
  }

 private:
  Eigen::MatrixXd expected_;
  double abs_tol_, rel_tol_;
  mutable std::string worst_;
};

template <typename Derived>
EigenApproxMatcher isApprox(const Eigen::MatrixBase<Derived>& expected, double abs_tol,
                            double rel_tol) {
  return EigenApproxMatcher(expected.template cast<double>(), abs_tol, rel_tol);
}

template <typename Derived>
EigenApproxMatcher isApprox(const Eigen::MatrixBase<Derived>& expected, double tol) {
  return isApprox(expected, tol, tol);
}

}  // namespace kgtest
