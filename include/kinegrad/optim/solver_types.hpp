#pragma once
// What every kinegrad optimiser returns: a SolverResult with a Status saying why
// it stopped and the cost before and after. Non-convergence is a result, not an
// exception (modelled on Ceres tiny_solver's Summary/Status); exceptions are
// reserved for wrong input (sizes, bounds). Every solver closes through
// detail::closeResult, so status, message and final figures are filled in one place.

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace optim {

enum class Status {
  GradientTooSmall,     ///< converged: max |(projected) gradient| <= gradient_tolerance
  StepTooSmall,         ///< converged: |dx| <= parameter_tolerance · (|x| + parameter_tolerance)
  CostChangeTooSmall,   ///< converged: |d cost| <= function_tolerance · cost
  CostBelowThreshold,   ///< converged: cost <= cost_threshold
  MaxIterations,        ///< not converged: the iteration budget ran out
  NonFiniteCost,        ///< stopped: the cost (or a residual) was NaN/inf; x is the last finite iterate
  NonFiniteGradient,    ///< stopped: the gradient (or Jacobian) was NaN/inf; x is the last finite iterate
  LinearSolverFailed,   ///< stopped: the (damped) normal equations could not be solved
  LineSearchFailed,     ///< stopped: no step along -gradient decreased the cost
  StoppedByCallback,    ///< stopped: the user callback returned false
  ToleranceNotMet,      ///< not converged: the solver stopped (local minimum, unreachable goal) short of the task's tolerance
};

inline const char* toString(Status s) {
  switch (s) {
    case Status::GradientTooSmall: return "GradientTooSmall";
    case Status::StepTooSmall: return "StepTooSmall";
    case Status::CostChangeTooSmall: return "CostChangeTooSmall";
    case Status::CostBelowThreshold: return "CostBelowThreshold";
    case Status::MaxIterations: return "MaxIterations";
    case Status::NonFiniteCost: return "NonFiniteCost";
    case Status::NonFiniteGradient: return "NonFiniteGradient";
    case Status::LinearSolverFailed: return "LinearSolverFailed";
    case Status::LineSearchFailed: return "LineSearchFailed";
    case Status::StoppedByCallback: return "StoppedByCallback";
    case Status::ToleranceNotMet: return "ToleranceNotMet";
  }
  return "Unknown";
}

/// True for the statuses that mean "a stopping tolerance was met".
inline bool isConverged(Status s) {
  return s == Status::GradientTooSmall || s == Status::StepTooSmall || s == Status::CostChangeTooSmall ||
         s == Status::CostBelowThreshold;
}

struct SolverResult {
  Status status = Status::MaxIterations;
  int iterations = 0;  ///< accepted steps
  double initial_cost = std::numeric_limits<double>::quiet_NaN();
  double final_cost = std::numeric_limits<double>::quiet_NaN();
  double final_gradient_max_norm = std::numeric_limits<double>::quiet_NaN();
  int cost_evaluations = 0;
  int gradient_evaluations = 0;  ///< gradient or Jacobian evaluations
  std::string message;           ///< why it stopped, in words

  bool converged() const { return isConverged(status); }
};

/// Passed to an optional per-iteration callback after each accepted step
/// (iteration 0 is the initial point). Returning false stops the solver.
struct IterationInfo {
  int iteration = 0;
  double cost = 0;
  const Eigen::VectorXd* x = nullptr;
};
using IterationCallback = std::function<bool(const IterationInfo&)>;

namespace detail {

/// The one closing routine of every solver: status, message and the final figures.
inline void closeResult(SolverResult& s, Status status, std::string message, double final_cost,
                        double final_gradient_max_norm) {
  s.status = status;
  s.message = std::move(message);
  s.final_cost = final_cost;
  s.final_gradient_max_norm = final_gradient_max_norm;
}

/// After an evaluation failed at an accepted iterate: x was reset to the last finite
/// iterate (whose cost is `last_cost`); status and message were set by the evaluation.
inline void closeAtLastFiniteIterate(SolverResult& s, double last_cost, const std::string& where = "") {
  s.final_cost = last_cost;
  s.message += where + "; x is the last finite iterate";
}

inline bool allFinite(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.allFinite(); }

/// The stopping rules every solver's options share (max_iterations, the gradient, parameter and
/// function tolerances, cost_threshold): ValueError naming `fn` for a negative iteration count, a
/// negative or NaN tolerance (a NaN one silently disabled its test) or a NaN threshold.
template <class Options>
void checkStoppingRules(const Options& o, const char* fn) {
  KINEGRAD_CHECK(o.max_iterations >= 0, ValueError, fn, ": max_iterations must be >= 0, got ", o.max_iterations);
  KINEGRAD_CHECK(o.gradient_tolerance >= 0 && o.parameter_tolerance >= 0 && o.function_tolerance >= 0 &&
                     !std::isnan(o.cost_threshold),
                 ValueError, fn, ": the tolerances must be >= 0 (gradient ", o.gradient_tolerance, ", parameter ",
                 o.parameter_tolerance, ", function ", o.function_tolerance, ") and cost_threshold not NaN (",
                 o.cost_threshold, ")");
}

/// Checks optional box bounds against the parameter count (empty = unbounded).
inline void checkBounds(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, Eigen::Index n, const char* fn) {
  KINEGRAD_CHECK(lower.size() == 0 || lower.size() == n, SizeError, fn, ": lower bounds: expected 0 or ", n,
                 " entries, got ", lower.size());
  KINEGRAD_CHECK(upper.size() == 0 || upper.size() == n, SizeError, fn, ": upper bounds: expected 0 or ", n,
                 " entries, got ", upper.size());
  for (Eigen::Index i = 0; i < lower.size(); ++i)
    KINEGRAD_CHECK(!std::isnan(lower[i]), ValueError, fn, ": lower bound ", i, " is NaN");
  for (Eigen::Index i = 0; i < upper.size(); ++i)
    KINEGRAD_CHECK(!std::isnan(upper[i]), ValueError, fn, ": upper bound ", i, " is NaN");
  if (lower.size() && upper.size())
    for (Eigen::Index i = 0; i < n; ++i)
      KINEGRAD_CHECK(lower[i] <= upper[i], ValueError, fn, ": bound ", i, ": lower ", lower[i], " > upper ",
                     upper[i]);
}

/// Clamps x into [lower, upper] (either may be empty = unbounded).
inline void projectToBox(Eigen::VectorXd& x, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  if (lower.size()) x = x.cwiseMax(lower);
  if (upper.size()) x = x.cwiseMin(upper);
}

}  // namespace detail
}  // namespace optim
}  // namespace kinegrad
