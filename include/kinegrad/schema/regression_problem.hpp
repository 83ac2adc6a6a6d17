#pragma once
// The virtual-link regression problem (see regression.hpp for the model): per
// sample the parent pose and the observed keypoints, the residuals
// W (h_φ(θ_t)_k − z_tk) with their exact Jacobian, the normal equations in block
// form (φ_k moves only keypoint k's observations: K 3×3 blocks), and that block
// system in the shape optim::minimizeTrustRegion takes (K 3×3 LDLT solves per
// step instead of one dense 3K×3K solve; the same iterates as the dense solver, with box
// bounds too: its active-set solve holds coordinates within each block).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <utility>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/optim/robust_loss.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/optim/trust_region.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace schema {
namespace detail {

/// Precomputed problem: per sample the parent pose (double) and the observations.
struct RegressionProblem {
  const PinholeCamera* camera = nullptr;
  std::vector<RigidTransform<double>> world_T_parent;
  struct Obs {
    int sample, keypoint;
    Eigen::Vector3d z;
  };
  std::vector<Obs> obs;
  int K = 0, rows_per_obs = 3;
  Eigen::Vector3d w = Eigen::Vector3d::Ones();

  int numResiduals() const { return static_cast<int>(obs.size()) * rows_per_obs; }

  /// r (m) and J (m × 3K) at x = vec(φ). False when a point is not in front of the camera.
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) const {
    const int m = numResiduals();
    r.resize(m);
    if (J) J->setZero(m, 3 * K);
    Eigen::Matrix3d J_uvd_p;
    bool ok = true;
    for (size_t i = 0; i < obs.size(); ++i) {
      const Obs& o = obs[i];
      const RigidTransform<double>& T = world_T_parent[static_cast<size_t>(o.sample)];
      const Eigen::Vector3d p = T.R * x.segment<3>(3 * o.keypoint) + T.t;
      const Projection<double> pr = camera->project<double>(p, J ? &J_uvd_p : nullptr);
      ok = ok && pr.in_front;
      const int row = static_cast<int>(i) * rows_per_obs;
      const Eigen::Vector3d e = (pr.uvd - o.z).cwiseProduct(w);
      r.segment(row, rows_per_obs) = e.head(rows_per_obs);
      if (J)
        J->block(row, 3 * o.keypoint, rows_per_obs, 3).noalias() =
            (w.asDiagonal() * J_uvd_p * T.R).topRows(rows_per_obs);
    }
    return ok;
  }

  /// The normal equations in block form: φ_k moves only keypoint k's observations, so
  /// JᵀJ is block diagonal with K 3×3 blocks and no m×3K Jacobian is ever formed.
  struct Normal {
    std::vector<Eigen::Matrix3d> A;  ///< per point: Σ ρ'_i J_iᵀ J_i (IRLS-weighted, as in solveLeastSquares)
    std::vector<Eigen::Vector3d> g;  ///< per point: Σ ρ'_i J_iᵀ r_i
    Eigen::VectorXd r;               ///< m residuals W(h − z), not loss-weighted
    double cost = 0;                 ///< ½ Σ ρ(|r_i|²)
  };

  /// Fills ne at x (A, g only when `jacobian`). False when a point is not in front of the camera.
  bool evaluateBlocks(const Eigen::VectorXd& x, const optim::RobustLoss& loss, Normal& ne, bool jacobian) const {
    const int rows = rows_per_obs;
    ne.r.resize(numResiduals());
    if (jacobian) {
      ne.A.assign(static_cast<size_t>(K), Eigen::Matrix3d::Zero());
      ne.g.assign(static_cast<size_t>(K), Eigen::Vector3d::Zero());
    }
    ne.cost = 0;
    const bool trivial = loss.kind == optim::RobustLoss::Kind::Trivial;
    Eigen::Matrix3d J_uvd_p, J_r_phi;
    for (size_t i = 0; i < obs.size(); ++i) {
      const Obs& o = obs[i];
      const RigidTransform<double>& T = world_T_parent[static_cast<size_t>(o.sample)];
      const Eigen::Vector3d p = T.R * x.segment<3>(3 * o.keypoint) + T.t;
      const Projection<double> pr = camera->project<double>(p, jacobian ? &J_uvd_p : nullptr);
      if (!pr.in_front) return false;
      Eigen::Vector3d e = (pr.uvd - o.z).cwiseProduct(w);
      if (rows == 2) e[2] = 0;
      ne.r.segment(static_cast<Eigen::Index>(i) * rows, rows) = e.head(rows);
      const double sq = e.squaredNorm();
      ne.cost += 0.5 * (trivial ? sq : loss.rho(sq));
      if (!jacobian) continue;
      J_r_phi.noalias() = w.asDiagonal() * J_uvd_p * T.R;
      if (rows == 2) J_r_phi.row(2).setZero();
      const double wt = trivial ? 1.0 : loss.weight(sq);
      ne.A[static_cast<size_t>(o.keypoint)].noalias() += wt * (J_r_phi.transpose() * J_r_phi);
      ne.g[static_cast<size_t>(o.keypoint)].noalias() += wt * (J_r_phi.transpose() * e);
    }
    return true;
  }
};

/// The block-diagonal system of optim::minimizeTrustRegion for a RegressionProblem:
/// the same λ rule, stopping rules and statuses as the dense solver (test_schema checks
/// they agree; the evaluation counts differ since a trial step is evaluated with its
/// blocks, so an accepted step needs no second evaluation). `ne` holds the evaluation
/// at x on entry when `ne_at_x` (saves one evaluation), and at the returned x when
/// minimizeTrustRegion returns true.
class BlockNormalEquations {
 public:
  BlockNormalEquations(const RegressionProblem& prob, const optim::RobustLoss& loss, RegressionProblem::Normal& ne,
                       bool ne_at_x)
      : prob_(prob), loss_(loss), ne_(ne), ne_at_x_(ne_at_x) {}

  optim::detail::Evaluation linearize(const Eigen::VectorXd& x, double& cost, optim::SolverResult& s) {
    const bool ok = ne_at_x_ || prob_.evaluateBlocks(x, loss_, ne_, true);
    ne_at_x_ = false;
    ++s.cost_evaluations;
    ++s.gradient_evaluations;
    return check(ok, cost);
  }
  double gradientMaxNorm() const { return gmax_; }
  const char* solve(double lambda, bool lm, Eigen::VectorXd& dx) {
    return optim::detail::solveBlockDiagonal<3>(ne_.A, ne_.g, lambda, lm, ldlt_, dx);
  }
  /// For box bounds (RegressionOptions::least_squares.lower / upper): the active-set solve.
  const Eigen::VectorXd& gradient() const { return g_; }
  const char* solveHeld(double lambda, bool lm, const std::vector<char>& held, Eigen::VectorXd& dx) {
    return optim::detail::solveBlockDiagonalHeld<3>(ne_.A, ne_.g, lambda, lm, held, ldlt_, dx);
  }
  bool trial(const Eigen::VectorXd& x_new, double& cost, optim::SolverResult& s) {
    const bool ok = prob_.evaluateBlocks(x_new, loss_, trial_, true);
    ++s.cost_evaluations;
    ++s.gradient_evaluations;
    if (!ok || !trial_.r.allFinite()) return false;
    cost = trial_.cost;
    return true;
  }
  double predictedDecrease(const Eigen::VectorXd& dx) const {
    double predicted = 0;
    for (size_t k = 0; k < ne_.A.size(); ++k) {
      const Eigen::Vector3d d = dx.segment<3>(3 * static_cast<Eigen::Index>(k));
      predicted -= ne_.g[k].dot(d) + 0.5 * d.dot(ne_.A[k] * d);
    }
    return predicted;
  }
  /// The accepted point is the last trial: its blocks are already formed.
  optim::detail::Evaluation accept(const Eigen::VectorXd&, double& cost, optim::SolverResult&) {
    std::swap(ne_, trial_);
    return check(true, cost);
  }

 private:
  optim::detail::Evaluation check(bool ok, double& cost) {
    using optim::detail::Evaluation;
    if (!ok) return Evaluation::Failed;
    if (!ne_.r.allFinite()) return Evaluation::NonFiniteResidual;
    gmax_ = 0;
    g_.resize(3 * static_cast<Eigen::Index>(ne_.g.size()));
    for (size_t k = 0; k < ne_.A.size(); ++k) {
      if (!ne_.A[k].allFinite() || !ne_.g[k].allFinite()) return Evaluation::NonFiniteJacobian;
      gmax_ = std::max(gmax_, ne_.g[k].lpNorm<Eigen::Infinity>());
      g_.segment<3>(3 * static_cast<Eigen::Index>(k)) = ne_.g[k];
    }
    cost = ne_.cost;
    return Evaluation::Ok;
  }

  const RegressionProblem& prob_;
  const optim::RobustLoss& loss_;
  RegressionProblem::Normal& ne_;
  RegressionProblem::Normal trial_;
  std::vector<Eigen::LDLT<Eigen::Matrix3d>> ldlt_;
  bool ne_at_x_;
  double gmax_ = 0;
  Eigen::VectorXd g_;  // the blocks' gradients stacked, vec(φ) order
};

}  // namespace detail
}  // namespace schema
}  // namespace kinegrad
