// Control: rollout, horizon cost gradients (structured dual, structured
// analytic, naive dual, finite differences), the least-squares residuals and
// bad input. The placing task and the MPC loop: test_control_placing.cpp.

#include <catch2/catch.hpp>

#include <random>
#include <string>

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

// A planar-ish chain of n revolute joints (alternating z and y axes) ending in "tool": n != 7
// exercises the gradients' lane chunking (one pass of 7 lanes for n < 7, ceil(n/7) passes above).
Model<double> chainArm(int n) {
  ModelBuilder<double> b("chain" + std::to_string(n));
  b.addLink("base");
  for (int i = 0; i < n; ++i) b.addLink(i + 1 < n ? "l" + std::to_string(i + 1) : std::string("tool"));
  const double length = 0.9 / n;
  for (int i = 0; i < n; ++i) {
    const std::string parent = i == 0 ? std::string("base") : "l" + std::to_string(i);
    const std::string child = i + 1 < n ? "l" + std::to_string(i + 1) : std::string("tool");
    b.addJoint("j" + std::to_string(i + 1), JointType::Revolute, parent, child,
               RigidTransform<double>::fromTranslation({i == 0 ? 0.0 : length, 0, i == 0 ? 0.3 : 0.0}),
               i % 2 == 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY(), -2, 2);
  }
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

TEST_CASE("arms with nq != 7: 3 joints in one pass of 7 lanes, 10 joints in two, the dynamic-lane naive dual agrees",
          "[control]") {
  schema::VirtualLinks l;
  l.parent_link = "tool";
  l.phi.resize(3, 2);
  l.phi.col(0) << 0.1, 0.0, 0.0;
  l.phi.col(1) << 0.0, 0.05, 0.05;
  for (const int nq : {3, 10}) {
    INFO("nq = " << nq);
    const KeypointModel km(chainArm(nq), kgtest::iiwaCamera(), l);
    REQUIRE(km.nq() == nq);
    auto ws = km.makeWorkspace();
    Eigen::VectorXd theta0(nq);
    for (int i = 0; i < nq; ++i) theta0[i] = 0.2 - 0.15 * i + 0.02 * i * i;
    Eigen::MatrixXd U = Eigen::MatrixXd::Constant(nq, 4, 0.05);
    for (Eigen::Index i = 0; i < U.size(); ++i) U.data()[i] *= 1.0 + 0.1 * double(i % 5);
    HorizonCost cost;
    cost.goal = goalKeypointsAt(km, theta0 + Eigen::VectorXd::Constant(nq, 0.1));
    cost.all_steps = true;
    cost.action_weight = 3;
    cost.limit_weight = 1e3;
    cost.limit_margin = 1.7;  // the penalty is active on the joints with |theta| > 0.3
    Eigen::MatrixXd g_dual, g_naive, g_analytic, g_dyn;
    const double c_dual = rolloutCost(km, ws, theta0, U, cost, &g_dual);
    const double c_naive = rolloutCost(km, ws, theta0, U, cost, &g_naive, RolloutGradient::NaiveDual);
    rolloutCost(km, ws, theta0, U, cost, &g_analytic, RolloutGradient::StructuredAnalytic);
    // The naive dual in one pass of nq·T dynamic lanes, through a model the test casts itself.
    const Model<Dual<double, Eigen::Dynamic>> md = km.model().cast<Dual<double, Eigen::Dynamic>>();
    Data<Dual<double, Eigen::Dynamic>> dd(md);
    const double c_dyn = rolloutCostNaive(km, md, dd, theta0, U, cost, &g_dyn);
    const double c_plain = rolloutCost(km, ws, theta0, U, cost);
    CHECK(c_dual == Approx(c_plain).epsilon(1e-13));
    CHECK(c_naive == Approx(c_plain).epsilon(1e-13));
    CHECK(c_dyn == Approx(c_plain).epsilon(1e-13));
    const double scale = g_dual.cwiseAbs().maxCoeff();
    REQUIRE(scale > 0);
    CHECK((g_dual - g_naive).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    CHECK((g_dual - g_analytic).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    CHECK((g_dual - g_dyn).cwiseAbs().maxCoeff() <= 1e-10 * scale);
    CHECK((g_dual - finiteDifferenceGradient(km, ws, theta0, U, cost)).cwiseAbs().maxCoeff() <= 1e-8 * scale);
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
