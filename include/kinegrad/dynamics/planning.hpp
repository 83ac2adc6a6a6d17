#pragma once
// Rollouts, horizon costs and planning through the network dynamics, with the
// same optimiser as the schema planner (control::optimizeActionSequence): the
// only difference between the methods is the model.
//
//   s_{t+1} = g_β(s_t, u_t),  t = 0 … T−1,  s_0 = [θ_0, z_0] (z_0 detected at the start)
//   C(U) = Σ_{t=1..T} a_t Σ_k Σ_c w_c (z_{t,k,c} − g_{k,c})² + λ_u Σ_t |u_t|²
//
// with control::HorizonCost's goal, weights (the depth weight must be 0 for a 2-D
// model), all_steps and action weight. Joint limits are kept by the optimiser's
// projection of the commanded trajectory θ_0 + Σ u; HorizonCost's soft limit
// penalty is not supported here (ValueError when set).
//
// Gradient (backpropagation through time, with the nn layers' backward passes):
// with λ_t = dC/ds_t and x̂_t the normalised input of step t,
//   dC/dx̂_t = MLPᵀ-backward(σ_Δ ⊙ λ_{t+1}),
//   λ_t = ∂c_t/∂s_t + λ_{t+1} + (dC/dx̂_t)_s / σ_s,
//   dC/du_t = (dC/dx̂_t)_u / σ_u + 2 λ_u u_t.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/rollout.hpp"
#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace dynamics {

/// A predicted trajectory: states s_0 … s_T (state × (T+1)) and their keypoints.
struct NetworkRollout {
  Eigen::MatrixXd states;
  std::vector<Eigen::Matrix3Xd> keypoints;
  int horizon() const { return static_cast<int>(states.cols()) - 1; }
};

namespace detail {

inline void checkRollout(const NetworkDynamics& net, const Eigen::VectorXd& s0, const Eigen::MatrixXd& U,
                         const char* fn) {
  net.checkState(s0, fn);
  KINEGRAD_CHECK(s0.allFinite(), ValueError, fn, ": the start state is not finite");
  KINEGRAD_CHECK(U.rows() == net.nq() && U.cols() >= 1, SizeError, fn, ": actions: expected ", net.nq(),
                 "xT with T >= 1, got ", U.rows(), "x", U.cols());
  KINEGRAD_CHECK(U.allFinite(), ValueError, fn, ": actions are not finite");
}

inline void checkCost(const NetworkDynamics& net, const control::HorizonCost& cost, const char* fn) {
  cost.validate(net.numKeypoints(), fn);
  KINEGRAD_CHECK(net.keypointDims() == 3 || cost.weights[2] == 0, ValueError, fn,
                 ": a 2-D (u, v) network cannot be given a depth weight (got ", cost.weights[2], ")");
  KINEGRAD_CHECK(cost.limit_weight == 0, ValueError, fn,
                 ": the soft joint-limit penalty is not supported with network dynamics (the optimiser's projection "
                 "keeps the commanded trajectory within the limits)");
}

}  // namespace detail

/// Rolls the network forward from s_0 under U (nq × T). Keeps the activations in ws.
inline NetworkRollout rolloutNetwork(const NetworkDynamics& net, NetworkDynamics::Workspace& ws,
                                     const Eigen::VectorXd& s0, const Eigen::MatrixXd& U) {
  detail::checkRollout(net, s0, U, "rolloutNetwork");
  const int T = static_cast<int>(U.cols());
  NetworkRollout r;
  r.states.resize(net.stateSize(), T + 1);
  r.states.col(0) = s0;
  for (int t = 0; t < T; ++t)
    r.states.col(t + 1) = net.predict(ws, r.states.col(t), U.col(t), static_cast<size_t>(t));
  for (int t = 0; t <= T; ++t) r.keypoints.push_back(net.keypoints(r.states.col(t)));
  return r;
}

/// C(U) and, when `grad` is given, dC/dU (nq × T) by backpropagation through time.
inline double networkRolloutCost(const NetworkDynamics& net, NetworkDynamics::Workspace& ws,
                                 const Eigen::VectorXd& s0, const Eigen::MatrixXd& U,
                                 const control::HorizonCost& cost, Eigen::MatrixXd* grad = nullptr) {
  const char* fn = "networkRolloutCost";
  detail::checkCost(net, cost, fn);
  const NetworkRollout r = rolloutNetwork(net, ws, s0, U);
  const int T = r.horizon(), nq = net.nq(), d = net.keypointDims(), S = net.stateSize();
  // Keypoint term c_t and its gradient ∂c_t/∂s_t.
  auto stepCost = [&](int t, Eigen::VectorXd* g) {
    double c = 0;
    if (g) g->setZero(S);
    for (int k = 0; k < net.numKeypoints(); ++k)
      for (int i = 0; i < d; ++i) {
        if (cost.weights[i] == 0) continue;
        const double e = r.states(nq + d * k + i, t) - cost.goal(i, k);
        c += cost.weights[i] * e * e;
        if (g) (*g)[nq + d * k + i] = 2 * cost.weights[i] * e;
      }
    return c;
  };
  double c = cost.action_weight * U.squaredNorm();
  for (int t = 1; t <= T; ++t)
    if (cost.all_steps || t == T) c += stepCost(t, nullptr);
  if (!grad) return c;
  grad->resize(nq, T);
  if (!std::isfinite(c)) {
    grad->setConstant(std::numeric_limits<double>::quiet_NaN());
    return c;
  }
  const Normalization& sn = net.stateNormalization();
  const Normalization& an = net.actionNormalization();
  const Normalization& dn = net.deltaNormalization();
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(S), g(S);
  for (int t = T; t >= 1; --t) {
    if (cost.all_steps || t == T) {
      stepCost(t, &g);
      lambda += g;
    }
    // Step t−1 → t: s_t = s_{t−1} + μ_Δ + σ_Δ ⊙ y(x̂_{t−1}).
    const Eigen::MatrixXd dy = (dn.scale.array() * lambda.array()).matrix();
    const Eigen::MatrixXd dx = net.backwardNormalized(ws, dy, static_cast<size_t>(t - 1));
    grad->col(t - 1) = (dx.col(0).tail(nq).array() / an.scale.array()).matrix() + 2 * cost.action_weight * U.col(t - 1);
    lambda += (dx.col(0).head(S).array() / sn.scale.array()).matrix();
  }
  return c;
}

/// The solver's status, message and costs, and the plan they describe: actions, the
/// network's predicted trajectory and its final pixel error per keypoint (predicted by
/// the network, not achieved).
struct NetworkActionResult : optim::SolverResult {
  Eigen::MatrixXd actions;
  NetworkRollout predicted;
  Eigen::VectorXd final_pixel_error;
  double max_pixel_error = 0;
};

/// Plans from (θ_0, z_0) with control::optimizeActionSequence — the schema planner's
/// optimiser, options and joint-limit projection; `lower`/`upper` are the joint limits
/// (detail::limitsWithMargin applies options.limit_margin).
inline NetworkActionResult planWithNetwork(const NetworkDynamics& net, const Eigen::VectorXd& theta0,
                                         const Eigen::Matrix3Xd& z0, const Eigen::VectorXd& lower,
                                         const Eigen::VectorXd& upper, const control::HorizonCost& cost, int horizon,
                                         const control::ActionOptimizationOptions& options = {},
                                         const Eigen::MatrixXd* initial_actions = nullptr) {
  const char* fn = "planWithNetwork";
  detail::checkCost(net, cost, fn);
  KINEGRAD_CHECK(lower.size() == net.nq() && upper.size() == net.nq(), SizeError, fn, ": limits: expected ", net.nq(),
                 " entries, got ", lower.size(), " and ", upper.size());
  const Eigen::VectorXd s0 = net.state(theta0, z0);
  KINEGRAD_CHECK(s0.allFinite(), ValueError, fn, ": the start state (theta0 and the start keypoints) is not finite");
  Eigen::VectorXd lo = lower.array() + options.limit_margin, hi = upper.array() - options.limit_margin;
  for (int i = 0; i < net.nq(); ++i)
    if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (lower[i] + upper[i]);
  NetworkDynamics::Workspace ws = net.makeWorkspace();
  const control::ActionCost f = [&](const Eigen::MatrixXd& U, Eigen::MatrixXd* G) {
    return networkRolloutCost(net, ws, s0, U, cost, G);
  };
  control::ActionSequenceResult r =
      control::optimizeActionSequence(f, theta0, lo, hi, horizon, options, initial_actions, {}, fn);
  NetworkActionResult plan;
  static_cast<optim::SolverResult&>(plan) = std::move(static_cast<optim::SolverResult&>(r));
  plan.actions = std::move(r.actions);
  plan.predicted = rolloutNetwork(net, ws, s0, plan.actions);
  plan.final_pixel_error = control::detail::pixelErrors(plan.predicted.keypoints.back(), cost.goal);
  plan.max_pixel_error = plan.final_pixel_error.maxCoeff();
  return plan;
}

}  // namespace dynamics
}  // namespace kinegrad
