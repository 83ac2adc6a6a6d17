#pragma once
// Action optimisation over a horizon (the paper's planner), feedforward
// execution, a receding-horizon (MPC) loop, and the placing-task API.
//
// Joint limits: with `respect_limits` every iterate of the optimiser is
// projected so that the whole predicted trajectory stays within
// [lower + margin, upper − margin]: θ_t is clamped in order and u_{t−1} =
// θ_t − θ_{t−1} (a Euclidean projection in θ-space, a linear change of
// variables of u). The soft penalty of HorizonCost can be added on top.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/control/placing.hpp"
#include "kinegrad/control/rollout.hpp"
#include "kinegrad/optim/first_order_method.hpp"
#include "kinegrad/optim/least_squares.hpp"

namespace kinegrad {
namespace control {

/// method (GradientDescent), gradient_descent, adam: the solver (optim::minimizeFirstOrder).
/// Gradient descent from u = 0 as in the paper; the backtracking line search
/// (with Barzilai-Borwein first trials) makes it independent of the pixel
/// scale of the cost and copes with its poor conditioning.
struct ActionOptimizationOptions : optim::FirstOrderMethodOptions {
  ActionOptimizationOptions() {
    gradient_descent = defaultGradientDescent();
    adam = defaultAdam();
  }
  RolloutGradient gradient = RolloutGradient::StructuredAnalytic;
  bool respect_limits = true;   ///< project every iterate into the joint limits
  double limit_margin = 0;      ///< stay this far inside the limits (rad or m)

  static optim::GradientDescentOptions defaultGradientDescent() {
    optim::GradientDescentOptions o;
    o.line_search = true;
    o.barzilai_borwein = true;
    o.step_size = 1e-6;
    o.max_iterations = 3000;
    o.gradient_tolerance = 1e-9;
    o.function_tolerance = 1e-12;
    o.cost_threshold = 1e-8;  // px²
    return o;
  }
  static optim::AdamOptions defaultAdam() {
    optim::AdamOptions o;
    o.learning_rate = 0.005;  // rad per step early on
    o.max_iterations = 3000;
    o.gradient_tolerance = 1e-9;
    o.cost_threshold = 1e-8;
    o.keep_best = true;
    return o;
  }
};

/// The solver's status, message and costs, and the plan they describe.
struct ActionResult : optim::SolverResult {
  Eigen::MatrixXd actions;            ///< nq × T
  Rollout predicted;                  ///< θ_0 … θ_T and z_0 … z_T under the actions
  Eigen::VectorXd final_pixel_error;  ///< per keypoint |(u, v)_T − goal| in pixels
  double max_pixel_error = 0;
};

/// Clamps the trajectory θ_t = θ_0 + Σ u into [lower, upper] in order and rewrites the actions.
inline void projectActionsToLimits(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                   const Eigen::VectorXd& theta0, Eigen::MatrixXd& actions) {
  Eigen::VectorXd prev = theta0;
  for (Eigen::Index t = 0; t < actions.cols(); ++t) {
    const Eigen::VectorXd next = (prev + actions.col(t)).cwiseMax(lower).cwiseMin(upper);
    actions.col(t) = next - prev;
    prev = next;
  }
}

namespace detail {

inline Eigen::VectorXd pixelErrors(const Eigen::Matrix3Xd& z, const Eigen::Matrix3Xd& goal) {
  Eigen::VectorXd e(z.cols());
  for (Eigen::Index k = 0; k < z.cols(); ++k) e[k] = (z.col(k).head<2>() - goal.col(k).head<2>()).norm();
  return e;
}

/// The joint limits of `model` less `margin`; a joint narrower than twice the margin is pinned at its centre.
inline void limitsWithMargin(const Model<double>& model, double margin, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  // A negative margin would widen the limits: plans outside the robot's range with a success status.
  KINEGRAD_CHECK(std::isfinite(margin) && margin >= 0, ValueError, "limit_margin must be finite and >= 0, got ", margin);
  lo = model.lowerLimits().array() + margin;
  hi = model.upperLimits().array() - margin;
  for (int i = 0; i < model.nq(); ++i)
    if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (model.lowerLimits()[i] + model.upperLimits()[i]);
}

inline void limitsWithMargin(const KeypointModel& km, double margin, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  limitsWithMargin(km.model(), margin, lo, hi);
}

/// Continuous joints have no limits, and the keypoint cost is periodic in them, so a solver on
/// θ_T may end many turns away (a UR5's wrist 9 turns from θ_0) at the same keypoints. Moves
/// each such coordinate of θ_T to the equivalent angle nearest θ_0 (|θ_T − θ_0| <= π); the
/// keypoints are unchanged. A coordinate is wrapped only when every joint it drives (its own
/// joint and mimic joints following it) is continuous with an integer multiplier, so that a
/// whole turn of the coordinate is a whole number of turns of each of them. Returns whether
/// anything changed.
inline bool wrapContinuousTurns(const Model<double>& model, const Eigen::VectorXd& theta0, Eigen::VectorXd& theta_T) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  bool changed = false;
  for (int i = 0; i < model.nq(); ++i) {
    bool periodic = true;
    for (int j = 0; j < model.numJoints() && periodic; ++j) {
      const auto& jt = model.joint(j);
      if (jt.q_index != i) continue;
      periodic = jt.type == JointType::Continuous && jt.multiplier == std::round(jt.multiplier);
    }
    const double d = theta_T[i] - theta0[i];
    if (!periodic || !std::isfinite(d) || std::abs(d) <= 0.5 * kTwoPi) continue;
    theta_T[i] = theta0[i] + (d - kTwoPi * std::round(d / kTwoPi));
    changed = true;
  }
  return changed;
}

}  // namespace detail

/// A cost over an action sequence, whatever the predictive model behind it:
/// C(U) for U (nq × T) and, when `dC_dU` is not null, ∂C/∂U (resized to nq × T).
/// The schema planner (optimizeActions below) and the network-dynamics planner
/// (dynamics/planning.hpp) both hand one to optimizeActionSequence, so the
/// optimiser, its options and the joint-limit projection are the same for every model.
using ActionCost = std::function<double(const Eigen::MatrixXd& actions, Eigen::MatrixXd* dC_dU)>;

/// The solver's status, message and costs, and the actions they describe.
struct ActionSequenceResult : optim::SolverResult {
  Eigen::MatrixXd actions;  ///< nq × T, the last accepted iterate
};

/// Minimises `cost` over the actions from θ_0 (commanded trajectory θ_t = θ_0 + Σ_{s<t} u_s),
/// starting from `initial_actions` (or u = 0). With options.respect_limits every iterate is
/// projected so that the commanded trajectory stays within [lower, upper] (the limits, with
/// options.limit_margin already applied by the caller); θ_0 outside them is a ValueError.
inline ActionSequenceResult optimizeActionSequence(const ActionCost& cost, const Eigen::VectorXd& theta0,
                                                   const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                                   int horizon, const ActionOptimizationOptions& options = {},
                                                   const Eigen::MatrixXd* initial_actions = nullptr,
                                                   const std::vector<std::string>& coordinate_names = {},
                                                   const char* fn = "optimizeActionSequence") {
  KINEGRAD_CHECK(static_cast<bool>(cost), ValueError, fn, ": the cost function is empty");
  KINEGRAD_CHECK(horizon >= 1, ValueError, fn, ": horizon must be >= 1, got ", horizon);
  const Eigen::Index nq = theta0.size();
  KINEGRAD_CHECK(nq >= 1, SizeError, fn, ": theta0: expected at least 1 coordinate, got 0");
  KINEGRAD_CHECK(theta0.allFinite(), ValueError, fn, ": theta0 is not finite");
  KINEGRAD_CHECK(lower.size() == nq && upper.size() == nq, SizeError, fn, ": limits: expected ", nq,
                 " entries, got ", lower.size(), " and ", upper.size());
  if (options.respect_limits)
    for (Eigen::Index i = 0; i < nq; ++i)
      KINEGRAD_CHECK(theta0[i] >= lower[i] - 1e-12 && theta0[i] <= upper[i] + 1e-12, ValueError, fn, ": theta0[", i,
                     "]",
                     (static_cast<size_t>(i) < coordinate_names.size()
                          ? " (joint '" + coordinate_names[static_cast<size_t>(i)] + "')"
                          : std::string()),
                     " = ", theta0[i], " is outside the limits [", lower[i], ", ", upper[i], "]");
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(nq, horizon);
  if (initial_actions) {
    KINEGRAD_CHECK(initial_actions->rows() == nq && initial_actions->cols() == horizon, SizeError, fn,
                   ": initial_actions: expected ", nq, "x", horizon, ", got ", initial_actions->rows(), "x",
                   initial_actions->cols());
    U = *initial_actions;
  }
  Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(U.data(), U.size());
  Eigen::MatrixXd A(nq, horizon), G(nq, horizon);
  auto f = [&](const Eigen::VectorXd& v, Eigen::VectorXd* g) {
    A = Eigen::Map<const Eigen::MatrixXd>(v.data(), nq, horizon);
    const double c = cost(A, g ? &G : nullptr);
    if (g) {
      KINEGRAD_CHECK(G.rows() == nq && G.cols() == horizon, SizeError, fn, ": the cost's gradient: expected ", nq,
                     "x", horizon, ", got ", G.rows(), "x", G.cols());
      *g = Eigen::Map<const Eigen::VectorXd>(G.data(), G.size());
    }
    return c;
  };
  optim::FirstOrderMethodOptions solver = options;
  if (options.respect_limits) {
    solver.selected().bounds.projection = [&](Eigen::VectorXd& v) {
      Eigen::Map<Eigen::MatrixXd> M(v.data(), nq, horizon);
      Eigen::MatrixXd tmp = M;
      projectActionsToLimits(lower, upper, theta0, tmp);
      M = tmp;
    };
  }
  ActionSequenceResult res;
  static_cast<optim::SolverResult&>(res) = optim::minimizeFirstOrder(f, x, solver);
  res.actions = Eigen::Map<const Eigen::MatrixXd>(x.data(), nq, horizon);
  return res;
}

/// Optimises the actions (nq × horizon) from θ_0 for `cost` under the schema's keypoint
/// model, starting from `initial_actions` (or u = 0). Non-convergence is reported in the
/// result's status.
inline ActionResult optimizeActions(const KeypointModel& km, KeypointModel::Workspace& ws, const Eigen::VectorXd& theta0,
                                    const HorizonCost& cost, int horizon, const ActionOptimizationOptions& options = {},
                                    const Eigen::MatrixXd* initial_actions = nullptr) {
  const char* fn = "optimizeActions";
  KINEGRAD_CHECK(horizon >= 1, ValueError, fn, ": horizon must be >= 1, got ", horizon);
  KINEGRAD_CHECK(theta0.size() == km.nq(), SizeError, fn, ": theta0: expected ", km.nq(), ", got ", theta0.size());
  KINEGRAD_CHECK(theta0.allFinite(), ValueError, fn, ": theta0 is not finite");
  cost.validate(km.numKeypoints(), fn);
  Eigen::VectorXd lo, hi;
  detail::limitsWithMargin(km, options.limit_margin, lo, hi);
  std::vector<std::string> names;
  for (int i = 0; i < km.nq(); ++i) names.push_back(km.model().coordinateName(i));
  const ActionCost f = [&](const Eigen::MatrixXd& U, Eigen::MatrixXd* G) {
    return rolloutCost(km, ws, theta0, U, cost, G, options.gradient);
  };
  ActionSequenceResult r = optimizeActionSequence(f, theta0, lo, hi, horizon, options, initial_actions, names, fn);
  ActionResult plan;
  static_cast<optim::SolverResult&>(plan) = std::move(static_cast<optim::SolverResult&>(r));
  plan.actions = std::move(r.actions);
  plan.predicted = rollout(km, ws, theta0, plan.actions);
  plan.final_pixel_error = detail::pixelErrors(plan.predicted.keypoints.back(), cost.goal);
  plan.max_pixel_error = plan.final_pixel_error.maxCoeff();
  return plan;
}

/// The keypoints the model predicts at configuration θ: a goal for placing
/// (e.g. from a demonstration or a random reachable configuration).
inline Eigen::Matrix3Xd goalKeypointsAt(const KeypointModel& km, const Eigen::VectorXd& theta) {
  auto ws = km.makeWorkspace();
  bool ok = true;
  const Eigen::Matrix3Xd z = km.keypoints(ws, theta, nullptr, &ok);
  KINEGRAD_CHECK(ok, ValueError, "goalKeypointsAt: a keypoint is behind the camera at this configuration");
  return z;
}

/// The planners of placeObject.
///  - LevenbergMarquardt (the default) / GaussNewton: the final-step keypoint cost depends on the
///    actions only through θ_T = θ_0 + Σ u_t, so it is solved as the least-squares problem
///    min over θ_T of Σ_k Σ_c w_c (z_kc(θ_T) − g_kc)² (+ the action term, see placeObject) by the one
///    trust-region loop (optim::minimizeTrustRegion, DenseNormalEquations, nq unknowns, the
///    analytic keypoint Jacobian), with θ_T in the box [lower + margin, upper − margin] (projected
///    LM: every trial θ_T is clamped into the box). The plan moves in T equal steps
///    u_t = (θ_T − θ_0)/T, so the whole trajectory stays in the (convex) box.
///  - FirstOrder: the paper's planner, optimizeActions over all nq·T actions with
///    options.optimization (gradient descent from u = 0 by default, or Adam).
enum class PlacingPlanner { LevenbergMarquardt, GaussNewton, FirstOrder };

inline const char* toString(PlacingPlanner p) {
  switch (p) {
    case PlacingPlanner::LevenbergMarquardt: return "levenberg-marquardt";
    case PlacingPlanner::GaussNewton: return "gauss-newton";
    case PlacingPlanner::FirstOrder: return "first-order";
  }
  return "unknown";
}

struct PlacingOptions {
  int horizon = 10;                       ///< T
  bool use_depth = false;                 ///< also match the goal depth
  double depth_weight = 1e4;              ///< px² per m² when use_depth (1 cm ~ 1 px)
  bool all_steps = false;                 ///< cost at every step (FirstOrder only; default: the final step, as in the paper)
  double action_weight = 0;
  PlacingPlanner planner = PlacingPlanner::LevenbergMarquardt;
  /// The plan is converged exactly when the RMSE over the keypoints of the final predicted
  /// pixel error, sqrt(mean_k |(u, v)_T,k − goal_k|²), is <= tolerance_px (status
  /// CostBelowThreshold); otherwise its status is ToleranceNotMet (or the solver's failure).
  double tolerance_px = 0.1;
  /// Restarts (planWithRestarts) from seeded random actions while the best plan's max
  /// pixel error is above tolerance_px; restarts.replan_px is replaced by tolerance_px.
  PlanRestartOptions restarts = defaultRestarts();
  ActionOptimizationOptions optimization;              ///< FirstOrder; also its limit_margin for every planner
  optim::LeastSquaresOptions least_squares = defaultLeastSquares();  ///< LevenbergMarquardt / GaussNewton

  static PlanRestartOptions defaultRestarts() {
    PlanRestartOptions r;
    r.max_restarts = 8;
    r.max_total_angle = 1.0;
    return r;
  }
  static optim::LeastSquaresOptions defaultLeastSquares() {
    optim::LeastSquaresOptions o;
    o.max_iterations = 100;
    o.gradient_tolerance = 1e-10;   // px² per rad
    o.parameter_tolerance = 1e-12;
    o.function_tolerance = 1e-12;
    o.cost_threshold = 1e-12;       // px² (½ Σ r²): far below any pixel tolerance
    return o;
  }
};

namespace detail {

/// RMSE over the keypoints of per-keypoint pixel errors.
inline double pixelRmse(const Eigen::VectorXd& e) {
  return e.size() ? std::sqrt(e.squaredNorm() / static_cast<double>(e.size())) : 0.0;
}

}  // namespace detail

/// Residuals r(θ_T) of the final-step placing cost, ½|r|² = Σ_k Σ_c w_c (z_kc − g_kc)² + λ_u Σ_t |u_t|²
/// with u_t = (θ_T − θ_0)/T (so λ_u Σ_t |u_t|² = (λ_u/T) |θ_T − θ_0|²), and their Jacobian.
/// Rows: 3 per keypoint (c = u, v, depth; weight-0 coordinates give 0 rows), then nq action rows
/// when λ_u > 0. A keypoint behind the camera: false when the Jacobian is asked for (the solver
/// reports NonFiniteCost), otherwise residuals of 1e8 px, so such a trial step is rejected.
class FinalStepResiduals {
 public:
  FinalStepResiduals(const KeypointModel& km, KeypointModel::Workspace& ws, const Eigen::VectorXd& theta0,
                     const HorizonCost& cost, int horizon)
      : km_(km), ws_(ws), theta0_(theta0), cost_(cost), horizon_(horizon) {}

  int numResiduals() const {
    int coords = 0;
    for (int c = 0; c < 3; ++c) coords += cost_.weights[c] != 0;
    return coords * km_.numKeypoints() + (cost_.action_weight > 0 ? km_.nq() : 0);
  }

  bool operator()(const Eigen::VectorXd& theta_T, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    bool in_front = true;
    const Eigen::Matrix3Xd z = km_.keypoints(ws_, theta_T, J ? &J_z_ : nullptr, &in_front);
    const int m = numResiduals(), nq = km_.nq();
    r.resize(m);
    if (J) J->resize(m, nq);
    if (!in_front) {
      if (J) return false;
      r.setConstant(1e8);
      return true;
    }
    int row = 0;
    for (int k = 0; k < km_.numKeypoints(); ++k)
      for (int c = 0; c < 3; ++c) {
        if (cost_.weights[c] == 0) continue;
        const double s = std::sqrt(2 * cost_.weights[c]);
        r[row] = s * (z(c, k) - cost_.goal(c, k));
        if (J) J->row(row) = s * J_z_.row(3 * k + c);
        ++row;
      }
    if (cost_.action_weight > 0) {
      const double s = std::sqrt(2 * cost_.action_weight / horizon_);
      r.tail(nq) = s * (theta_T - theta0_);
      if (J) J->bottomRows(nq) = s * Eigen::MatrixXd::Identity(nq, nq);
    }
    return true;
  }

 private:
  const KeypointModel& km_;
  KeypointModel::Workspace& ws_;
  const Eigen::VectorXd& theta0_;
  const HorizonCost& cost_;
  int horizon_;
  Eigen::MatrixXd J_z_;
};

/// The LevenbergMarquardt / GaussNewton placing plan from θ_0 (see PlacingPlanner), starting
/// from θ_T = θ_0 + Σ initial_actions (clamped into the limits; nullptr: θ_T = θ_0). The
/// status is the least-squares solver's; placeObject then applies the pixel tolerance.
inline ActionResult placeFinalStateLeastSquares(const KeypointModel& km, KeypointModel::Workspace& ws,
                                                const Eigen::VectorXd& theta0, const HorizonCost& cost, int horizon,
                                                const PlacingOptions& options,
                                                const Eigen::MatrixXd* initial_actions = nullptr) {
  const char* fn = "placeObject";
  KINEGRAD_CHECK(horizon >= 1, ValueError, fn, ": horizon must be >= 1, got ", horizon);
  KINEGRAD_CHECK(theta0.size() == km.nq(), SizeError, fn, ": theta0: expected ", km.nq(), ", got ", theta0.size());
  KINEGRAD_CHECK(theta0.allFinite(), ValueError, fn, ": theta0 is not finite");
  KINEGRAD_CHECK(!cost.all_steps && cost.limit_weight == 0, ValueError, fn,
                 ": the least-squares planners solve the final-step cost only; use planner = FirstOrder for "
                 "all_steps or a soft limit penalty");
  cost.validate(km.numKeypoints(), fn);
  optim::LeastSquaresOptions lso = options.least_squares;
  lso.method = options.planner == PlacingPlanner::GaussNewton ? optim::LeastSquaresMethod::GaussNewton
                                                             : optim::LeastSquaresMethod::LevenbergMarquardt;
  detail::limitsWithMargin(km, options.optimization.limit_margin, lso.lower, lso.upper);
  for (int i = 0; i < km.nq(); ++i)
    KINEGRAD_CHECK(theta0[i] >= lso.lower[i] - 1e-12 && theta0[i] <= lso.upper[i] + 1e-12, ValueError, fn,
                   ": theta0[", i, "] (joint '", km.model().coordinateName(i), "') = ", theta0[i],
                   " is outside the limits [", lso.lower[i], ", ", lso.upper[i], "]");
  Eigen::VectorXd theta_T = theta0;
  if (initial_actions) {
    KINEGRAD_CHECK(initial_actions->rows() == km.nq() && initial_actions->cols() == horizon, SizeError, fn,
                   ": initial_actions: expected ", km.nq(), "x", horizon, ", got ", initial_actions->rows(), "x",
                   initial_actions->cols());
    theta_T += initial_actions->rowwise().sum();
  }
  FinalStepResiduals residuals(km, ws, theta0, cost, horizon);
  KINEGRAD_CHECK(options.planner != PlacingPlanner::GaussNewton || residuals.numResiduals() >= km.nq(), ValueError,
                 fn, ": Gauss-Newton needs at least nq = ", km.nq(), " residuals, the goal gives ",
                 residuals.numResiduals(), " (", km.numKeypoints(),
                 " keypoints); use LevenbergMarquardt, or use_depth / more keypoints");
  ActionResult plan;
  optim::detail::DenseNormalEquations<FinalStepResiduals> system(residuals, km.nq(), lso);
  optim::minimizeTrustRegion(system, theta_T, lso, plan);
  if (detail::wrapContinuousTurns(km.model(), theta0, theta_T)) {
    // Same keypoints, a smaller action term: the cost of the wrapped plan.
    Eigen::VectorXd r;
    if (residuals(theta_T, r, nullptr)) plan.final_cost = 0.5 * r.squaredNorm();
  }
  // ½|r|² is the HorizonCost (see FinalStepResiduals): final_cost and initial_cost are on its scale,
  // except that initial_cost is at the solver's start (θ_T = θ_0 + Σ initial_actions).
  plan.actions = ((theta_T - theta0) / horizon).replicate(1, horizon);
  plan.predicted = rollout(km, ws, theta0, plan.actions);
  plan.final_pixel_error = detail::pixelErrors(plan.predicted.keypoints.back(), cost.goal);
  plan.max_pixel_error = plan.predicted.all_in_front ? plan.final_pixel_error.maxCoeff()
                                                     : std::numeric_limits<double>::infinity();
  return plan;
}

/// The placing task: move the held object so that its keypoints reach `goal`
/// (3×K; from a goal image's detected keypoints, or goalKeypointsAt). Plans with
/// options.planner (Levenberg-Marquardt on the final state by default; FirstOrder: the
/// paper's gradient descent), restarted from seeded random actions while the error stays
/// above tolerance_px, keeping the lowest-cost plan. Returns the actions, the predicted
/// trajectory and the final predicted pixel error; status CostBelowThreshold (converged)
/// exactly when the keypoint RMSE is <= options.tolerance_px, else ToleranceNotMet (or the
/// solver's failure status, e.g. NonFiniteCost), with the message saying which.
inline ActionResult placeObject(const KeypointModel& km, const Eigen::VectorXd& theta0, const Eigen::Matrix3Xd& goal,
                                const PlacingOptions& options = {}) {
  KINEGRAD_CHECK(options.tolerance_px >= 0 && std::isfinite(options.tolerance_px), ValueError,
                 "placeObject: tolerance_px must be finite and >= 0, got ", options.tolerance_px);
  HorizonCost cost;
  cost.goal = goal;
  cost.weights = Eigen::Vector3d(1, 1, options.use_depth ? options.depth_weight : 0);
  cost.all_steps = options.all_steps;
  cost.action_weight = options.action_weight;
  auto ws = km.makeWorkspace();
  PlanRestartOptions ro = options.restarts;
  ro.replan_px = options.tolerance_px;
  int restarts = 0;
  ActionResult plan = planWithRestarts(
      [&](const Eigen::MatrixXd* init) {
        return options.planner == PlacingPlanner::FirstOrder
                   ? optimizeActions(km, ws, theta0, cost, options.horizon, options.optimization, init)
                   : placeFinalStateLeastSquares(km, ws, theta0, cost, options.horizon, options, init);
      },
      km.nq(), options.horizon, ro, &restarts);
  const double rmse = plan.predicted.all_in_front ? detail::pixelRmse(plan.final_pixel_error)
                                                  : std::numeric_limits<double>::infinity();
  const std::string solver = std::string(toString(options.planner)) + " (" + optim::toString(plan.status) + ": " +
                             plan.message + ")";
  const std::string tries = ", " + std::to_string(restarts) + " restart" + (restarts == 1 ? "" : "s");
  if (rmse <= options.tolerance_px) {
    plan.status = optim::Status::CostBelowThreshold;
    plan.message = "keypoint RMSE " + std::to_string(rmse) + " px <= tolerance_px " +
                   std::to_string(options.tolerance_px) + tries + "; " + solver;
  } else {
    const bool failed = plan.status == optim::Status::NonFiniteCost || plan.status == optim::Status::NonFiniteGradient ||
                        plan.status == optim::Status::LinearSolverFailed;
    if (!failed) plan.status = optim::Status::ToleranceNotMet;
    plan.message = "keypoint RMSE " + std::to_string(rmse) + " px > tolerance_px " +
                   std::to_string(options.tolerance_px) + tries + "; " + solver;
  }
  return plan;
}

/// Executes the actions on the "world" without feedback (the paper's
/// feedforward execution). step(θ, u) returns the measured next configuration.
using StepFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd& theta, const Eigen::VectorXd& action)>;

inline std::vector<Eigen::VectorXd> executeFeedforward(const Eigen::VectorXd& theta0, const Eigen::MatrixXd& actions,
                                                       const StepFunction& step) {
  KINEGRAD_CHECK(static_cast<bool>(step), ValueError, "executeFeedforward: the step function is empty");
  std::vector<Eigen::VectorXd> states{theta0};
  for (Eigen::Index t = 0; t < actions.cols(); ++t) states.push_back(step(states.back(), actions.col(t)));
  return states;
}

struct MpcOptions {
  int horizon = 10;             ///< planning horizon T
  bool shrink_horizon = true;   ///< plan over max(1, T − step) steps, so the goal is due at step T
  int max_steps = 40;           ///< executed steps at most
  double tolerance_px = 0.5;    ///< converged when every keypoint predicted at the measured state is this close
  bool warm_start = true;       ///< start each plan from the previous one, shifted by a step
  ActionOptimizationOptions optimization;
};

/// status: CostBelowThreshold when every keypoint came within tolerance_px, else MaxIterations.
struct MpcResult {
  optim::Status status = optim::Status::MaxIterations;
  std::string message;
  std::vector<Eigen::VectorXd> states;   ///< measured θ_0 … θ_n
  std::vector<Eigen::VectorXd> actions;  ///< applied u_0 … u_{n−1}
  Eigen::VectorXd final_pixel_error;     ///< per keypoint, predicted at the last measured state
  double max_pixel_error = 0;
  int steps = 0;

  bool converged() const { return optim::isConverged(status); }
};

/// Receding-horizon control: plan from the measured state, apply the first
/// action through `step` (which may inject noise), repeat.
inline MpcResult runMpc(const KeypointModel& km, const Eigen::VectorXd& theta0, const HorizonCost& cost,
                        const StepFunction& step, const MpcOptions& options = {}) {
  KINEGRAD_CHECK(static_cast<bool>(step), ValueError, "runMpc: the step function is empty");
  KINEGRAD_CHECK(options.horizon >= 1 && options.max_steps >= 0, ValueError,
                 "runMpc: horizon must be >= 1 and max_steps >= 0, got ", options.horizon, ", ", options.max_steps);
  cost.validate(km.numKeypoints(), "runMpc");
  auto ws = km.makeWorkspace();
  MpcResult res;
  res.states.push_back(theta0);
  Eigen::MatrixXd warm;
  auto measure = [&](const Eigen::VectorXd& theta) {
    bool ok = true;
    const Eigen::Matrix3Xd z = km.keypoints(ws, theta, nullptr, &ok);
    res.final_pixel_error = detail::pixelErrors(z, cost.goal);
    res.max_pixel_error = ok ? res.final_pixel_error.maxCoeff() : std::numeric_limits<double>::infinity();
  };
  measure(theta0);
  for (int i = 0; i < options.max_steps; ++i) {
    if (res.max_pixel_error <= options.tolerance_px) break;
    const int T = options.shrink_horizon ? std::max(1, options.horizon - i) : options.horizon;
    const Eigen::VectorXd& theta = res.states.back();
    Eigen::MatrixXd init;
    if (options.warm_start && warm.cols() > 0) {
      // Drop the executed action, pad with zeros.
      init = Eigen::MatrixXd::Zero(km.nq(), T);
      const int keep = std::min<int>(T, static_cast<int>(warm.cols()) - 1);
      if (keep > 0) init.leftCols(keep) = warm.middleCols(1, keep);
    }
    const ActionResult plan =
        optimizeActions(km, ws, theta, cost, T, options.optimization, init.cols() ? &init : nullptr);
    warm = plan.actions;
    const Eigen::VectorXd u = plan.actions.col(0);
    res.actions.push_back(u);
    res.states.push_back(step(theta, u));
    KINEGRAD_CHECK(res.states.back().size() == km.nq() && res.states.back().allFinite(), ValueError,
                   "runMpc: the step function returned a state of size ", res.states.back().size(),
                   " (expected ", km.nq(), ") or with NaN");
    ++res.steps;
    measure(res.states.back());
  }
  res.status = res.max_pixel_error <= options.tolerance_px ? optim::Status::CostBelowThreshold
                                                          : optim::Status::MaxIterations;
  res.message = res.converged() ? "converged after " + std::to_string(res.steps) + " steps"
                              : "not converged after " + std::to_string(res.steps) + " steps (max error " +
                                    std::to_string(res.max_pixel_error) + " px)";
  return res;
}

}  // namespace control
}  // namespace kinegrad
