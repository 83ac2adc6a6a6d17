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
// The loop (λ rule, stopping tests, statuses) is optim::minimizeTrustRegion
// (trust_region.hpp); this file supplies its dense system: one n×n LDLT of
// (JᵀJ + λ D) dx = −Jᵀr per step.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include "kinegrad/optim/robust_loss.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/optim/trust_region.hpp"

namespace kinegrad {
namespace optim {

/// Workspace and result of a least-squares solve (the final normal equations
/// are kept for covariance estimation).
struct LeastSquaresResult : SolverResult {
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

/// The dense system of minimizeTrustRegion for a residual function f (see the file comment).
template <class F>
class DenseNormalEquations {
 public:
  DenseNormalEquations(F& f, Eigen::Index n, const LeastSquaresOptions& options)
      : f_(f), options_(options), n_(n), g_(n), A_(n, n), ldlt_(n) {}

  Evaluation linearize(const Eigen::VectorXd& at, double& cost, SolverResult& s) {
    const bool ok = f_(at, r_, &J_);
    ++s.cost_evaluations;
    ++s.gradient_evaluations;
    if (!ok) return Evaluation::Failed;
    if (!r_.allFinite()) return Evaluation::NonFiniteResidual;
    KINEGRAD_CHECK(J_.rows() == r_.size() && J_.cols() == n_, SizeError, "solveLeastSquares: Jacobian: expected ",
                   r_.size(), "x", n_, ", got ", J_.rows(), "x", J_.cols());
    if (!J_.allFinite()) return Evaluation::NonFiniteJacobian;
    r_w_ = r_;
    J_w_ = J_;
    cost = robustCost(options_.loss, options_.residual_block_size, r_w_, &J_w_, true);
    A_.noalias() = J_w_.transpose() * J_w_;
    g_.noalias() = J_w_.transpose() * r_w_;
    return Evaluation::Ok;
  }
  double gradientMaxNorm() const { return g_.lpNorm<Eigen::Infinity>(); }
  const char* solve(double lambda, bool lm, Eigen::VectorXd& dx) { return solveDense(A_, g_, lambda, lm, ldlt_, dx); }
  const Eigen::VectorXd& gradient() const { return g_; }
  const char* solveHeld(double lambda, bool lm, const std::vector<char>& held, Eigen::VectorXd& dx) {
    return solveDenseHeld(A_, g_, lambda, lm, held, ldlt_, dx);
  }
  bool trial(const Eigen::VectorXd& x_new, double& cost, SolverResult& s) {
    const bool ok = f_(x_new, r_new_, nullptr);
    ++s.cost_evaluations;
    if (!ok || !r_new_.allFinite()) return false;
    cost = robustCost(options_.loss, options_.residual_block_size, r_new_, nullptr, false);
    return true;
  }
  double predictedDecrease(const Eigen::VectorXd& dx) const { return -(g_.dot(dx) + 0.5 * dx.dot(A_ * dx)); }
  Evaluation accept(const Eigen::VectorXd& x, double& cost, SolverResult& s) { return linearize(x, cost, s); }

  /// The last linearisation: r, J unweighted by the loss; A the loss-weighted JᵀJ.
  void copyTo(LeastSquaresResult& out) const {
    out.residuals = r_;
    out.jacobian = J_;
    out.JtJ = A_;
  }

 private:
  F& f_;
  const LeastSquaresOptions& options_;
  Eigen::Index n_;
  Eigen::VectorXd r_, r_w_, r_new_, g_;
  Eigen::MatrixXd J_, J_w_, A_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
};

}  // namespace detail

template <class F>
LeastSquaresResult solveLeastSquares(F&& f, Eigen::VectorXd& x, const LeastSquaresOptions& options = {}) {
  const Eigen::Index n = x.size();
  KINEGRAD_CHECK(n > 0, SizeError, "solveLeastSquares: x: expected at least 1 parameter, got 0");
  KINEGRAD_CHECK(options.residual_block_size >= 1, ValueError,
                 "solveLeastSquares: residual_block_size must be >= 1, got ", options.residual_block_size);
  LeastSquaresResult out;
  detail::DenseNormalEquations<std::remove_reference_t<F>> system(f, n, options);
  if (minimizeTrustRegion(system, x, options, out)) system.copyTo(out);
  return out;
}

}  // namespace optim
}  // namespace kinegrad
