#pragma once
// Dense Gauss-Newton and Levenberg-Marquardt for min_x ½ Σ_b ρ(|r_b(x)|²)
// (modelled on Ceres tiny_solver). The residual function is a callable
//   bool f(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J)
// that resizes and fills r (m) and, when J is not null, the m×n Jacobian; it
// returns false when it cannot evaluate at x (treated like a non-finite cost).
//
// Robust losses use iteratively reweighted least squares: block b's residual
// and Jacobian rows are scaled by √ρ'(|r_b|²) (the first-order "corrector",
// without Ceres' second-order term); step acceptance uses the true robust cost.
//
// LM step: (JᵀJ + λ D) dx = −Jᵀr, D = diag(JᵀJ) clamped to [1e-6, 1e32];
// λ follows Nielsen's rule (ρ = actual/predicted decrease: accept when ρ > 0,
// λ ← λ·max(1/3, 1 − (2ρ − 1)³); reject: λ ← λ·ν, ν ← 2ν).
// Gauss-Newton: λ = 0, and the step is halved (up to 20 times) until the cost decreases.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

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
};

/// Workspace and result of a least-squares solve (the final normal equations
/// are kept for covariance estimation).
struct LeastSquaresResult {
  Summary summary;
  Eigen::VectorXd residuals;  ///< r(x) at the solution (unweighted by the loss)
  Eigen::MatrixXd jacobian;   ///< J(x) at the solution (unweighted by the loss)
  Eigen::MatrixXd JtJ;        ///< loss-weighted JᵀJ at the solution (Gauss-Newton Hessian)
};

namespace detail {

/// cost = ½ Σ ρ(|r_b|²), and (optionally) the IRLS-weighted r, J in place.
inline double robustCost(const RobustLoss& loss, int block, Eigen::VectorXd& r, Eigen::MatrixXd* J, bool reweight) {
  if (loss.kind == RobustLoss::Kind::Trivial) return 0.5 * r.squaredNorm();
  double cost = 0;
  const Eigen::Index m = r.size();
  for (Eigen::Index b = 0; b < m; b += block) {
    const Eigen::Index len = std::min<Eigen::Index>(block, m - b);
    const double sq = r.segment(b, len).squaredNorm();
    cost += 0.5 * loss.rho(sq);
    if (reweight) {
      const double w = std::sqrt(loss.weight(sq));
      r.segment(b, len) *= w;
      if (J) J->middleRows(b, len) *= w;
    }
  }
  return cost;
}

}  // namespace detail

template <class F>
LeastSquaresResult solveLeastSquares(F&& f, Eigen::VectorXd& x, const LeastSquaresOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "solveLeastSquares: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.residual_block_size >= 1, ValueError,
                 "solveLeastSquares: residual_block_size must be >= 1, got ", options.residual_block_size);
  KINEGRAD_CHECK(options.initial_lambda >= 0, ValueError, "solveLeastSquares: initial_lambda must be >= 0, got ",
                 options.initial_lambda);
  options.loss.validate();
  const bool lm = options.method == LeastSquaresMethod::LevenbergMarquardt;
  LeastSquaresResult out;
  Summary& s = out.summary;
  Eigen::VectorXd r, r_w, r_new, g(n), dx(n), x_new(n);
  Eigen::MatrixXd J, J_w, A(n, n);
  Eigen::LDLT<Eigen::MatrixXd> ldlt(n);

  // Evaluates r, J at x and the weighted copies; false (with status) if non-finite.
  auto evaluate = [&](const Eigen::VectorXd& at, double& cost) -> bool {
    const bool ok = f(at, r, &J);
    ++s.cost_evaluations;
    ++s.gradient_evaluations;
    if (!ok || !r.allFinite()) {
      s.status = Status::NonFiniteCost;
      s.message = ok ? "a residual is not finite" : "the residual function could not evaluate";
      return false;
    }
    KINEGRAD_CHECK(J.rows() == r.size() && J.cols() == n, SizeError, "solveLeastSquares: Jacobian: expected ",
                   r.size(), "x", n, ", got ", J.rows(), "x", J.cols());
    if (!J.allFinite()) {
      s.status = Status::NonFiniteGradient;
      s.message = "the Jacobian is not finite";
      return false;
    }
    r_w = r;
    J_w = J;
    cost = detail::robustCost(options.loss, options.residual_block_size, r_w, &J_w, true);
    A.noalias() = J_w.transpose() * J_w;
    g.noalias() = J_w.transpose() * r_w;
    return true;
  };
  auto finish = [&](Status st, const std::string& msg, double cost) {
    s.status = st;
    s.message = msg;
    s.final_cost = cost;
    s.final_gradient_max_norm = g.lpNorm<Eigen::Infinity>();
    out.residuals = r;
    out.jacobian = J;
    out.JtJ = A;
    return out;
  };

  double cost = 0;
  if (!evaluate(x, cost)) return out;
  s.initial_cost = cost;
  if (options.callback && !options.callback(IterationInfo{0, cost, &x}))
    return finish(Status::StoppedByCallback, "the callback asked to stop", cost);
  double lambda = options.initial_lambda, nu = 2;
  for (int it = 0;; ++it) {
    if (g.lpNorm<Eigen::Infinity>() <= options.gradient_tolerance)
      return finish(Status::GradientTooSmall, "max |J^T r| <= gradient_tolerance", cost);
    if (cost <= options.cost_threshold) return finish(Status::CostBelowThreshold, "cost <= cost_threshold", cost);
    if (it >= options.max_iterations)
      return finish(Status::MaxIterations, "reached max_iterations = " + std::to_string(options.max_iterations), cost);
    Eigen::MatrixXd M = A;
    if (lm) M.diagonal() += lambda * A.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
    ldlt.compute(M);
    if (ldlt.info() != Eigen::Success)
      return finish(Status::LinearSolverFailed, "LDLT of the normal equations failed", cost);
    if (!lm) {
      const Eigen::VectorXd d = ldlt.vectorD().cwiseAbs();
      if (!(d.minCoeff() > 1e-12 * std::max(d.maxCoeff(), 1e-300)))
        return finish(Status::LinearSolverFailed,
                      "the Gauss-Newton normal equations are singular (rank-deficient Jacobian)", cost);
    }
    dx = ldlt.solve(-g);
    if (!dx.allFinite())
      return finish(Status::LinearSolverFailed, "the normal equations gave a non-finite step", cost);
    if (dx.norm() <= options.parameter_tolerance * (x.norm() + options.parameter_tolerance))
      return finish(Status::StepTooSmall, "|dx| <= parameter_tolerance", cost);
    // Trial step: LM tries dx once; Gauss-Newton halves it until the cost decreases.
    double step = 1, new_cost = 0;
    bool accepted = false;
    for (int halving = 0; halving < (lm ? 1 : 20) && !accepted; ++halving, step *= 0.5) {
      x_new = x + step * dx;
      const bool ok = f(x_new, r_new, nullptr);
      ++s.cost_evaluations;
      if (!ok || !r_new.allFinite()) {
        s.iterations = it;
        return finish(Status::NonFiniteCost, "a residual is not finite at a trial step; x is the last finite iterate",
                      cost);
      }
      new_cost = detail::robustCost(options.loss, options.residual_block_size, r_new, nullptr, false);
      accepted = new_cost < cost;
    }
    if (!accepted) {
      if (!lm) return finish(Status::LineSearchFailed, "no Gauss-Newton step fraction decreased the cost", cost);
      lambda *= nu;
      nu *= 2;
      if (!std::isfinite(lambda) || lambda > 1e32)
        return finish(Status::StepTooSmall, "LM damping grew without bound: no decrease possible", cost);
      continue;
    }
    if (lm) {
      const double predicted = -(g.dot(dx) + 0.5 * dx.dot(A * dx));
      const double rho = predicted > 0 ? (cost - new_cost) / predicted : 1;
      const double t = 2 * rho - 1;
      lambda *= std::max(1.0 / 3.0, 1 - t * t * t);
      nu = 2;
    }
    const double old_cost = cost;
    const Eigen::VectorXd x_old = x;
    x = x_new;
    s.iterations = it + 1;
    if (!evaluate(x, cost)) {
      x = x_old;
      s.final_cost = old_cost;
      s.message += "; x is the last finite iterate";
      return out;
    }
    if (options.callback && !options.callback(IterationInfo{it + 1, cost, &x}))
      return finish(Status::StoppedByCallback, "the callback asked to stop", cost);
    if (std::abs(old_cost - cost) <= options.function_tolerance * old_cost)
      return finish(Status::CostChangeTooSmall, "|d cost| <= function_tolerance * cost", cost);
  }
}

}  // namespace optim
}  // namespace kinegrad
