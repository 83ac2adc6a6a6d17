// Control: action optimisation with joint limits, the placing task (first-order and
// least-squares planners, statuses, tolerance) and the MPC loop under execution noise.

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
#if defined(KINEGRAD_TEST_HAVE_URDF)
#include "kinegrad/io/urdf.hpp"
#include "support/files.hpp"
#endif

using namespace kinegrad;
using namespace kinegrad::control;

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

TEST_CASE("MPC with a shrinking horizon reaches the goal at step T under exact execution", "[control]") {
  // A final-step cost without action penalty: a plan over T steps moves 1/T of the way per step (its
  // gradient is the same for every step, so the optimiser spreads the motion evenly). With the
  // horizon shrinking to T − i the goal is due at step T, so T = 4 executed steps reach it; with a
  // fixed horizon each step moves only a quarter of what is left and 4 steps fall short.
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  KGTEST_SEEDED_RNG_FROM(rng, 2718);
  HorizonCost cost;
  cost.goal = goalKeypointsAt(km, kgtest::randomNear(theta0, 0.3, rng));
  auto exact = [](const Eigen::VectorXd& theta, const Eigen::VectorXd& u) -> Eigen::VectorXd { return theta + u; };
  MpcOptions mo;
  mo.horizon = 4;
  mo.max_steps = 4;
  mo.warm_start = false;  // a warm start (the last plan, shifted) would already finish on time by itself
  const MpcResult shrinking = runMpc(km, theta0, cost, exact, mo);
  INFO("shrinking horizon: " << shrinking.message);
  CHECK(shrinking.converged());
  CHECK(shrinking.steps <= 4);
  mo.shrink_horizon = false;
  const MpcResult fixed = runMpc(km, theta0, cost, exact, mo);
  INFO("fixed horizon: " << fixed.message);
  CHECK_FALSE(fixed.converged());
  CHECK(fixed.steps == 4);
  CHECK(fixed.max_pixel_error > 4 * mo.tolerance_px);
}

namespace {

/// A UR-like arm whose four joints are all continuous (no limits), a tool link, and a mimic joint
/// on the last one: `mimic_multiplier` 2 keeps a whole turn of the wrist a whole turn of the mimic.
Model<double> continuousArm(double mimic_multiplier) {
  using T = RigidTransform<double>;
  ModelBuilder b("continuous_arm");
  for (const char* l : {"base", "l1", "l2", "l3", "l4", "tool", "fin"}) b.addLink(l);
  b.addJoint("j1", JointType::Continuous, "base", "l1", T::fromTranslation({0, 0, 0.1}), Eigen::Vector3d::UnitZ());
  b.addJoint("j2", JointType::Continuous, "l1", "l2", T::fromTranslation({0, 0, 0.1}), Eigen::Vector3d::UnitY());
  b.addJoint("j3", JointType::Continuous, "l2", "l3", T::fromTranslation({0.4, 0, 0}), Eigen::Vector3d::UnitY());
  b.addJoint("j4", JointType::Continuous, "l3", "l4", T::fromTranslation({0.35, 0, 0}), Eigen::Vector3d::UnitX());
  b.addJoint("jt", JointType::Fixed, "l4", "tool", T::fromTranslation({0.08, 0, 0}));
  JointSpec<double> m;
  m.name = "jm";
  m.type = JointType::Continuous;
  m.parent = "l4";
  m.child = "fin";
  m.axis = Eigen::Vector3d::UnitX();
  m.mimic_of = "j4";
  m.multiplier = mimic_multiplier;
  b.addJoint(m);
  return b.build();
}

}  // namespace

TEST_CASE("placing on continuous joints ends at most half a turn from the start on each", "[control]") {
  const Model<double> arm = continuousArm(2.0);
  schema::VirtualLinks vl;
  vl.parent_link = "tool";
  vl.phi = Eigen::Matrix3Xd(3, 3);
  vl.phi << 0.05, -0.08, 0.02, 0.10, 0.03, -0.12, 0.06, 0.15, 0.09;
  const KeypointModel km(arm, PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 640, 480), {1.8, 1.2, 1.0},
                                                    {0, 0, 0.3}, Eigen::Vector3d::UnitZ()),
                         vl);
  auto ws = km.makeWorkspace();
  constexpr double kPi = 3.14159265358979323846;
  int reached = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    KGTEST_SEEDED_RNG_FROM(rng, seed);
    std::uniform_real_distribution<double> angle(-kPi, kPi);
    Eigen::VectorXd theta0(4), theta_goal(4);
    for (int i = 0; i < 4; ++i) {
      theta0[i] = angle(rng);
      theta_goal[i] = theta0[i] + 0.8 * angle(rng);
    }
    bool in_front = true;
    const Eigen::Matrix3Xd goal = km.keypoints(ws, theta_goal, nullptr, &in_front);
    km.keypoints(ws, theta0, nullptr, &in_front);
    if (!in_front) continue;
    for (PlacingPlanner planner : {PlacingPlanner::LevenbergMarquardt, PlacingPlanner::GaussNewton}) {
      PlacingOptions po;
      po.planner = planner;
      const ActionResult plan = placeObject(km, theta0, goal, po);
      INFO("seed " << seed << ", " << (planner == PlacingPlanner::GaussNewton ? "GN" : "LM") << ": " << plan.message);
      const Eigen::VectorXd total = plan.actions.rowwise().sum();
      for (int i = 0; i < 4; ++i) CHECK(std::abs(total[i]) <= kPi + 1e-9);
      // The reported error is that of the plan as returned (the wrapped one).
      const Eigen::Matrix3Xd z = km.keypoints(ws, theta0 + total);
      double worst = 0;
      for (int k = 0; k < 3; ++k) worst = std::max(worst, (z.col(k).head<2>() - goal.col(k).head<2>()).norm());
      CHECK(worst == Approx(plan.max_pixel_error).margin(1e-6));
      reached += plan.converged();
    }
  }
  CHECK(reached >= 12);
}

TEST_CASE("wrapping whole turns: only coordinates whose every joint is continuous with whole multipliers", "[control]") {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  Eigen::VectorXd theta0 = Eigen::VectorXd::Constant(4, 0.3), theta_T(4);
  theta_T << 0.3 + 3 * kTwoPi + 0.2, 0.3 - 2 * kTwoPi - 0.1, 0.3 + 0.5, 0.3 + 5 * kTwoPi;
  Eigen::VectorXd wrapped = theta_T;
  REQUIRE(control::detail::wrapContinuousTurns(continuousArm(2.0), theta0, wrapped));
  CHECK(wrapped[0] == Approx(0.5).margin(1e-12));
  CHECK(wrapped[1] == Approx(0.2).margin(1e-12));
  CHECK(wrapped[2] == theta_T[2]);  // already within half a turn
  CHECK(wrapped[3] == Approx(0.3).margin(1e-12));
  // A mimic joint at 0.5 x the wrist: a wrist turn is half a turn of it, so the wrist keeps its turns.
  wrapped = theta_T;
  control::detail::wrapContinuousTurns(continuousArm(0.5), theta0, wrapped);
  CHECK(wrapped[3] == theta_T[3]);
  CHECK(wrapped[0] == Approx(0.5).margin(1e-12));
  // Revolute joints (the iiwa) are never wrapped.
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(7), qT = Eigen::VectorXd::Constant(7, 4.0);
  CHECK_FALSE(control::detail::wrapContinuousTurns(robots::iiwa14(), q0, qT));
}

TEST_CASE("a negative or non-finite limit_margin is an error naming it", "[control]") {
  const KeypointModel km(robots::iiwa14(), kgtest::iiwaCamera(), kgtest::iiwaVirtualLinks());
  const Eigen::VectorXd theta0 = kgtest::iiwaTypicalConfiguration();
  const Eigen::Matrix3Xd goal = goalKeypointsAt(km, theta0);
  for (double margin : {-0.5, std::numeric_limits<double>::quiet_NaN()})
    for (PlacingPlanner planner : {PlacingPlanner::LevenbergMarquardt, PlacingPlanner::FirstOrder}) {
      PlacingOptions po;
      po.planner = planner;
      po.optimization.limit_margin = margin;
      CHECK_THROWS_WITH(placeObject(km, theta0, goal, po), Catch::Contains("limit_margin"));
    }
}

#if defined(KINEGRAD_TEST_HAVE_URDF)
TEST_CASE("placing on a Panda whose joint limits bind: LM and Gauss-Newton reach every goal", "[control]") {
  // The Panda's limits are narrow (joint 4 in [-3.07, -0.07], joint 6 in [-0.02, 3.75]), so the
  // trust region's bounds bind on the way to many goals. The bounded solver used to solve the
  // step for every coordinate and clamp it: from a start at a bound the clamped step was often
  // nothing, and it stopped there (Gauss-Newton reached 4 of 20 such goals, "converged"). It now
  // solves for the coordinates not held at a bound (trust_region.hpp), and both reach them all.
  const Model<double> m = loadUrdf(kgtest::realRobotPath("panda_like.urdf"));
  const PinholeCamera cam = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 640, 480),
                                                  Eigen::Vector3d(1.8, 0.0, 1.0), Eigen::Vector3d(0.3, 0.0, 0.4));
  schema::VirtualLinks links;
  links.parent_link = "panda_rightfinger";  // the finger coordinate moves the keypoints too
  links.phi.resize(3, 3);
  links.phi << 0.05, -0.08, 0.02, 0.10, 0.03, -0.12, 0.06, 0.15, 0.09;
  const KeypointModel km(m, cam, links);
  const Eigen::VectorXd lo = m.lowerLimits(), hi = m.upperLimits();
  KGTEST_SEEDED_RNG_FROM(rng, 29);
  auto inView = [&](const Eigen::VectorXd& q) {
    auto ws = km.makeWorkspace();
    const Eigen::Matrix3Xd z = km.keypoints(ws, q);
    for (int k = 0; k < z.cols(); ++k)
      if (!(z(2, k) > 0.1 && z(0, k) >= 0 && z(0, k) <= 640 && z(1, k) >= 0 && z(1, k) <= 480)) return false;
    return true;
  };
  auto randomWithin = [&]() {
    Eigen::VectorXd q(m.nq());
    for (int i = 0; i < m.nq(); ++i) q[i] = kgtest::uniform(rng, lo[i], hi[i]);
    return q;
  };
  int touching = 0;
  for (int g = 0; g < 12; ++g) {
    Eigen::VectorXd q0, qg;
    do q0 = randomWithin(); while (!inView(q0));
    do qg = kgtest::randomNear(q0, 0.5, rng).cwiseMax(lo).cwiseMin(hi); while (!inView(qg));
    const Eigen::Matrix3Xd goal = goalKeypointsAt(km, qg);
    for (PlacingPlanner planner : {PlacingPlanner::LevenbergMarquardt, PlacingPlanner::GaussNewton}) {
      PlacingOptions po;
      po.planner = planner;
      // 6 pixel residuals for 8 coordinates: Gauss-Newton needs the action term's residuals too.
      if (planner == PlacingPlanner::GaussNewton) po.action_weight = 1e-4;
      const ActionResult plan = placeObject(km, q0, goal, po);
      INFO("goal " << g << ", " << toString(planner) << ": " << plan.message);
      CHECK(plan.converged());
      const Eigen::VectorXd qT = q0 + plan.actions.rowwise().sum();
      CHECK((qT.array() >= lo.array() - 1e-12).all());
      CHECK((qT.array() <= hi.array() + 1e-12).all());
      auto ws = km.makeWorkspace();
      const Eigen::Matrix3Xd z = km.keypoints(ws, qT);
      double sq = 0;
      for (int k = 0; k < 3; ++k) sq += (z.col(k).head<2>() - goal.col(k).head<2>()).squaredNorm();
      CHECK(std::sqrt(sq / 3) <= 0.1);
      if (((qT - lo).cwiseMin(hi - qT).array() <= 1e-9).any()) ++touching;
    }
  }
  CHECK(touching >= 1);  // some plans end on a bound: the case this test is about
}
#endif
