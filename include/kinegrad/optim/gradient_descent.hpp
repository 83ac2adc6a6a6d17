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
#include <type_traits>
#include <algorithm>

#include "kinegrad/optim/first_order.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

struct GradientDescentOptions : FirstOrderOptions {
  double step_size = 1e-3;            ///< α for the fixed step; the first trial step of the line search
  bool line_search = false;           ///< backtracking Armijo line search instead of the fixed step
  double armijo_c = 1e-4;             ///< sufficient decrease: f(x⁺) <= f(x) − c ∇fᵀ(x − x⁺)
  double backtrack_factor = 0.5;      ///< α ← factor · α after a failed trial
  int max_backtracks = 50;            ///< LineSearchFailed after this many failed trials
  double step_growth = 2.0;           ///< next iteration's first trial = growth · last accepted α
  bool barzilai_borwein = false;      ///< line search: first trial α = sᵀs / sᵀy (s = dx, y = dg) when positive
  // From FirstOrderOptions: max_iterations (1000), gradient_tolerance (1e-10), parameter_tolerance,
  // function_tolerance (0: off), cost_threshold (-inf), keep_best (false), bounds, callback.
};

namespace detail {

/// The gradient-descent step of runFirstOrder: fixed, or backtracking Armijo along the projection arc.
template <class F>
struct GradientDescentStep {
  F& f;
  const GradientDescentOptions& options;
  double alpha;
  Eigen::VectorXd last_s, last_y;

  bool propose(int it, const Eigen::VectorXd& x, const Eigen::VectorXd& g, double cost, Eigen::VectorXd& x_new,
               SolverResult& s, std::string& failure) {
    if (!options.line_search) {
      x_new = x - options.step_size * g;
      options.bounds.project(x_new);
      return true;
    }
    alpha = std::min(alpha * options.step_growth, std::numeric_limits<double>::max());
    if (options.barzilai_borwein && it > 0) {
      const double sy = last_s.dot(last_y);
      if (sy > 0) alpha = last_s.squaredNorm() / sy;
    }
    for (int b = 0; b <= options.max_backtracks; ++b, alpha *= options.backtrack_factor) {
      x_new = x - alpha * g;
      options.bounds.project(x_new);
      // Armijo along the projection arc: decrease >= c · gᵀ(x − x⁺).
      const double decrease = g.dot(x - x_new);
      const double cost_new = f(x_new, nullptr);
      ++s.cost_evaluations;
      if (std::isfinite(cost_new) && cost_new <= cost - options.armijo_c * decrease) return true;
    }
    failure = "no decrease after " + std::to_string(options.max_backtracks) + " backtracking steps";
    return false;
  }
  void accepted(const Eigen::VectorXd& x, const Eigen::VectorXd& x_new, const Eigen::VectorXd& g,
                const Eigen::VectorXd& g_new) {
    if (!options.barzilai_borwein) return;
    last_s = x_new - x;
    last_y = g_new - g;
  }
};

}  // namespace detail

/// Minimises f from x (updated in place to the last finite iterate).
/// A non-finite cost or gradient at an iterate stops with NonFiniteCost/NonFiniteGradient;
/// inside the line search a non-finite trial cost counts as a failed Armijo test.
template <class F>
SolverResult gradientDescent(F&& f, Eigen::VectorXd& x, const GradientDescentOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "gradientDescent: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.step_size > 0, ValueError, "gradientDescent: step_size must be positive, got ",
                 options.step_size);
  KINEGRAD_CHECK(options.backtrack_factor > 0 && options.backtrack_factor < 1, ValueError,
                 "gradientDescent: backtrack_factor must be in (0, 1), got ", options.backtrack_factor);
  detail::checkBounds(options.bounds.lower, options.bounds.upper, n, "gradientDescent");
  detail::GradientDescentStep<std::remove_reference_t<F>> step{f, options, options.step_size, {}, {}};
  return detail::runFirstOrder(f, x, options, step);
}

}  // namespace optim
}  // namespace kinegrad
