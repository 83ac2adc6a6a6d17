#pragma once
// Adam (Kingma & Ba 2015), optionally projected onto box bounds / a feasible set:
//   m ← β₁m + (1−β₁)g,  v ← β₂v + (1−β₂)g²,
//   x ← P(x − α m̂ / (√v̂ + ε)),  m̂ = m/(1−β₁ᵏ), v̂ = v/(1−β₂ᵏ).
// Same cost interface as gradientDescent. Adam does not decrease the cost
// monotonically: x is the last iterate, and `keep_best` returns the best one seen.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>

#include "kinegrad/optim/adam_rule.hpp"
#include "kinegrad/optim/first_order.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

struct AdamOptions : FirstOrderOptions, AdamRule {
  // From AdamRule: learning_rate (1e-3), beta1 (0.9), beta2 (0.999), epsilon (1e-8).
  // From FirstOrderOptions: max_iterations (1000), gradient_tolerance (1e-10), parameter_tolerance,
  // function_tolerance (0: off), cost_threshold (-inf), keep_best (false), bounds, callback.
};

namespace detail {

/// Adam's step of runFirstOrder (bias-corrected moments).
struct AdamStep {
  const AdamOptions& options;
  Eigen::VectorXd m, v;
  double b1t = 1, b2t = 1;

  bool propose(int, const Eigen::VectorXd& x, const Eigen::VectorXd& g, double, Eigen::VectorXd& x_new,
               SolverResult&, std::string&) {
    m = options.beta1 * m + (1 - options.beta1) * g;
    v = options.beta2 * v + (1 - options.beta2) * g.cwiseAbs2();
    b1t *= options.beta1;
    b2t *= options.beta2;
    const double step = options.learning_rate / (1 - b1t);
    const double v_scale = 1.0 / (1 - b2t);
    x_new = x - step * m.cwiseQuotient(((v * v_scale).cwiseSqrt().array() + options.epsilon).matrix());
    options.bounds.project(x_new);
    return true;
  }
  void accepted(const Eigen::VectorXd&, const Eigen::VectorXd&, const Eigen::VectorXd&, const Eigen::VectorXd&) {}
};

}  // namespace detail

template <class F>
SolverResult adam(F&& f, Eigen::VectorXd& x, const AdamOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "adam: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.learning_rate > 0, ValueError, "adam: learning_rate must be positive, got ",
                 options.learning_rate);
  KINEGRAD_CHECK(options.beta1 >= 0 && options.beta1 < 1 && options.beta2 >= 0 && options.beta2 < 1, ValueError,
                 "adam: beta1, beta2 must be in [0, 1), got ", options.beta1, ", ", options.beta2);
  detail::checkBounds(options.bounds.lower, options.bounds.upper, n, "adam");
  detail::AdamStep step{options, Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
  return detail::runFirstOrder(f, x, options, step);
}

}  // namespace optim
}  // namespace kinegrad
