#pragma once
// The first-order solvers (gradient descent, Adam) share one loop: the
// feasibility projection, the evaluation, the stopping tests, keep-best and the
// closing routine live here once; each method supplies only its step
// (gradient_descent.hpp, adam.hpp). minimizeFirstOrder (first_order_method.hpp)
// is the one entry point that picks the method.

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <utility>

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

/// What every first-order method shares: the stopping rules, the constraints, the callback.
struct FirstOrderOptions {
  int max_iterations = 1000;          ///< MaxIterations after this many steps
  double gradient_tolerance = 1e-10;  ///< GradientTooSmall: max |P(x − g) − x| <= tol
  double parameter_tolerance = 0;     ///< StepTooSmall: |dx| <= tol (|x| + tol); 0 disables
  double function_tolerance = 0;      ///< CostChangeTooSmall: |d cost| <= tol · |cost|; 0 disables
  double cost_threshold = -std::numeric_limits<double>::infinity();  ///< CostBelowThreshold: cost <= threshold
  bool keep_best = false;             ///< return the lowest-cost iterate instead of the last
  FeasibleSet bounds;                 ///< box / projection, applied to x0 and after every step
  IterationCallback callback;         ///< called after every accepted step; false stops
};

namespace detail {

/// Evaluates the first-order cost f(x, &grad) and classifies non-finite output.
template <class F>
bool evaluateFirstOrder(F& f, const Eigen::VectorXd& x, double& cost, Eigen::VectorXd& grad, SolverResult& s) {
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

/// The first-order loop. `step` is the method:
///   bool step.propose(int it, const VectorXd& x, const VectorXd& g, double cost, VectorXd& x_new,
///                     SolverResult& s, std::string& failure)   (false: LineSearchFailed with `failure`)
///   void step.accepted(const VectorXd& x, const VectorXd& x_new, const VectorXd& g, const VectorXd& g_new)
/// x is projected, evaluated, stepped and tested here; on return it is the last finite
/// (or, with keep_best, the best) iterate.
template <class F, class Step>
SolverResult runFirstOrder(F& f, Eigen::VectorXd& x, const FirstOrderOptions& options, Step& step) {
  checkStoppingRules(options, "first-order solver");
  const Eigen::Index n = x.size();
  SolverResult s;
  options.bounds.project(x);
  double cost = 0;
  Eigen::VectorXd g(n), x_new(n), g_new(n);
  if (!evaluateFirstOrder(f, x, cost, g, s)) return s;
  s.initial_cost = s.final_cost = cost;
  Eigen::VectorXd best_x, best_g;
  double best_cost = cost;
  if (options.keep_best) {
    best_x = x;
    best_g = g;
  }
  auto finish = [&](Status st, std::string msg) {
    if (options.keep_best && best_cost < cost) {
      x = best_x;
      cost = best_cost;
      g = best_g;
    }
    closeResult(s, st, std::move(msg), cost, options.bounds.projectedGradientMaxNorm(x, g));
    return s;
  };
  if (options.callback && !options.callback(IterationInfo{0, cost, &x}))
    return finish(Status::StoppedByCallback, "the callback asked to stop");
  std::string failure;
  for (int it = 0;; ++it) {
    const double gnorm = options.bounds.projectedGradientMaxNorm(x, g);
    if (gnorm <= options.gradient_tolerance)
      return finish(Status::GradientTooSmall, "max |projected gradient| = " + std::to_string(gnorm) + " <= tolerance");
    if (cost <= options.cost_threshold) return finish(Status::CostBelowThreshold, "cost below threshold");
    if (it >= options.max_iterations)
      return finish(Status::MaxIterations, "reached max_iterations = " + std::to_string(options.max_iterations));
    if (!step.propose(it, x, g, cost, x_new, s, failure)) return finish(Status::LineSearchFailed, failure);
    double c_eval = 0;
    if (!evaluateFirstOrder(f, x_new, c_eval, g_new, s)) {
      s.iterations = it;
      closeAtLastFiniteIterate(s, cost, " at iteration " + std::to_string(it + 1));
      return s;
    }
    const double dx = options.parameter_tolerance > 0 ? (x_new - x).norm() : 0, xn = x.norm();
    step.accepted(x, x_new, g, g_new);
    const double dcost = std::abs(cost - c_eval);
    x.swap(x_new);
    g.swap(g_new);
    const double old_cost = cost;
    cost = c_eval;
    s.iterations = it + 1;
    if (options.keep_best && cost < best_cost) {
      best_cost = cost;
      best_x = x;
      best_g = g;
    }
    if (options.callback && !options.callback(IterationInfo{it + 1, cost, &x}))
      return finish(Status::StoppedByCallback, "the callback asked to stop");
    if (options.parameter_tolerance > 0 && dx <= options.parameter_tolerance * (xn + options.parameter_tolerance))
      return finish(Status::StepTooSmall, "|dx| = " + std::to_string(dx) + " below parameter_tolerance");
    if (options.function_tolerance > 0 && dcost <= options.function_tolerance * std::abs(old_cost))
      return finish(Status::CostChangeTooSmall, "|d cost| = " + std::to_string(dcost) + " below function_tolerance");
  }
}

}  // namespace detail
}  // namespace optim
}  // namespace kinegrad
