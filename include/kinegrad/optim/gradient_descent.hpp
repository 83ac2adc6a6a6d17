#pragma once
// Gradient descent with a fixed step or a backtracking (Armijo) line search,
// optionally projected onto box bounds / a feasible set.
//
//   x_{k+1} = P(x_k − α_k ∇f(x_k))
//
// The cost is a callable `double f(const Eigen::VectorXd& x, Eigen::VectorXd* grad)`
// that writes the gradient when `grad` is not null (the line search asks for
// the cost alone).

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>

#include "kinegrad/optim/first_order.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

struct GradientDescentOptions {
  int max_iterations = 1000;          ///< stop with MaxIterations after this many steps
  double step_size = 1e-3;            ///< α for the fixed step; the first trial step of the line search
  bool line_search = false;           ///< backtracking Armijo line search instead of the fixed step
  double armijo_c = 1e-4;             ///< sufficient decrease: f(x⁺) <= f(x) − c ∇fᵀ(x − x⁺)
  double backtrack_factor = 0.5;      ///< α ← factor · α after a failed trial
  int max_backtracks = 50;            ///< LineSearchFailed after this many failed trials
  double step_growth = 2.0;           ///< next iteration's first trial = growth · last accepted α
  bool barzilai_borwein = false;      ///< line search: first trial α = sᵀs / sᵀy (s = dx, y = dg) when positive
  double gradient_tolerance = 1e-10;  ///< GradientTooSmall: max |P(x − g) − x| <= tol
  double parameter_tolerance = 0;     ///< StepTooSmall: |dx| <= tol (|x| + tol); 0 disables
  double function_tolerance = 0;      ///< CostChangeTooSmall: |d cost| <= tol · |cost|; 0 disables
  double cost_threshold = -std::numeric_limits<double>::infinity();  ///< CostBelowThreshold
  FeasibleSet bounds;                 ///< box / projection, applied to x0 and after every step
  IterationCallback callback;         ///< called after every accepted step; false stops
};

/// Minimises f from x (updated in place to the last finite iterate).
/// A non-finite cost or gradient at an iterate stops with NonFiniteCost/NonFiniteGradient;
/// inside the line search a non-finite trial cost counts as a failed Armijo test.
template <class F>
Summary gradientDescent(F&& f, Eigen::VectorXd& x, const GradientDescentOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "gradientDescent: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.step_size > 0, ValueError, "gradientDescent: step_size must be positive, got ",
                 options.step_size);
  KINEGRAD_CHECK(options.backtrack_factor > 0 && options.backtrack_factor < 1, ValueError,
                 "gradientDescent: backtrack_factor must be in (0, 1), got ", options.backtrack_factor);
  detail::checkBounds(options.bounds.lower, options.bounds.upper, n, "gradientDescent");
  Summary s;
  options.bounds.project(x);
  double cost = 0;
  Eigen::VectorXd g(n), x_new(n), g_new(n), last_s, last_y;
  if (!detail::evaluateFirstOrder(f, x, cost, g, s)) return s;
  s.initial_cost = s.final_cost = cost;
  double alpha = options.step_size;
  auto finish = [&](Status st, std::string msg) {
    s.status = st;
    s.message = std::move(msg);
    s.final_cost = cost;
    s.final_gradient_max_norm = options.bounds.projectedGradientMaxNorm(x, g);
    return s;
  };
  if (options.callback && !options.callback(IterationInfo{0, cost, &x}))
    return finish(Status::StoppedByCallback, "the callback asked to stop");
  for (int it = 0;; ++it) {
    const double gnorm = options.bounds.projectedGradientMaxNorm(x, g);
    if (gnorm <= options.gradient_tolerance)
      return finish(Status::GradientTooSmall, "max |projected gradient| = " + std::to_string(gnorm) + " <= tolerance");
    if (cost <= options.cost_threshold) return finish(Status::CostBelowThreshold, "cost below threshold");
    if (it >= options.max_iterations)
      return finish(Status::MaxIterations, "reached max_iterations = " + std::to_string(options.max_iterations));
    double cost_new = 0;
    if (!options.line_search) {
      x_new = x - options.step_size * g;
      options.bounds.project(x_new);
    } else {
      alpha = std::min(alpha * options.step_growth, std::numeric_limits<double>::max());
      if (options.barzilai_borwein && it > 0) {
        const double sy = last_s.dot(last_y);
        if (sy > 0) alpha = last_s.squaredNorm() / sy;
      }
      bool accepted = false;
      for (int b = 0; b <= options.max_backtracks; ++b, alpha *= options.backtrack_factor) {
        x_new = x - alpha * g;
        options.bounds.project(x_new);
        // Armijo along the projection arc: decrease >= c · gᵀ(x − x⁺).
        const double decrease = g.dot(x - x_new);
        cost_new = f(x_new, nullptr);
        ++s.cost_evaluations;
        if (std::isfinite(cost_new) && cost_new <= cost - options.armijo_c * decrease) {
          accepted = true;
          break;
        }
      }
      if (!accepted)
        return finish(Status::LineSearchFailed, "no decrease after " + std::to_string(options.max_backtracks) +
                                                    " backtracking steps");
    }
    double c_eval = 0;
    if (!detail::evaluateFirstOrder(f, x_new, c_eval, g_new, s)) {
      s.final_cost = cost;
      s.iterations = it;
      s.message += " at iteration " + std::to_string(it + 1) + "; x is the last finite iterate";
      return s;
    }
    const double dx = (x_new - x).norm(), xn = x.norm();
    if (options.barzilai_borwein) {
      last_s = x_new - x;
      last_y = g_new - g;
    }
    const double dcost = std::abs(cost - c_eval);
    x.swap(x_new);
    g.swap(g_new);
    const double old_cost = cost;
    cost = c_eval;
    s.iterations = it + 1;
    if (options.callback && !options.callback(IterationInfo{it + 1, cost, &x}))
      return finish(Status::StoppedByCallback, "the callback asked to stop");
    if (options.parameter_tolerance > 0 && dx <= options.parameter_tolerance * (xn + options.parameter_tolerance))
      return finish(Status::StepTooSmall, "|dx| = " + std::to_string(dx) + " below parameter_tolerance");
    if (options.function_tolerance > 0 && dcost <= options.function_tolerance * std::abs(old_cost))
      return finish(Status::CostChangeTooSmall, "|d cost| = " + std::to_string(dcost) + " below function_tolerance");
  }
}

}  // namespace optim
}  // namespace kinegrad
