#pragma once
// The paper's rollout model and keypoint-space horizon costs, with the
// gradient of the cost with respect to the whole action sequence.
//
//   s_{t+1} = [θ_{t+1}, h_φ(θ_{t+1})],   θ_{t+1} = θ_t + u_t,   t = 0 … T−1
//   C(u) = Σ_{t=1..T} a_t Σ_k Σ_c w_c (z_{t,k,c} − g_{k,c})²      (keypoints: a_t = 1 at t = T,
//          + λ_u Σ_t |u_t|²                                         or at every t with all_steps)
//          + λ_lim Σ_{t=1..T} Σ_i (max(0, θ_{t,i} − hi_i)² + max(0, lo_i − θ_{t,i})²),
//   hi = upper − margin, lo = lower + margin.
//
// Gradient methods (all exact; test_control checks them against each other and
// finite differences). θ_t is a prefix sum of u, so
// ∂C/∂u_s = 2λ_u u_s + Σ_{t>s} ∂c_t/∂θ_t, and each method differentiates the costed steps
// only, then accumulates the sum backwards over time:
//  - StructuredAnalytic (the default): ∂c_t/∂θ_t = Σ_k J_p_kᵀ b_k with b_k = 2 J_uvd_pᵀ W e_k,
//    fused: one pass over each keypoint link's support joints with Σ b_k and Σ p_k × b_k, no
//    Jacobian matrix formed (revolute, continuous, prismatic, fixed and mimic joints).
//  - StructuredDual: ∂c_t/∂θ_t by one forward pass with Dual<double, 7> (one lane per joint;
//    ⌈nq/7⌉ passes when nq > 7): the cross-check that needs no Jacobian code.
//  - NaiveDual: the cross-check: one dual lane per action coordinate, pushed
//    through the whole rollout: ⌈nq·T/7⌉ passes of Dual<double, 7>
//    (rolloutCostNaive<D> takes any dual type: Dual<double, 70> or
//    Dual<double, Dynamic> in one pass, any fixed lane count in passes).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/scalar.hpp"

namespace kinegrad {
namespace control {

struct HorizonCost {
  Eigen::Matrix3Xd goal;                        ///< 3×K goal keypoints (u, v, depth); depth ignored when its weight is 0
  Eigen::Vector3d weights{1.0, 1.0, 0.0};       ///< per coordinate: px⁻², px⁻², m⁻² (default: pixels only)
  bool all_steps = false;                       ///< keypoint term at every step (true) or the final step only (the paper)
  double action_weight = 0;                     ///< λ_u
  double limit_weight = 0;                      ///< λ_lim (soft joint-limit penalty)
  double limit_margin = 0;                      ///< rad (or m): the penalty starts this far inside the limits

  void validate(int K, const char* fn) const {
    KINEGRAD_CHECK(goal.cols() == K, SizeError, fn, ": goal: expected 3x", K, " keypoints, got 3x", goal.cols());
    KINEGRAD_CHECK(weights.allFinite() && (weights.array() >= 0).all(), ValueError, fn,
                   ": weights must be finite and >= 0, got (", weights.transpose(), ")");
    for (int k = 0; k < K; ++k)
      for (int c = 0; c < 3; ++c)
        KINEGRAD_CHECK(weights[c] == 0 || std::isfinite(goal(c, k)), ValueError, fn, ": goal keypoint ", k,
                       " coordinate ", c, " is not finite (", goal(c, k), ")");
    KINEGRAD_CHECK(action_weight >= 0 && limit_weight >= 0 && std::isfinite(action_weight) &&
                       std::isfinite(limit_weight) && limit_margin >= 0,
                   ValueError, fn, ": action_weight, limit_weight, limit_margin must be finite and >= 0");
  }
};

enum class RolloutGradient { StructuredDual, StructuredAnalytic, NaiveDual };

inline const char* toString(RolloutGradient g) {
  switch (g) {
    case RolloutGradient::StructuredDual: return "structured-dual";
    case RolloutGradient::StructuredAnalytic: return "structured-analytic";
    case RolloutGradient::NaiveDual: return "naive-dual";
  }
  return "unknown";
}

/// A predicted trajectory: θ_0 … θ_T (nq × (T+1)) and z_0 … z_T (each 3×K).
struct Rollout {
  Eigen::MatrixXd theta;
  std::vector<Eigen::Matrix3Xd> keypoints;
  bool all_in_front = true;  ///< every predicted keypoint in front of the camera
  int horizon() const { return static_cast<int>(theta.cols()) - 1; }
};

namespace detail {

inline void checkRolloutInput(const KeypointModel& km, const Eigen::VectorXd& theta0, const Eigen::MatrixXd& actions,
                              const char* fn) {
  KINEGRAD_CHECK(theta0.size() == km.nq(), SizeError, fn, ": theta0: expected ", km.nq(), " coordinates, got ",
                 theta0.size());
  KINEGRAD_CHECK(theta0.allFinite(), ValueError, fn, ": theta0 is not finite");
  KINEGRAD_CHECK(actions.rows() == km.nq() && actions.cols() >= 1, SizeError, fn, ": actions: expected ", km.nq(),
                 "xT with T >= 1, got ", actions.rows(), "x", actions.cols());
  KINEGRAD_CHECK(actions.allFinite(), ValueError, fn, ": actions are not finite");
}

/// Σ_k Σ_c w_c (z_kc − g_kc)² over the keypoint frames, after forwardKinematics; any scalar.
/// A point not in front of the camera makes the result NaN.
template <class S>
S keypointTerm(const KeypointModel& km, const Data<S>& data, const HorizonCost& cost) {
  S c(0);
  for (size_t k = 0; k < km.frames().size(); ++k) {
    const Projection<S> pr = km.camera().project<S>(data.world_T_frame[static_cast<size_t>(km.frames()[k])].t);
    if (!pr.in_front) return S(std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < 3; ++i)
      if (cost.weights[i] != 0) {
        const S e = pr.uvd[i] - cost.goal(i, static_cast<Eigen::Index>(k));
        c += cost.weights[i] * e * e;
      }
  }
  return c;
}

template <class S, class Q>
S limitTerm(const Model<double>& model, const HorizonCost& cost, const Q& theta) {
  S c(0);
  if (cost.limit_weight == 0) return c;
  for (int i = 0; i < model.nq(); ++i) {
    const double hi = model.upperLimits()[i] - cost.limit_margin, lo = model.lowerLimits()[i] + cost.limit_margin;
    const double v = value(theta[i]);
    if (v > hi) {
      const S e = theta[i] - hi;
      c += cost.limit_weight * e * e;
    } else if (v < lo) {
      const S e = lo - theta[i];
      c += cost.limit_weight * e * e;
    }
  }
  return c;
}

/// c_t(θ) and ∂c_t/∂θ by dual numbers of type D: Dynamic lanes in one pass of nq lanes;
/// a fixed lane count L in ⌈nq/L⌉ passes, each seeding joints [first, first + L).
template <class D>
double stepCostGradientDual(const KeypointModel& km, const Model<D>& md, Data<D>& dd, const HorizonCost& cost,
                            const Eigen::VectorXd& theta, bool keypoints, Eigen::Ref<Eigen::VectorXd> grad) {
  const int nq = km.nq();
  const int width = D::kLanes == Eigen::Dynamic ? nq : D::kLanes;
  VectorX<D> q(nq);
  double value = 0;
  for (int first = 0; first < nq; first += width) {
    const int n = std::min(width, nq - first);
    for (int i = 0; i < nq; ++i) {
      if constexpr (D::kLanes == Eigen::Dynamic) {
        q[i] = D(theta[i], i, nq);
      } else {
        q[i] = i >= first && i < first + n ? D(theta[i], i - first) : D(theta[i]);
      }
    }
    D c(0.0);
    if (keypoints) {
      forwardKinematics(md, dd, q);
      c = keypointTerm(km, dd, cost);
    }
    c += limitTerm<D>(km.model(), cost, q);
    for (int i = 0; i < n; ++i) grad[first + i] = c.v.lane(i);
    value = c.a;
  }
  return value;
}

/// The same with the analytic Jacobians, fused: per keypoint b_k = 2 J_uvd_pᵀ W e_k, and per
/// link carrying keypoints one pass over its moving support joints with Σ b_k and Σ p_k × b_k
/// (detail::accumulateSupportTranspose). No point Jacobian is formed.
inline double stepCostGradientAnalytic(const KeypointModel& km, KeypointModel::Workspace& ws, const HorizonCost& cost,
                                       const Eigen::VectorXd& theta, bool keypoints, Eigen::Ref<Eigen::VectorXd> grad) {
  grad.setZero();
  double c = 0;
  if (keypoints) {
    const Model<double>& model = km.model();
    forwardKinematics(model, ws.data, theta);
    const std::vector<int>& frames = km.frames();
    const int K = km.numKeypoints();
    Eigen::Matrix3d J_uvd_p;
    // b_k and p_k × b_k per keypoint, in ws.points' scratch (3×2K).
    ws.points.resize(3, 2 * K);
    for (int k = 0; k < K; ++k) {
      const Eigen::Vector3d p = ws.data.world_T_frame[static_cast<size_t>(frames[static_cast<size_t>(k)])].t;
      const Projection<double> pr = km.camera().project<double>(p, &J_uvd_p);
      if (!pr.in_front) return std::numeric_limits<double>::quiet_NaN();
      Eigen::Vector3d we = Eigen::Vector3d::Zero();
      for (int i = 0; i < 3; ++i) {
        if (cost.weights[i] == 0) continue;
        const double e = pr.uvd[i] - cost.goal(i, k);
        we[i] = cost.weights[i] * e;
        c += we[i] * e;
      }
      const Eigen::Vector3d b = 2.0 * (J_uvd_p.transpose() * we);
      ws.points.col(2 * k) = b;
      ws.points.col(2 * k + 1) = p.cross(b);
    }
    // One pass over the support per distinct link (keypoints on the same link are summed first).
    for (int k = 0; k < K; ++k) {
      const int link = model.frames()[static_cast<size_t>(frames[static_cast<size_t>(k)])].parent_link;
      bool seen = false;
      for (int m = 0; m < k && !seen; ++m)
        seen = model.frames()[static_cast<size_t>(frames[static_cast<size_t>(m)])].parent_link == link;
      if (seen) continue;
      Eigen::Vector3d sum_b = ws.points.col(2 * k), sum_pb = ws.points.col(2 * k + 1);
      for (int m = k + 1; m < K; ++m)
        if (model.frames()[static_cast<size_t>(frames[static_cast<size_t>(m)])].parent_link == link) {
          sum_b += ws.points.col(2 * m);
          sum_pb += ws.points.col(2 * m + 1);
        }
      kinegrad::detail::accumulateSupportTranspose(model, ws.data, link, sum_b, sum_pb, grad);
    }
  }
  if (cost.limit_weight != 0) {
    for (int i = 0; i < km.nq(); ++i) {
      const double hi = km.model().upperLimits()[i] - cost.limit_margin;
      const double lo = km.model().lowerLimits()[i] + cost.limit_margin;
      if (theta[i] > hi) {
        c += cost.limit_weight * (theta[i] - hi) * (theta[i] - hi);
        grad[i] += 2 * cost.limit_weight * (theta[i] - hi);
      } else if (theta[i] < lo) {
        c += cost.limit_weight * (lo - theta[i]) * (lo - theta[i]);
        grad[i] -= 2 * cost.limit_weight * (lo - theta[i]);
      }
    }
  }
  return c;
}

}  // namespace detail

/// The predicted trajectory from θ_0 under actions (nq × T).
inline Rollout rollout(const KeypointModel& km, KeypointModel::Workspace& ws, const Eigen::VectorXd& theta0,
                       const Eigen::MatrixXd& actions) {
  detail::checkRolloutInput(km, theta0, actions, "rollout");
  const int T = static_cast<int>(actions.cols());
  Rollout r;
  r.theta.resize(km.nq(), T + 1);
  r.theta.col(0) = theta0;
  for (int t = 0; t < T; ++t) r.theta.col(t + 1) = r.theta.col(t) + actions.col(t);
  for (int t = 0; t <= T; ++t) {
    bool ok = true;
    r.keypoints.push_back(km.keypoints(ws, r.theta.col(t), nullptr, &ok));
    r.all_in_front = r.all_in_front && ok;
  }
  return r;
}

/// C(u) and, if `grad` is given, ∂C/∂u (resized to nq × T) by the chosen method.
/// Returns NaN (and a NaN gradient) when a costed keypoint falls behind the camera.
inline double rolloutCost(const KeypointModel& km, KeypointModel::Workspace& ws, const Eigen::VectorXd& theta0,
                          const Eigen::MatrixXd& actions, const HorizonCost& cost, Eigen::MatrixXd* grad = nullptr,
                          RolloutGradient method = RolloutGradient::StructuredAnalytic);

/// The naive cross-check: one dual lane per action coordinate (coordinate (i, t) is lane
/// t·nq + i) through the whole rollout. md/dd: the model cast to D and its Data. D with Dynamic
/// lanes runs one pass of nq·T lanes; a fixed lane count L runs ⌈nq·T/L⌉ passes of L lanes.
template <class D>
double rolloutCostNaive(const KeypointModel& km, const Model<D>& md, Data<D>& dd, const Eigen::VectorXd& theta0,
                        const Eigen::MatrixXd& actions, const HorizonCost& cost, Eigen::MatrixXd* grad) {
  detail::checkRolloutInput(km, theta0, actions, "rolloutCostNaive");
  cost.validate(km.numKeypoints(), "rolloutCostNaive");
  const int nq = km.nq(), T = static_cast<int>(actions.cols()), lanes = nq * T;
  KINEGRAD_CHECK(md.nq() == nq, SizeError, "rolloutCostNaive: the dual model has nq = ", md.nq(), ", expected ", nq);
  const int width = D::kLanes == Eigen::Dynamic ? lanes : D::kLanes;
  if (grad) grad->resize(nq, T);
  double value = 0;
  VectorX<D> theta(nq);
  for (int first = 0; first < lanes; first += width) {
    const int n = std::min(width, lanes - first);
    // Action coordinate `lane` as a dual: seeded in this pass's lane (lane − first) if it is one of its n.
    auto action = [&](int i, int t) {
      const int lane = t * nq + i;
      if constexpr (D::kLanes == Eigen::Dynamic) {
        return D(actions(i, t), lane, lanes);
      } else {
        return lane >= first && lane < first + n ? D(actions(i, t), lane - first) : D(actions(i, t));
      }
    };
    for (int i = 0; i < nq; ++i) {
      theta[i] = D(theta0[i]);
      if constexpr (D::kLanes == Eigen::Dynamic) theta[i].v.resize(lanes);
    }
    D c(0.0);
    if constexpr (D::kLanes == Eigen::Dynamic) c.v.resize(lanes);
    for (int t = 0; t < T; ++t) {
      for (int i = 0; i < nq; ++i) {
        const D u = action(i, t);
        theta[i] += u;
        if (cost.action_weight != 0) c += cost.action_weight * u * u;
      }
      if (cost.all_steps || t == T - 1) {
        forwardKinematics(md, dd, theta);
        c += detail::keypointTerm(km, dd, cost);
      }
      c += detail::limitTerm<D>(km.model(), cost, theta);
    }
    if (grad)
      for (int k = 0; k < n; ++k) (*grad)((first + k) % nq, (first + k) / nq) = c.v.lane(k);
    value = c.a;
  }
  return value;
}

inline double rolloutCost(const KeypointModel& km, KeypointModel::Workspace& ws, const Eigen::VectorXd& theta0,
                          const Eigen::MatrixXd& actions, const HorizonCost& cost, Eigen::MatrixXd* grad,
                          RolloutGradient method) {
  if (grad && method == RolloutGradient::NaiveDual)
    return rolloutCostNaive(km, km.dualModel(), ws.data_dual, theta0, actions, cost, grad);
  detail::checkRolloutInput(km, theta0, actions, "rolloutCost");
  cost.validate(km.numKeypoints(), "rolloutCost");
  const int nq = km.nq(), T = static_cast<int>(actions.cols());
  const bool need_limits = cost.limit_weight != 0;
  double c = cost.action_weight * actions.squaredNorm();
  Eigen::VectorXd theta = theta0;
  if (!grad) {
    for (int t = 0; t < T; ++t) {
      theta += actions.col(t);
      if (cost.all_steps || t == T - 1) {
        forwardKinematics(km.model(), ws.data, theta);
        c += detail::keypointTerm(km, ws.data, cost);
      }
      c += detail::limitTerm<double>(km.model(), cost, theta);
    }
    return c;
  }
  grad->resize(nq, T);
  // Per-step ∂c_t/∂θ_t, accumulated backwards: ∂C/∂u_{t} = 2λ_u u_t + Σ_{s ≥ t} ∂c_{s+1}/∂θ_{s+1}.
  Eigen::MatrixXd step_grad(nq, T);
  std::vector<bool> has(static_cast<size_t>(T), false);
  for (int t = 0; t < T; ++t) {
    theta += actions.col(t);
    const bool keypoints = cost.all_steps || t == T - 1;
    if (!keypoints && !need_limits) continue;
    has[static_cast<size_t>(t)] = true;
    auto g = step_grad.col(t);
    if (method == RolloutGradient::StructuredAnalytic) {
      c += detail::stepCostGradientAnalytic(km, ws, cost, theta, keypoints, g);
    } else {
      c += detail::stepCostGradientDual(km, km.dualModel(), ws.data_dual, cost, theta, keypoints, g);
    }
  }
  Eigen::VectorXd acc = Eigen::VectorXd::Zero(nq);
  for (int t = T - 1; t >= 0; --t) {
    if (has[static_cast<size_t>(t)]) acc += step_grad.col(t);
    grad->col(t) = acc + 2 * cost.action_weight * actions.col(t);
  }
  if (!std::isfinite(c)) grad->setConstant(std::numeric_limits<double>::quiet_NaN());
  return c;
}

}  // namespace control
}  // namespace kinegrad
