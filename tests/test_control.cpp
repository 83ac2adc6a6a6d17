// Control: rollout, horizon cost gradients (structured dual, structured
// analytic, naive dual, finite differences), action optimisation with joint
// limits, the placing task and the MPC loop under execution noise.

#include <catch2/catch.hpp>

#include <random>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/control/rollout.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "support/gradient_check.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"

using namespace kinegrad;
using namespace kinegrad::control;

namespace {

Eigen::MatrixXd finiteDifferenceGradient(const KeypointModel& km, KeypointModel::Workspace& ws,
                                         const Eigen::VectorXd& theta0, const Eigen::MatrixXd& U,
                                         const HorizonCost& cost) {
  Eigen::MatrixXd G(U.rows(), U.cols());
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < U.size(); ++i) {
    Eigen::MatrixXd up = U, um = U;
    up.data()[i] += h;
    um.data()[i] -= h;
    G.data()[i] = (rolloutCost(km, ws, theta0, up, cost) - rolloutCost(km, ws, theta0, um, cost)) / (2 * h);
  }
  return G;
}

// A 3-DoF arm (not 7, so the dynamic-lane path runs).
Model<double> threeDofArm() {
  ModelBuilder<double> b("arm3");
  b.addLink("base").addLink("l1").addLink("l2").addLink("tool");
  b.addJoint("j1", JointType::Revolute, "base", "l1", RigidTransform<double>::fromTranslation({0, 0, 0.3}),
             Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("j2", JointType::Revolute, "l1", "l2", RigidTransform<double>::fromTranslation({0, 0, 0.4}),
             Eigen::Vector3d::UnitY(), -2, 2);
  b.addJoint("j3", JointType::Revolute, "l2", "tool", RigidTransform<double>::fromTranslation({0.4, 0, 0}),
             Eigen::Vector3d::UnitY(), -2, 2);
  return b.build();
}

}  // namespace

TEST_CASE("rollout follows s_{t+1} = [theta_t + u_t, h(theta_t + u_t)]", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  auto ws = km.makeWorkspace();
  KGTEST_SEEDED_RNG_FROM(rng, 3);
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  const Eigen::MatrixXd U = kgtest::uniformMatrix(rng, 7, 5, -0.05, 0.05);
  const Rollout r = rollout(km, ws, theta0, U);
  REQUIRE(r.horizon() == 5);
  CHECK(r.all_in_front);
  Eigen::VectorXd theta = theta0;
  for (int t = 0; t < 5; ++t) {
    theta += U.col(t);
    CHECK((r.theta.col(t + 1) - theta).norm() < 1e-14);
    CHECK((r.keypoints[t + 1] - goalKeypointsAt(km, theta)).norm() < 1e-12);
  }
  // Keypoint Jacobian of the model vs five-point differences.
  Eigen::MatrixXd J;
  km.keypoints(ws, theta0, &J);
  auto keypoints = [&](const Eigen::VectorXd& q) {
    const Eigen::Matrix3Xd z = km.keypoints(ws, q);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(z.data(), z.size()));
  };
  kgtest::GradientCheckOptions fd;
  fd.abs_tol = 1e-8;  // they agree to ~1e-10 px/rad (entries up to ~400): a 100× margin
  fd.rel_tol = 0.0;
  KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(keypoints, theta0, J, fd));
}

TEST_CASE("rollout gradients: structured dual = naive dual = analytic = finite differences", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  auto ws = km.makeWorkspace();
  KGTEST_SEEDED_RNG_FROM(rng, 2024);
  std::normal_distribution<double> n01;
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  const int T = 10;
  Eigen::MatrixXd U(7, T);
  for (int i = 0; i < U.size(); ++i) U.data()[i] = 0.03 * n01(rng);
  HorizonCost cost;
  cost.goal = goalKeypointsAt(km, kgtest::randomNear(theta0, 0.4, rng));
  for (int variant = 0; variant < 4; ++variant) {
    cost.all_steps = variant % 2 == 1;
    cost.weights = Eigen::Vector3d(1, 1, variant >= 2 ? 1e4 : 0);
    cost.action_weight = variant >= 2 ? 50.0 : 0.0;
    cost.limit_weight = variant >= 2 ? 1e3 : 0.0;
    cost.limit_margin = variant >= 2 ? 1.0 : 0.0;  // wide margin so that the penalty is active
    INFO("variant " << variant);
    Eigen::MatrixXd g_dual, g_naive, g_analytic;
    const double c_dual = rolloutCost(km, ws, theta0, U, cost, &g_dual, RolloutGradient::StructuredDual);
    const double c_naive = rolloutCost(km, ws, theta0, U, cost, &g_naive, RolloutGradient::NaiveDual);
    const double c_an = rolloutCost(km, ws, theta0, U, cost, &g_analytic, RolloutGradient::StructuredAnalytic);
    const double c_plain = rolloutCost(km, ws, theta0, U, cost);
    CHECK(c_dual == Approx(c_plain).epsilon(1e-13));
    CHECK(c_naive == Approx(c_plain).epsilon(1e-13));
    CHECK(c_an == Approx(c_plain).epsilon(1e-13));
    const double scale = g_dual.cwiseAbs().maxCoeff();
    INFO("max |dC/du| " << scale);
    CHECK((g_dual - g_naive).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    CHECK((g_dual - g_analytic).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    const Eigen::MatrixXd g_fd = finiteDifferenceGradient(km, ws, theta0, U, cost);
    CHECK((g_dual - g_fd).cwiseAbs().maxCoeff() <= 1e-8 * scale);
    if (!cost.all_steps && cost.action_weight == 0 && cost.limit_weight == 0)
      for (int t = 1; t < T; ++t) CHECK((g_dual.col(t) - g_dual.col(0)).norm() < 1e-12 * scale);
  }
}

TEST_CASE("the dynamic-lane path (nq != 7) matches the naive dual and finite differences", "[control]") {
  schema::VirtualLinks l;
  l.parent_link = "tool";
  l.phi.resize(3, 2);
  l.phi.col(0) << 0.1, 0.0, 0.0;
  l.phi.col(1) << 0.0, 0.05, 0.05;
  const KeypointModel km(threeDofArm(), kgtest::iiwaCamera(), l);
  REQUIRE_FALSE(km.hasFastPath());
  auto ws = km.makeWorkspace();
  Eigen::VectorXd theta0(3);
  theta0 << 0.2, 0.3, -0.4;
  Eigen::MatrixXd U = Eigen::MatrixXd::Constant(3, 4, 0.05);
  HorizonCost cost;
  cost.goal = goalKeypointsAt(km, Eigen::Vector3d(0.5, 0.1, 0.2));
  cost.all_steps = true;
  cost.action_weight = 3;
  Eigen::MatrixXd g_dual, g_naive;
  rolloutCost(km, ws, theta0, U, cost, &g_dual);
  rolloutCost(km, ws, theta0, U, cost, &g_naive, RolloutGradient::NaiveDual);
  const double scale = g_dual.cwiseAbs().maxCoeff();
  CHECK((g_dual - g_naive).cwiseAbs().maxCoeff() <= 1e-10 * scale);
  CHECK((g_dual - finiteDifferenceGradient(km, ws, theta0, U, cost)).cwiseAbs().maxCoeff() <= 1e-8 * scale);
}

TEST_CASE("placing, first-order planners: a reachable goal on the iiwa is reached to < 0.5 px within the joint limits",
          "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  const Eigen::VectorXd lo = km.model().lowerLimits(), hi = km.model().upperLimits();
  // Every seed is run and reported. From u = 0 and without restarts (the paper's method) a
  // first-order planner can stall in a local minimum (docs/schema_and_control.md); measured at
  // these seeds: GD reaches 5 of 6 goals to < 1e-4 px (seed 2 stalls at 1.8 px), Adam 5 of 6 to
  // < 0.002 px (seed 5 stalls at 4.9 px). Asserted: the status says converged exactly when the
  // RMSE is within tolerance_px, each optimiser reaches at least 5 of the 6, and every goal is
  // reached by one of the two.
  int reached_gd = 0, reached_adam = 0, reached_any = 0;
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    KGTEST_SEEDED_RNG_FROM(rng, seed);
    const Eigen::VectorXd theta_goal = kgtest::randomNear(theta0, 0.3, rng);
    const Eigen::Matrix3Xd goal = goalKeypointsAt(km, theta_goal);
    bool reached = false;
    for (auto optimizer : {optim::FirstOrderMethod::GradientDescent, optim::FirstOrderMethod::Adam}) {
      PlacingOptions o;
      o.planner = PlacingPlanner::FirstOrder;
      o.restarts.max_restarts = 0;
      o.tolerance_px = 0.5;
      o.optimization.method = optimizer;
      const ActionResult plan = placeObject(km, theta0, goal, o);
      const bool adam = optimizer == optim::FirstOrderMethod::Adam;
      const double rmse = std::sqrt(plan.final_pixel_error.squaredNorm() / 3);
      INFO("seed " << seed << ", " << (adam ? "Adam: " : "GD: ") << plan.message << " after " << plan.iterations
                   << ", error " << plan.max_pixel_error << " px, RMSE " << rmse << " px");
      // The status is the truth: converged exactly when the keypoint RMSE is within tolerance_px.
      CHECK(plan.converged() == (rmse <= 0.5));
      if (plan.converged()) CHECK(plan.status == optim::Status::CostBelowThreshold);
      if (plan.max_pixel_error < 0.5) {
        reached = true;
        ++(adam ? reached_adam : reached_gd);
      }
      CHECK(plan.final_pixel_error.size() == 3);
      CHECK(plan.actions.cols() == 10);
      for (int t = 0; t <= 10; ++t) {
        CHECK((plan.predicted.theta.col(t).array() >= lo.array()).all());
        CHECK((plan.predicted.theta.col(t).array() <= hi.array()).all());
      }
    }
    reached_any += reached;
  }
  CHECK(reached_gd >= 5);
  CHECK(reached_adam >= 5);
  CHECK(reached_any == 6);
}

TEST_CASE("placing with a goal beyond the joint limits never violates them", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  Eigen::VectorXd theta_goal = theta0;
  theta_goal[3] = km.model().lowerLimits()[3] - 0.3;  // elbow past its limit
  theta_goal[1] = km.model().upperLimits()[1] - 0.05;
  const Eigen::Matrix3Xd goal = goalKeypointsAt(km, theta_goal);
  for (auto planner : {PlacingPlanner::LevenbergMarquardt, PlacingPlanner::FirstOrder}) {
    INFO(toString(planner));
    PlacingOptions o;
    o.planner = planner;
    o.optimization.limit_margin = 0.01;
    o.optimization.gradient_descent.max_iterations = 300;
    if (planner == PlacingPlanner::FirstOrder) o.restarts.max_restarts = 1;
    const ActionResult plan = placeObject(km, theta0, goal, o);
    INFO(plan.message);
    const Eigen::VectorXd lo = km.model().lowerLimits().array() + 0.01, hi = km.model().upperLimits().array() - 0.01;
    for (int t = 0; t <= plan.predicted.horizon(); ++t) {
      CHECK((plan.predicted.theta.col(t).array() >= lo.array() - 1e-12).all());
      CHECK((plan.predicted.theta.col(t).array() <= hi.array() + 1e-12).all());
    }
    // Progress against the starting error (keypoints at theta0 against the goal, ~139 px).
    const double initial_error = (goalKeypointsAt(km, theta0) - goal).topRows<2>().colwise().norm().maxCoeff();
    INFO("initial error " << initial_error << " px, final " << plan.max_pixel_error << " px");
    CHECK(initial_error > 100.0);
    CHECK(plan.max_pixel_error < 0.15 * initial_error);
    CHECK(std::isfinite(plan.final_cost));
    CHECK(plan.final_cost < plan.initial_cost);
    // The status is the truth: converged exactly when the final keypoints are within tolerance.
    auto ws = km.makeWorkspace();
    const Eigen::Matrix3Xd z = km.keypoints(ws, theta0 + plan.actions.rowwise().sum());
    const double rmse = std::sqrt((z.topRows<2>() - goal.topRows<2>()).colwise().squaredNorm().sum() / 3);
    CHECK(plan.converged() == (rmse <= 0.1));
    CHECK(plan.status == (rmse <= 0.1 ? optim::Status::CostBelowThreshold : optim::Status::ToleranceNotMet));
    // The goal is nevertheless reachable within the limits by another arm configuration: LM with
    // restarts finds one, 300 GD steps from u = 0 (and one restart) do not.
    if (planner == PlacingPlanner::LevenbergMarquardt) CHECK(rmse <= 1e-3);
    if (planner == PlacingPlanner::FirstOrder) CHECK(rmse > 1.0);
  }
}

TEST_CASE("least-squares placing: residuals are the horizon cost, their Jacobian matches finite differences",
          "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  auto ws = km.makeWorkspace();
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  KGTEST_SEEDED_RNG_FROM(rng, 41);
  HorizonCost cost;
  cost.goal = goalKeypointsAt(km, kgtest::randomNear(theta0, 0.4, rng));
  cost.weights = Eigen::Vector3d(1, 1, 1e4);  // every row kind: u, v, depth ...
  cost.action_weight = 30;                    // ... and the action rows
  const int T = 5;
  FinalStepResiduals residuals(km, ws, theta0, cost, T);
  REQUIRE(residuals.numResiduals() == 3 * 3 + 7);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd theta_T = kgtest::randomNear(theta0, 0.3, rng);
    Eigen::VectorXd r;
    Eigen::MatrixXd J;
    REQUIRE(residuals(theta_T, r, &J));
    // ½|r|² is rolloutCost of T equal steps to θ_T (an independent evaluation of the cost).
    const Eigen::MatrixXd U = ((theta_T - theta0) / T).replicate(1, T);
    const double c = rolloutCost(km, ws, theta0, U, cost);
    CHECK(std::abs(0.5 * r.squaredNorm() - c) <= 1e-9 * c);
    auto f = [&](const Eigen::VectorXd& q) {
      Eigen::VectorXd rq;
      residuals(q, rq, nullptr);
      return rq;
    };
    kgtest::GradientCheckOptions fd;
    fd.abs_tol = 1e-5;  // entries up to ~1e3 (depth rows: 100 px/m · m/rad); five-point error ~1e-8
    fd.rel_tol = 1e-7;
    KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(f, theta_T, J, fd));
  }
}

TEST_CASE("placing, default planner: seeded reachable goals are all reached, and the status says so", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  const Eigen::VectorXd lo = km.model().lowerLimits(), hi = km.model().upperLimits();
  REQUIRE(PlacingOptions().planner == PlacingPlanner::LevenbergMarquardt);
  auto ws = km.makeWorkspace();
  int goals = 0;
  // Seeds 2 and 5 are the goals where a first-order planner from u = 0 stalls.
  for (unsigned seed = 1; seed <= 8; ++seed) {
    KGTEST_SEEDED_RNG_FROM(rng, seed);
    const Eigen::VectorXd theta_goal = kgtest::randomNear(theta0, 0.6, rng).cwiseMax(lo).cwiseMin(hi);
    const Eigen::Matrix3Xd goal = goalKeypointsAt(km, theta_goal);
    const ActionResult plan = placeObject(km, theta0, goal);
    INFO("seed " << seed << ": " << plan.message);
    ++goals;
    CHECK(plan.converged());
    CHECK(plan.status == optim::Status::CostBelowThreshold);
    REQUIRE(plan.actions.rows() == 7);
    REQUIRE(plan.actions.cols() == 10);
    // Independently: where the actions end, by forward kinematics and projection.
    const Eigen::VectorXd theta_T = theta0 + plan.actions.rowwise().sum();
    const Eigen::Matrix3Xd z = km.keypoints(ws, theta_T);
    double sq = 0;
    for (int k = 0; k < 3; ++k) sq += (z.col(k).head<2>() - goal.col(k).head<2>()).squaredNorm();
    CHECK(std::sqrt(sq / 3) <= 0.1);
    CHECK(std::sqrt(sq / 3) <= 1e-3);  // LM converges far below the tolerance
    Eigen::VectorXd theta = theta0;
    for (int t = 0; t < 10; ++t) {
      theta += plan.actions.col(t);
      CHECK((theta.array() >= lo.array() - 1e-12).all());
      CHECK((theta.array() <= hi.array() + 1e-12).all());
    }
  }
  CHECK(goals == 8);
}

TEST_CASE("placing: converged exactly when the keypoint RMSE is within tolerance_px", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  // Outside the workspace: the goal keypoints 3000 px right of where the object can be seen.
  Eigen::Matrix3Xd far = goalKeypointsAt(km, theta0);
  far.row(0).array() += 3000;
  PlacingOptions o;
  o.restarts.max_restarts = 2;
  const ActionResult plan = placeObject(km, theta0, far, o);
  INFO(plan.message);
  CHECK_FALSE(plan.converged());
  CHECK(plan.status == optim::Status::ToleranceNotMet);
  const double rmse = std::sqrt(plan.final_pixel_error.squaredNorm() / 3);
  CHECK(rmse > 100);
  // The same plan judged against a tolerance just above / below its RMSE.
  o.tolerance_px = rmse * 1.001;
  const ActionResult loose = placeObject(km, theta0, far, o);
  CHECK(loose.converged());
  CHECK(loose.status == optim::Status::CostBelowThreshold);
  CHECK(std::abs(std::sqrt(loose.final_pixel_error.squaredNorm() / 3) - rmse) <= 1e-6 * rmse);
  o.tolerance_px = rmse * 0.999;
  CHECK_FALSE(placeObject(km, theta0, far, o).converged());
  // A goal at the start is converged at once, with zero actions.
  const ActionResult here = placeObject(km, theta0, goalKeypointsAt(km, theta0));
  CHECK(here.converged());
  CHECK(here.actions.cwiseAbs().maxCoeff() <= 1e-12);
  // The least-squares planners solve the final-step cost only.
  PlacingOptions all;
  all.all_steps = true;
  CHECK_THROWS_AS(placeObject(km, theta0, far, all), ValueError);
  all.planner = PlacingPlanner::FirstOrder;
  all.restarts.max_restarts = 0;
  all.optimization.gradient_descent.max_iterations = 5;
  CHECK_NOTHROW(placeObject(km, theta0, far, all));
  // Gauss-Newton needs at least nq residuals: 3 keypoints give 6 (u, v) < 7 joints. And on the
  // redundant iiwa the keypoints fix only the 6-DoF hand pose: the Jacobian has rank <= 6 < 7,
  // so it needs the action rows (action_weight > 0) to be solvable.
  PlacingOptions gn;
  gn.planner = PlacingPlanner::GaussNewton;
  CHECK_THROWS_AS(placeObject(km, theta0, far, gn), ValueError);
  gn.action_weight = 1e-4;
  const Eigen::Matrix3Xd near_goal = goalKeypointsAt(km, theta0 + Eigen::VectorXd::Constant(7, 0.05));
  const ActionResult gn_plan = placeObject(km, theta0, near_goal, gn);
  INFO(gn_plan.message);
  CHECK(gn_plan.converged());
  CHECK(gn_plan.max_pixel_error <= 1e-3);
  PlacingOptions bad_tol;
  bad_tol.tolerance_px = -1;
  CHECK_THROWS_AS(placeObject(km, theta0, far, bad_tol), ValueError);
}

TEST_CASE("MPC replans from the measured state and converges under execution noise", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  KGTEST_SEEDED_RNG_FROM(rng, 314);
  const Eigen::Matrix3Xd goal = goalKeypointsAt(km, kgtest::randomNear(theta0, 0.3, rng));
  HorizonCost cost;
  cost.goal = goal;
  // Execution: each joint moves 70–130 % of the command, plus 1e-4 rad jitter.
  KGTEST_SEEDED_RNG_FROM(noise_rng, 315);
  auto noisyStep = [&](const Eigen::VectorXd& theta, const Eigen::VectorXd& u) {
    std::uniform_real_distribution<double> gain(0.7, 1.3);
    std::normal_distribution<double> jitter(0.0, 1e-4);
    Eigen::VectorXd next = theta;
    for (int i = 0; i < theta.size(); ++i) next[i] += gain(noise_rng) * u[i] + jitter(noise_rng);
    return next;
  };
  // Feedforward: the plan reaches the goal in prediction, execution misses it.
  PlacingOptions po;
  const ActionResult plan = placeObject(km, theta0, goal, po);
  REQUIRE(plan.max_pixel_error < 0.5);
  const auto executed = executeFeedforward(theta0, plan.actions, noisyStep);
  REQUIRE(executed.size() == 11u);
  auto ws = km.makeWorkspace();
  const Eigen::Matrix3Xd z_ff = km.keypoints(ws, executed.back());
  double ff_error = 0;
  for (int k = 0; k < 3; ++k) ff_error = std::max(ff_error, (z_ff.col(k).head<2>() - goal.col(k).head<2>()).norm());
  MpcOptions mo;
  mo.horizon = 10;
  mo.max_steps = 30;
  const MpcResult mpc = runMpc(km, theta0, cost, noisyStep, mo);
  INFO("feedforward error " << ff_error << " px; MPC: " << mpc.message);
  CHECK(mpc.converged());
  CHECK(mpc.max_pixel_error < 0.5);
  CHECK(ff_error > 1.0);
  CHECK(mpc.states.size() == static_cast<size_t>(mpc.steps + 1));
  CHECK(mpc.actions.size() == static_cast<size_t>(mpc.steps));
}

TEST_CASE("bad control input gives clear errors", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  auto ws = km.makeWorkspace();
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  HorizonCost cost;
  cost.goal = goalKeypointsAt(km, theta0);
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(7, 3);
  CHECK_THROWS_AS(rolloutCost(km, ws, Eigen::VectorXd::Zero(6), U, cost), SizeError);
  CHECK_THROWS_AS(rolloutCost(km, ws, theta0, Eigen::MatrixXd::Zero(6, 3), cost), SizeError);
  CHECK_THROWS_AS(rolloutCost(km, ws, theta0, Eigen::MatrixXd::Zero(7, 0), cost), SizeError);
  Eigen::MatrixXd U_nan = U;
  U_nan(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(rolloutCost(km, ws, theta0, U_nan, cost), ValueError);
  HorizonCost bad = cost;
  bad.goal = Eigen::Matrix3Xd::Zero(3, 2);
  CHECK_THROWS_AS(rolloutCost(km, ws, theta0, U, bad), SizeError);
  bad = cost;
  bad.goal(0, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(placeObject(km, theta0, bad.goal), ValueError);
  bad = cost;
  bad.goal(2, 1) = std::numeric_limits<double>::quiet_NaN();  // depth unused: fine
  CHECK_NOTHROW(rolloutCost(km, ws, theta0, U, bad));
  PlacingOptions zero_h;
  zero_h.horizon = 0;
  CHECK_THROWS_AS(placeObject(km, theta0, cost.goal, zero_h), ValueError);
  Eigen::VectorXd outside = theta0;
  outside[3] = -3.0;
  CHECK_THROWS_AS(placeObject(km, outside, cost.goal), ValueError);
  CHECK_THROWS_AS(runMpc(km, theta0, cost, StepFunction{}), ValueError);
  CHECK_THROWS_AS(KeypointModel(robots::iiwa14(), kgtest::iiwaCamera(), std::vector<std::string>{"nope"}), LookupError);
  // A keypoint pushed behind the camera: the cost is NaN and the optimiser says so.
  const PinholeCamera close = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 64, 64),
                                                    Eigen::Vector3d(0.3, 0.0, 1.0), Eigen::Vector3d(-2.0, 0.0, 1.0));
  const KeypointModel km_close(robots::iiwa14(), close, kgtest::iiwaVirtualLinks());
  auto ws2 = km_close.makeWorkspace();
  HorizonCost c2;
  c2.goal = Eigen::Matrix3Xd::Zero(3, 3);
  Eigen::MatrixXd g;
  const double c = rolloutCost(km_close, ws2, theta0, U, c2, &g);
  CHECK(std::isnan(c));
  CHECK(g.hasNaN());
  const ActionResult plan = optimizeActions(km_close, ws2, theta0, c2, 3);
  CHECK(plan.status == optim::Status::NonFiniteCost);
}
