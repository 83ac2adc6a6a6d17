#pragma once
// The one Gauss-Newton / Levenberg-Marquardt loop (modelled on Ceres tiny_solver,
// whose linear solve is a template parameter). The loop owns the λ rule, the
// stopping tests, the statuses and their messages; a `System` owns the problem's
// evaluation and its linear algebra:
//
//   Evaluation linearize(const VectorXd& x, double& cost, SolverResult& s);
//       cost, gradient g = Jᵀr and the normal equations A = JᵀJ at x (counts its evaluations)
//   double gradientMaxNorm() const;                       max |g| of the current linearisation
//   const char* solve(double lambda, bool lm, VectorXd& dx);
//       (A + λ D) dx = −g, D = diag(A) clamped to [1e-6, 1e32] (λ D only when lm);
//       nullptr, or why the solve failed (LinearSolverFailed)
//   bool trial(const VectorXd& x_new, double& cost, SolverResult& s);   cost at a trial point
//   double predictedDecrease(const VectorXd& dx) const;  −(gᵀdx + ½ dxᵀ A dx)
//   Evaluation accept(const VectorXd& x, double& cost, SolverResult& s);
//       linearise at the accepted trial point (may reuse the trial's evaluation)
//
// Two systems exist: DenseNormalEquations (least_squares.hpp, one n×n LDLT) and
// schema's block-diagonal regression system (K 3×3 LDLTs via solveBlockDiagonal).
//
// λ follows Nielsen's rule (ρ = actual/predicted decrease: accept when the cost
// decreases, λ ← λ·max(1/3, 1 − (2ρ − 1)³); reject: λ ← λ·ν, ν ← 2ν).
// Gauss-Newton: λ = 0, and the step is halved (up to 20 times) until the cost decreases.
//
// Box bounds (options.lower / options.upper, either may be empty = unbounded):
// projected LM / Gauss-Newton with an active set. x0 and every trial point are clamped
// into the box. A coordinate is *held* when it is at a bound and −g points out of the box;
// the step is solved for the other coordinates only (their block of the normal equations,
// the held ones' step 0: a Newton step on the face the iterate is on, as Bertsekas'
// projected Newton method does) and then clamped; GradientTooSmall tests the gradient of
// the coordinates that are not held (the projected gradient: 0 at a constrained minimum).
// Both systems have it (solveDenseHeld, solveBlockDiagonalHeld). A system that only has
// solve() gets the earlier rule, the full step clamped, which stopped "StepTooSmall" away
// from the constrained minimum whenever the clamped Newton point was the current one.
// A System for bounded problems adds
//   const VectorXd& gradient() const;                                   g of the linearisation
//   const char* solveHeld(double lambda, bool lm, const std::vector<char>& held, VectorXd& dx);
//       the solve above over the coordinates i with held[i] == 0; dx[i] = 0 for the held ones

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "kinegrad/optim/robust_loss.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

enum class LeastSquaresMethod { LevenbergMarquardt, GaussNewton };

struct LeastSquaresOptions {
  LeastSquaresMethod method = LeastSquaresMethod::LevenbergMarquardt;
  int max_iterations = 50;             ///< MaxIterations after this many (accepted or rejected) steps
  double gradient_tolerance = 1e-12;   ///< GradientTooSmall: max |Jᵀr| <= tol
  double parameter_tolerance = 1e-12;  ///< StepTooSmall: |dx| <= tol (|x| + tol)
  double function_tolerance = 1e-14;   ///< CostChangeTooSmall: |d cost| <= tol · cost, on an accepted step
  double cost_threshold = 0;           ///< CostBelowThreshold: cost <= threshold (0: exact fit only)
  double initial_lambda = 1e-4;        ///< LM damping at the start
  RobustLoss loss;                     ///< applied per residual block
  int residual_block_size = 1;         ///< residuals per robust-loss block (e.g. 3 for a (u, v, d) keypoint)
  IterationCallback callback;          ///< after every accepted step; false stops
  Eigen::VectorXd lower, upper;        ///< optional box bounds on x (empty = unbounded; see the file comment)
};

namespace detail {

/// What a System's linearisation found.
enum class Evaluation { Ok, Failed, NonFiniteResidual, NonFiniteJacobian };

/// True for Ok; otherwise sets the status and message that say what failed.
inline bool evaluationOk(Evaluation e, SolverResult& s) {
  switch (e) {
    case Evaluation::Ok: return true;
    case Evaluation::Failed:
      s.status = Status::NonFiniteCost;
      s.message = "the residual function could not evaluate";
      return false;
    case Evaluation::NonFiniteResidual:
      s.status = Status::NonFiniteCost;
      s.message = "a residual is not finite";
      return false;
    case Evaluation::NonFiniteJacobian:
      s.status = Status::NonFiniteGradient;
      s.message = "the Jacobian is not finite";
      return false;
  }
  return false;
}

inline const char* singularGaussNewtonMessage() {
  return "the Gauss-Newton normal equations are singular (rank-deficient Jacobian)";
}

/// True when LDLT's pivots say the (undamped) normal equations are numerically singular.
inline bool pivotsSingular(double dmin, double dmax) { return !(dmin > 1e-12 * std::max(dmax, 1e-300)); }

/// Dense damped solve of (A + λD) dx = −g by one LDLT; nullptr or the failure.
inline const char* solveDense(const Eigen::MatrixXd& A, const Eigen::VectorXd& g, double lambda, bool lm,
                              Eigen::LDLT<Eigen::MatrixXd>& ldlt, Eigen::VectorXd& dx) {
  Eigen::MatrixXd M = A;
  if (lm) M.diagonal() += lambda * A.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
  ldlt.compute(M);
  if (ldlt.info() != Eigen::Success) return "LDLT of the normal equations failed";
  if (!lm) {
    const Eigen::VectorXd d = ldlt.vectorD().cwiseAbs();
    if (pivotsSingular(d.minCoeff(), d.maxCoeff())) return singularGaussNewtonMessage();
  }
  dx = ldlt.solve(-g);
  return nullptr;
}

/// Block-diagonal damped solve: K independent B×B blocks A_k dx_k = −g_k (x = [x_0; …; x_{K−1}]).
template <int B>
const char* solveBlockDiagonal(const std::vector<Eigen::Matrix<double, B, B>>& A,
                               const std::vector<Eigen::Matrix<double, B, 1>>& g, double lambda, bool lm,
                               std::vector<Eigen::LDLT<Eigen::Matrix<double, B, B>>>& ldlt, Eigen::VectorXd& dx) {
  using Block = Eigen::Matrix<double, B, B>;
  using Vec = Eigen::Matrix<double, B, 1>;
  ldlt.resize(A.size());
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
  for (size_t k = 0; k < A.size(); ++k) {
    Block M = A[k];
    if (lm) M.diagonal() += lambda * A[k].diagonal().cwiseMax(1e-6).cwiseMin(1e32);
    ldlt[k].compute(M);
    if (ldlt[k].info() != Eigen::Success) return "LDLT of the normal equations failed";
    const Vec d = ldlt[k].vectorD().cwiseAbs();
    dmin = std::min(dmin, d.minCoeff());
    dmax = std::max(dmax, d.maxCoeff());
    dx.template segment<B>(B * static_cast<Eigen::Index>(k)) = ldlt[k].solve(-g[k]);
  }
  if (!lm && pivotsSingular(dmin, dmax)) return singularGaussNewtonMessage();
  return nullptr;
}

/// Whether a System has gradient() and solveHeld() (the active-set solve of a bounded problem).
template <class S, class = void>
struct HasHeldSolve : std::false_type {};
template <class S>
struct HasHeldSolve<S, std::void_t<decltype(std::declval<const S&>().gradient()),
                                   decltype(std::declval<S&>().solveHeld(0.0, true, std::declval<const std::vector<char>&>(),
                                                                         std::declval<Eigen::VectorXd&>()))>>
    : std::true_type {};

/// Dense solve of (A + λD) dx = −g over the coordinates not held (held[i] != 0: dx[i] = 0).
inline const char* solveDenseHeld(const Eigen::MatrixXd& A, const Eigen::VectorXd& g, double lambda, bool lm,
                                  const std::vector<char>& held, Eigen::LDLT<Eigen::MatrixXd>& ldlt,
                                  Eigen::VectorXd& dx) {
  std::vector<Eigen::Index> free;
  for (Eigen::Index i = 0; i < g.size(); ++i)
    if (!held[static_cast<size_t>(i)]) free.push_back(i);
  dx.setZero(g.size());
  if (free.empty()) return nullptr;
  if (free.size() == static_cast<size_t>(g.size())) return solveDense(A, g, lambda, lm, ldlt, dx);
  const Eigen::MatrixXd Af = A(free, free);
  const Eigen::VectorXd gf = g(free);
  Eigen::LDLT<Eigen::MatrixXd> part;
  Eigen::VectorXd dxf;
  if (const char* failure = solveDense(Af, gf, lambda, lm, part, dxf)) return failure;
  dx(free) = dxf;
  return nullptr;
}

/// solveBlockDiagonal over the coordinates i with held[i] == 0 (dx[i] = 0 for the others):
/// each block's free coordinates are one smaller system, as in solveDenseHeld.
template <int B>
const char* solveBlockDiagonalHeld(const std::vector<Eigen::Matrix<double, B, B>>& A,
                                   const std::vector<Eigen::Matrix<double, B, 1>>& g, double lambda, bool lm,
                                   const std::vector<char>& held,
                                   std::vector<Eigen::LDLT<Eigen::Matrix<double, B, B>>>& ldlt, Eigen::VectorXd& dx) {
  if (std::none_of(held.begin(), held.end(), [](char h) { return h != 0; }))
    return solveBlockDiagonal<B>(A, g, lambda, lm, ldlt, dx);
  dx.setZero(B * static_cast<Eigen::Index>(A.size()));
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
  std::vector<Eigen::Index> free;
  for (size_t k = 0; k < A.size(); ++k) {
    free.clear();
    for (int i = 0; i < B; ++i)
      if (!held[k * B + static_cast<size_t>(i)]) free.push_back(i);
    if (free.empty()) continue;
    Eigen::MatrixXd M = A[k](free, free);
    if (lm) M.diagonal() += lambda * M.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
    const Eigen::LDLT<Eigen::MatrixXd> part(M);
    if (part.info() != Eigen::Success) return "LDLT of the normal equations failed";
    const Eigen::VectorXd d = part.vectorD().cwiseAbs();
    dmin = std::min(dmin, d.minCoeff());
    dmax = std::max(dmax, d.maxCoeff());
    const Eigen::VectorXd step = part.solve(-Eigen::VectorXd(g[k](free)));
    for (size_t j = 0; j < free.size(); ++j)
      dx[B * static_cast<Eigen::Index>(k) + free[j]] = step[static_cast<Eigen::Index>(j)];
  }
  if (!lm && dmax > 0 && pivotsSingular(dmin, dmax)) return singularGaussNewtonMessage();
  return nullptr;
}

/// Marks the coordinates at a bound whose descent direction −g points out of the box, and
/// returns max |g_i| over the others (the projected gradient's size).
inline double heldAtBounds(const Eigen::VectorXd& x, const Eigen::VectorXd& g, const Eigen::VectorXd& lower,
                           const Eigen::VectorXd& upper, std::vector<char>& held) {
  held.assign(static_cast<size_t>(x.size()), 0);
  double m = 0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const bool at_lower = lower.size() > 0 && x[i] <= lower[i] && g[i] > 0;
    const bool at_upper = upper.size() > 0 && x[i] >= upper[i] && g[i] < 0;
    held[static_cast<size_t>(i)] = at_lower || at_upper;
    if (!held[static_cast<size_t>(i)]) m = std::max(m, std::abs(g[i]));
  }
  return m;
}

/// Checks the options every trust-region solve uses.
inline void validateTrustRegionOptions(const LeastSquaresOptions& options) {
  KINEGRAD_CHECK(options.initial_lambda >= 0, ValueError, "solveLeastSquares: initial_lambda must be >= 0, got ",
                 options.initial_lambda);
  checkStoppingRules(options, "solveLeastSquares");
  options.loss.validate();
}

}  // namespace detail

/// Runs the trust-region loop on `system` from x (updated in place to the last
/// finite iterate), filling s. Returns true when the system holds the
/// linearisation at the returned x (false after an evaluation failure).
template <class System>
bool minimizeTrustRegion(System& system, Eigen::VectorXd& x, const LeastSquaresOptions& options, SolverResult& s) {
  detail::validateTrustRegionOptions(options);
  const bool lm = options.method == LeastSquaresMethod::LevenbergMarquardt;
  const bool bounded = options.lower.size() > 0 || options.upper.size() > 0;
  if (bounded) {
    detail::checkBounds(options.lower, options.upper, x.size(), "minimizeTrustRegion");
    detail::projectToBox(x, options.lower, options.upper);
  }
  Eigen::VectorXd dx(x.size()), x_new(x.size()), x_old(x.size());
  double cost = 0;
  if (!detail::evaluationOk(system.linearize(x, cost, s), s)) return false;
  s.initial_cost = cost;
  constexpr bool kActiveSet = detail::HasHeldSolve<System>::value;
  std::vector<char> held;
  // The gradient's size as the stopping test sees it: over the coordinates not held at a bound.
  auto gradientNorm = [&]() {
    if constexpr (kActiveSet) {
      if (bounded) return detail::heldAtBounds(x, system.gradient(), options.lower, options.upper, held);
    }
    return system.gradientMaxNorm();
  };
  auto finish = [&](Status st, std::string msg) {
    detail::closeResult(s, st, std::move(msg), cost, gradientNorm());
    return true;
  };
  if (options.callback && !options.callback(IterationInfo{0, cost, &x}))
    return finish(Status::StoppedByCallback, "the callback asked to stop");
  double lambda = options.initial_lambda, nu = 2;
  for (int it = 0;; ++it) {
    const double gnorm = gradientNorm();  // also marks `held`
    if (gnorm <= options.gradient_tolerance)
      return finish(Status::GradientTooSmall, bounded ? "max |J^T r| over the coordinates not held at a bound <= "
                                                        "gradient_tolerance"
                                                      : "max |J^T r| <= gradient_tolerance");
    if (cost <= options.cost_threshold) return finish(Status::CostBelowThreshold, "cost <= cost_threshold");
    if (it >= options.max_iterations)
      return finish(Status::MaxIterations, "reached max_iterations = " + std::to_string(options.max_iterations));
    const char* failure = nullptr;
    if constexpr (kActiveSet) {
      failure = bounded ? system.solveHeld(lambda, lm, held, dx) : system.solve(lambda, lm, dx);
    } else {
      failure = system.solve(lambda, lm, dx);
    }
    if (failure) return finish(Status::LinearSolverFailed, failure);
    if (!dx.allFinite()) return finish(Status::LinearSolverFailed, "the normal equations gave a non-finite step");
    double step_norm = dx.norm();
    if (bounded) {
      x_new = x + dx;
      detail::projectToBox(x_new, options.lower, options.upper);
      step_norm = (x_new - x).norm();
    }
    if (step_norm <= options.parameter_tolerance * (x.norm() + options.parameter_tolerance))
      return finish(Status::StepTooSmall, bounded ? "|dx| (clamped to the bounds) <= parameter_tolerance"
                                                  : "|dx| <= parameter_tolerance");
    // Trial step: LM tries dx once; Gauss-Newton halves it until the cost decreases.
    double step = 1, new_cost = 0;
    bool accepted = false;
    for (int halving = 0; halving < (lm ? 1 : 20) && !accepted; ++halving, step *= 0.5) {
      x_new = x + step * dx;
      if (bounded) detail::projectToBox(x_new, options.lower, options.upper);
      if (!system.trial(x_new, new_cost, s)) {
        s.iterations = it;
        return finish(Status::NonFiniteCost, "a residual is not finite at a trial step; x is the last finite iterate");
      }
      accepted = new_cost < cost;
    }
    if (!accepted) {
      if (!lm) {
        // At the minimum, to rounding, no step can lower the cost: that is convergence, not a
        // failed search. The full Gauss-Newton step's predicted decrease, ½ gᵀ A⁻¹ g >= 0, tells
        // the two apart: it is ~0 only where the gradient is. It is taken before any projection
        // onto the bounds: a clipped step can predict nothing, or an increase, far from any
        // minimum (a redundant arm's placing plan stopped at 4 px "at the minimum" that way).
        const double predicted = system.predictedDecrease(dx);
        if (predicted >= 0 && predicted <= 1e-10 * cost)
          return finish(Status::CostChangeTooSmall,
                        "no Gauss-Newton step fraction decreased the cost, and the full step predicts a decrease of "
                        "at most 1e-10 * cost: at the minimum to rounding");
        return finish(Status::LineSearchFailed, "no Gauss-Newton step fraction decreased the cost");
      }
      lambda *= nu;
      nu *= 2;
      if (!std::isfinite(lambda) || lambda > 1e32)
        return finish(Status::StepTooSmall, "LM damping grew without bound: no decrease possible");
      continue;
    }
    if (lm) {
      const double predicted = system.predictedDecrease(bounded ? Eigen::VectorXd(x_new - x) : dx);
      const double rho = predicted > 0 ? (cost - new_cost) / predicted : 1;
      const double t = 2 * rho - 1;
      lambda *= std::max(1.0 / 3.0, 1 - t * t * t);
      nu = 2;
    }
    const double old_cost = cost;
    x_old = x;
    x = x_new;
    s.iterations = it + 1;
    if (!detail::evaluationOk(system.accept(x, cost, s), s)) {
      x = x_old;
      detail::closeAtLastFiniteIterate(s, old_cost);
      return false;
    }
    if (options.callback && !options.callback(IterationInfo{it + 1, cost, &x}))
      return finish(Status::StoppedByCallback, "the callback asked to stop");
    if (std::abs(old_cost - cost) <= options.function_tolerance * old_cost)
      return finish(Status::CostChangeTooSmall, "|d cost| <= function_tolerance * cost");
  }
}

}  // namespace optim
}  // namespace kinegrad
