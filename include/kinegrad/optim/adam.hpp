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

#include "kinegrad/optim/first_order.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

struct AdamOptions {
  int max_iterations = 1000;          ///< MaxIterations after this many steps
  double learning_rate = 1e-3;        ///< α
  double beta1 = 0.9;                 ///< first-moment decay
  double beta2 = 0.999;               ///< second-moment decay
  double epsilon = 1e-8;              ///< added to √v̂
  double gradient_tolerance = 1e-10;  ///< GradientTooSmall: max |P(x − g) − x| <= tol
  double cost_threshold = -std::numeric_limits<double>::infinity();  ///< CostBelowThreshold
  bool keep_best = false;             ///< return the lowest-cost iterate instead of the last
  FeasibleSet bounds;                 ///< box / projection, applied to x0 and after every step
  IterationCallback callback;         ///< called after every step; false stops
};

template <class F>
Summary adam(F&& f, Eigen::VectorXd& x, const AdamOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "adam: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.learning_rate > 0, ValueError, "adam: learning_rate must be positive, got ",
                 options.learning_rate);
  KINEGRAD_CHECK(options.beta1 >= 0 && options.beta1 < 1 && options.beta2 >= 0 && options.beta2 < 1, ValueError,
                 "adam: beta1, beta2 must be in [0, 1), got ", options.beta1, ", ", options.beta2);
  detail::checkBounds(options.bounds.lower, options.bounds.upper, n, "adam");
  Summary s;
  options.bounds.project(x);
  double cost = 0;
  Eigen::VectorXd g(n), m = Eigen::VectorXd::Zero(n), v = Eigen::VectorXd::Zero(n), x_new(n), g_new(n);
  if (!detail::evaluateFirstOrder(f, x, cost, g, s)) return s;
  s.initial_cost = cost;
  Eigen::VectorXd best_x = x;
  double best_cost = cost;
  Eigen::VectorXd best_g = g;
  double b1t = 1, b2t = 1;
  auto finish = [&](Status st, std::string msg) {
    if (options.keep_best && best_cost < cost) {
      x = best_x;
      cost = best_cost;
      g = best_g;
    }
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
    m = options.beta1 * m + (1 - options.beta1) * g;
    v = options.beta2 * v + (1 - options.beta2) * g.cwiseAbs2();
    b1t *= options.beta1;
    b2t *= options.beta2;
    const double step = options.learning_rate / (1 - b1t);
    const double v_scale = 1.0 / (1 - b2t);
    x_new = x - step * m.cwiseQuotient(((v * v_scale).cwiseSqrt().array() + options.epsilon).matrix());
    options.bounds.project(x_new);
    double c_eval = 0;
    if (!detail::evaluateFirstOrder(f, x_new, c_eval, g_new, s)) {
      s.final_cost = cost;
      s.iterations = it;
      s.message += " at iteration " + std::to_string(it + 1) + "; x is the last finite iterate";
      return s;
    }
    x.swap(x_new);
    g.swap(g_new);
    cost = c_eval;
    s.iterations = it + 1;
    if (cost < best_cost) {
      best_cost = cost;
      best_x = x;
      best_g = g;
    }
    if (options.callback && !options.callback(IterationInfo{it + 1, cost, &x}))
      return finish(Status::StoppedByCallback, "the callback asked to stop");
  }
}

}  // namespace optim
}  // namespace kinegrad
