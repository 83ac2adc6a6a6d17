#pragma once
// Shared pieces of the first-order solvers (gradient descent, Adam): the
// feasibility projection and the stopping tests.

#include <Eigen/Core>
#include <cmath>
#include <functional>

#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

/// Constraints of the first-order solvers: a box (either side may be empty =
/// unbounded) and/or a general projection applied after the box, e.g. onto
/// "every joint configuration along a rollout lies within the joint limits".
struct FeasibleSet {
  Eigen::VectorXd lower, upper;
  std::function<void(Eigen::VectorXd&)> projection;

  bool empty() const { return lower.size() == 0 && upper.size() == 0 && !projection; }
  void project(Eigen::VectorXd& x) const {
    detail::projectToBox(x, lower, upper);
    if (projection) projection(x);
  }
  /// max |P(x − g) − x|: the gradient's size at the boundary (= max |g| inside).
  double projectedGradientMaxNorm(const Eigen::VectorXd& x, const Eigen::VectorXd& g) const {
    if (empty()) return g.lpNorm<Eigen::Infinity>();
    Eigen::VectorXd y = x - g;
    project(y);
    return (y - x).lpNorm<Eigen::Infinity>();
  }
};

namespace detail {

/// Evaluates the first-order cost f(x, &grad) and classifies non-finite output.
template <class F>
bool evaluateFirstOrder(F& f, const Eigen::VectorXd& x, double& cost, Eigen::VectorXd& grad, Summary& s) {
  cost = f(x, &grad);
  ++s.cost_evaluations;
  ++s.gradient_evaluations;
  if (!std::isfinite(cost)) {
    s.status = Status::NonFiniteCost;
    s.message = "the cost is not finite (" + std::to_string(cost) + ")";
    return false;
  }
  if (grad.size() != x.size()) {
    KINEGRAD_THROW(SizeError, "first-order solver: gradient: expected ", x.size(), " entries, got ", grad.size());
  }
  if (!grad.allFinite()) {
    s.status = Status::NonFiniteGradient;
    s.message = "the gradient is not finite";
    return false;
  }
  return true;
}

}  // namespace detail
}  // namespace optim
}  // namespace kinegrad
