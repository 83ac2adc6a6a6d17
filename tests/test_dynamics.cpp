// Network dynamics baselines: the one-step Jacobians and the rollout-cost
// gradient (backpropagation through time) against central differences, planning
// through a network to a goal it can represent, training below NMSE 0.1 on a
// small synthetic system, and bad input.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/dynamics/planning.hpp"
#include "kinegrad/dynamics/training.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/random.hpp"
#include "support/gradient_check.hpp"

using namespace kinegrad;
using namespace kinegrad::dynamics;

namespace {

/// A planar two-link arm seen from above: keypoints at the elbow and the tip, in
/// "pixels" (100 px per m, image centre at 32), depth 2 m minus a tilt term.
Eigen::Matrix3Xd planarKeypoints(const Eigen::VectorXd& q) {
  Eigen::Matrix3Xd z(3, 2);
  const double l1 = 0.15, l2 = 0.12;
  const Eigen::Vector2d elbow(l1 * std::cos(q[0]), l1 * std::sin(q[0]));
  const Eigen::Vector2d tip = elbow + Eigen::Vector2d(l2 * std::cos(q[0] + q[1]), l2 * std::sin(q[0] + q[1]));
  z.col(0) << 32 + 100 * elbow.x(), 32 + 100 * elbow.y(), 2.0 - 0.1 * elbow.x();
  z.col(1) << 32 + 100 * tip.x(), 32 + 100 * tip.y(), 2.0 - 0.1 * tip.x();
  return z;
}

/// Sine-motion transitions of the planar arm (seeded; the seed is printed on failure).
KeypointTransitions planarTransitions(int n, std::uint64_t seed) {
  Rng rng(seed);
  KeypointTransitions out;
  while (static_cast<int>(out.size()) < n) {
    Eigen::Vector2d c(rng.uniform(-1.0, 1.0), rng.uniform(0.3, 1.5)), a(rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8)),
        f(rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4)), ph(rng.uniform(0, 6.28), rng.uniform(0, 6.28));
    auto theta = [&](int s) {
      Eigen::VectorXd q(2);
      for (int j = 0; j < 2; ++j) q[j] = c[j] + a[j] * std::sin(2 * kPi * f[j] * 0.2 * s + ph[j]);
      return q;
    };
    for (int s = 0; s < 50 && static_cast<int>(out.size()) < n; ++s) {
      KeypointTransition t;
      t.theta = theta(s);
      t.theta_next = theta(s + 1);
      t.u = t.theta_next - t.theta;
      t.z = planarKeypoints(t.theta);
      t.z_next = planarKeypoints(t.theta_next);
      out.push_back(std::move(t));
    }
  }
  return out;
}

/// A network with non-trivial normalisation (so the chain rule through it is exercised).
NetworkDynamics smallNetwork(int dims, std::uint64_t seed) {
  NetworkDynamicsOptions o;
  o.keypoint_dims = dims;
  o.hidden = {12, 9};
  o.seed = seed;
  NetworkDynamics net(2, 2, o);
  const int S = net.stateSize();
  Normalization sn{Eigen::VectorXd::LinSpaced(S, 0.1, 0.9), Eigen::VectorXd::LinSpaced(S, 0.5, 3.0)};
  Normalization an{Eigen::Vector2d(0.01, -0.02), Eigen::Vector2d(0.2, 0.3)};
  Normalization dn{Eigen::VectorXd::LinSpaced(S, -0.2, 0.3), Eigen::VectorXd::LinSpaced(S, 0.4, 2.0)};
  net.setNormalization(sn, an, dn);
  return net;
}

}  // namespace

TEST_CASE("network dynamics: one-step Jacobians match central differences", "[dynamics]") {
  for (int dims : {2, 3}) {
    INFO("keypoint dims " << dims);
    const NetworkDynamics net = smallNetwork(dims, 7);
    auto ws = net.makeWorkspace();
    const Eigen::Matrix3Xd z = planarKeypoints(Eigen::Vector2d(0.3, 0.9));
    const Eigen::VectorXd s = net.state(Eigen::Vector2d(0.3, 0.9), z), u = Eigen::Vector2d(0.05, -0.03);
    Eigen::MatrixXd J_s, J_u;
    net.step(ws, s, u, &J_s, &J_u);
    auto fs = [&](const Eigen::VectorXd& x) { return Eigen::VectorXd(net.predict(ws, x, u)); };
    auto fu = [&](const Eigen::VectorXd& x) { return Eigen::VectorXd(net.predict(ws, s, x)); };
    KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(fs, s, J_s));
    KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(fu, u, J_u));
  }
}

TEST_CASE("network dynamics: rollout-cost gradient (BPTT) matches central differences", "[dynamics]") {
  for (int dims : {2, 3})
    for (bool all_steps : {false, true}) {
      INFO("keypoint dims " << dims << ", all_steps " << all_steps);
      const NetworkDynamics net = smallNetwork(dims, 11);
      auto ws = net.makeWorkspace();
      const Eigen::VectorXd s0 = net.state(Eigen::Vector2d(0.2, 1.1), planarKeypoints(Eigen::Vector2d(0.2, 1.1)));
      control::HorizonCost cost;
      cost.goal = planarKeypoints(Eigen::Vector2d(0.6, 0.7));
      cost.weights = Eigen::Vector3d(1.0, 0.5, dims == 3 ? 40.0 : 0.0);
      cost.all_steps = all_steps;
      cost.action_weight = 0.3;
      Rng rng(3);
      Eigen::MatrixXd U(2, 4);
      for (Eigen::Index i = 0; i < U.size(); ++i) U.data()[i] = rng.uniform(-0.1, 0.1);
      Eigen::MatrixXd G;
      networkRolloutCost(net, ws, s0, U, cost, &G);
      auto f = [&](const Eigen::VectorXd& x) {
        return networkRolloutCost(net, ws, s0, Eigen::Map<const Eigen::MatrixXd>(x.data(), 2, 4), cost);
      };
      const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(U.data(), U.size());
      const Eigen::RowVectorXd g = Eigen::Map<const Eigen::RowVectorXd>(G.data(), G.size());
      kgtest::GradientCheckOptions o;
      o.abs_tol = 1e-6;
      o.rel_tol = 1e-6;
      KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(f, x, g, o));
    }
}

TEST_CASE("network dynamics: planning reaches a goal the network can represent", "[dynamics]") {
  NetworkDynamics net = smallNetwork(2, 5);
  // Residuals of several pixels per step, so that the goal is far from where u = 0 leads.
  net.setNormalization(net.stateNormalization(), net.actionNormalization(),
                       {net.deltaNormalization().mean, Eigen::VectorXd::LinSpaced(net.stateSize(), 5.0, 20.0)});
  auto ws = net.makeWorkspace();
  const Eigen::VectorXd theta0 = Eigen::Vector2d(0.2, 1.0);
  const Eigen::Matrix3Xd z0 = planarKeypoints(theta0);
  // The goal: the network's own prediction after 10 steps of some actions.
  Eigen::MatrixXd U_star(2, 10);
  U_star.row(0).setConstant(0.25);
  U_star.row(1).setConstant(-0.2);
  const NetworkRollout target = rolloutNetwork(net, ws, net.state(theta0, z0), U_star);
  control::HorizonCost cost;
  cost.goal = target.keypoints.back();
  const Eigen::Matrix3Xd start_z = rolloutNetwork(net, ws, net.state(theta0, z0), Eigen::MatrixXd::Zero(2, 10)).keypoints.back();
  const double start_error = (start_z - cost.goal).topRows(2).colwise().norm().maxCoeff();
  const NetworkActionResult plan =
      planWithNetwork(net, theta0, z0, Eigen::Vector2d(-3, -3), Eigen::Vector2d(3, 3), cost, 10);
  INFO(plan.message << "; start error " << start_error << " px");
  CHECK(start_error > 1.0);
  CHECK(plan.max_pixel_error < 1e-2);
  CHECK(plan.actions.cols() == 10);
}

TEST_CASE("network dynamics: planning keeps the commanded trajectory within the limits", "[dynamics]") {
  const NetworkDynamics net = smallNetwork(2, 5);
  const Eigen::VectorXd theta0 = Eigen::Vector2d(0.2, 1.0);
  control::HorizonCost cost;
  cost.goal = planarKeypoints(Eigen::Vector2d(1.5, -0.5));
  const Eigen::Vector2d lo(0.0, 0.9), hi(0.4, 1.1);
  const NetworkActionResult plan = planWithNetwork(net, theta0, planarKeypoints(theta0), lo, hi, cost, 10);
  Eigen::VectorXd th = theta0;
  for (int t = 0; t < 10; ++t) {
    th += plan.actions.col(t);
    CHECK((th.array() >= lo.array() - 1e-12).all());
    CHECK((th.array() <= hi.array() + 1e-12).all());
  }
}

TEST_CASE("network dynamics: training reaches held-out NMSE < 0.1 on a small synthetic set", "[dynamics]") {
  const std::uint64_t seed = 21;
  INFO("seed " << seed);
  for (int dims : {2, 3}) {
    INFO("keypoint dims " << dims);
    const KeypointTransitions train = planarTransitions(400, seed), held_out = planarTransitions(100, seed + 1);
    NetworkDynamicsOptions o;
    o.keypoint_dims = dims;
    o.hidden = {32, 32};
    o.seed = seed;
    NetworkDynamics net(2, 2, o);
    NetworkTrainingOptions to;
    to.max_epochs = 400;
    to.batch_size = 32;
    to.learning_rate = 1e-2;
    to.final_learning_rate = 1e-3;
    to.eval_every = 5;
    const NetworkTrainingResult r = trainNetworkDynamics(net, train, held_out, to);
    INFO(r.message << " (" << r.seconds << " s)");
    REQUIRE(r.curve.size() >= 1);
    CHECK(r.converged());
    CHECK(r.final_nmse.all < 0.1);
    CHECK(r.final_nmse.keypoints < 0.3);
    // The first evaluation is no better than the last (training made progress).
    CHECK(r.curve.front().held_out.all >= r.curve.back().held_out.all);
    // The trained network's held-out NMSE, recomputed, is the one reported.
    auto ws = net.makeWorkspace();
    CHECK(heldOutNmse(net, ws, toMatrices(net, held_out)).all == Approx(r.final_nmse.all).epsilon(1e-9));
  }
}

TEST_CASE("network dynamics: held-out keypoints that never change cannot meet the NMSE target", "[dynamics]") {
  // A collapsed detector (the same keypoints on every frame) leaves only the joint angles to
  // score: the 'all' NMSE falls below 0.1 in a few epochs, which used to end training as
  // converged (CostBelowThreshold) with a keypoint NMSE of 0.
  const std::uint64_t seed = 21;
  KeypointTransitions train = planarTransitions(200, seed), held_out = planarTransitions(60, seed + 1);
  for (KeypointTransitions* set : {&train, &held_out})
    for (KeypointTransition& t : *set) {
      t.z = held_out.front().z;
      t.z_next = held_out.front().z;
    }
  NetworkDynamicsOptions o;
  o.hidden = {16};
  o.seed = seed;
  NetworkDynamics net(2, 2, o);
  NetworkTrainingOptions to;
  to.max_epochs = 30;
  to.eval_every = 5;
  const NetworkTrainingResult r = trainNetworkDynamics(net, train, held_out, to);
  INFO(r.message);
  CHECK_FALSE(r.converged());
  CHECK(r.final_nmse.keypointsUndefined());
  CHECK(r.final_nmse.constant_keypoint_coordinates == 4);  // 2 keypoints x (u, v)
  CHECK_THAT(r.message, Catch::Contains("never change"));
}

TEST_CASE("network dynamics: the normalised MSE by hand, and for 'nothing moves' and a perfect model",
          "[dynamics]") {
  // Two coordinates (row 0 a joint angle, row 1 a keypoint coordinate), three transitions.
  Eigen::MatrixXd S(2, 3), S_next(2, 3);
  S << 0, 1, 2,  //
      5, 5, 5;
  S_next << 1, 1, 5,  // Δ = 1, 0, 3: mean 4/3, Σ (Δ − mean)² = 1/9 + 16/9 + 25/9 = 42/9
      6, 7, 5;        // Δ = 1, 2, 0: mean 1, Σ = 2
  Eigen::MatrixXd pred = S_next;
  pred(0, 2) += 1.0;  // squared error 1 on row 0
  pred(1, 0) -= 2.0;  // squared error 4 on row 1
  const NmseResult r = normalisedMse(S, S_next, pred, 1);
  CHECK(r.all == Approx((1.0 / (42.0 / 9.0) + 4.0 / 2.0) / 2.0));
  CHECK(r.keypoints == Approx(2.0));
  CHECK(normalisedMse(S, S_next, S_next, 1).all == 0.0);
  // Predicting "nothing moves" scores Σ Δ² / Σ (Δ − mean)² per coordinate.
  CHECK(normalisedMse(S, S_next, S, 1).all == Approx((10.0 / (42.0 / 9.0) + 5.0 / 2.0) / 2.0));
  // A coordinate whose change does not vary is left out; if no keypoint coordinate varies, the
  // keypoints' NMSE is undefined (NaN), not 0, which read as a perfect model of a detector that
  // gave the same keypoints on every frame; if no coordinate varies at all, it is an error.
  Eigen::MatrixXd S_const = S;
  S_const.row(1) = S_next.row(1) - Eigen::RowVector3d::Constant(1.0);
  const NmseResult rc = normalisedMse(S_const, S_next, pred, 1);
  CHECK(std::isnan(rc.keypoints));
  CHECK(rc.keypointsUndefined());
  CHECK(rc.constant_keypoint_coordinates == 1);
  CHECK(rc.all == Approx(1.0 / (42.0 / 9.0)));
  CHECK(r.constant_keypoint_coordinates == 0);
  CHECK_FALSE(r.keypointsUndefined());
  // No keypoint rows at all: 0 by convention, not undefined.
  CHECK(normalisedMse(S, S_next, pred, 2).keypoints == 0.0);
  CHECK_FALSE(normalisedMse(S, S_next, pred, 2).keypointsUndefined());
  CHECK_THROWS_AS(normalisedMse(S_next, S_next, pred, 1), ValueError);
  CHECK_THROWS_AS(normalisedMse(S, S_next, pred.leftCols(2), 1), SizeError);
  CHECK_THROWS_AS(normalisedMse(S.leftCols(1), S_next.leftCols(1), pred.leftCols(1), 1), SizeError);
  CHECK_THROWS_AS(normalisedMse(S, S_next, pred, 3), SizeError);
  pred(1, 1) = std::nan("");
  CHECK_THROWS_AS(normalisedMse(S, S_next, pred, 1), ValueError);
}

TEST_CASE("network dynamics: without the target, training returns the weights of the best held-out NMSE",
          "[dynamics]") {
  const std::uint64_t seed = 5;
  INFO("seed " << seed);
  // Few transitions with keypoint noise far larger than their motion: a wide network overfits.
  KeypointTransitions train = planarTransitions(60, seed), held_out = planarTransitions(60, seed + 1);
  Rng rng(seed + 2);
  for (KeypointTransitions* set : {&train, &held_out})
    for (KeypointTransition& t : *set)
      for (Eigen::Index i = 0; i < t.z_next.size(); ++i) t.z_next.data()[i] += rng.uniform(-3.0, 3.0);
  NetworkDynamicsOptions o;
  o.hidden = {64, 64};
  o.seed = seed;
  NetworkTrainingOptions to;
  to.max_epochs = 300;
  to.batch_size = 16;
  to.learning_rate = 1e-2;
  to.eval_every = 5;
  NetworkDynamics last_net(2, 2, o), best_net(2, 2, o);
  to.keep_best = false;
  const NetworkTrainingResult last = trainNetworkDynamics(last_net, train, held_out, to);
  to.keep_best = true;
  const NetworkTrainingResult best = trainNetworkDynamics(best_net, train, held_out, to);
  INFO(last.message << " | " << best.message);
  REQUIRE_FALSE(last.converged());
  REQUIRE(last.curve.size() == best.curve.size());
  // The same run (seeded); only the returned weights differ.
  CHECK(last.curve.back().held_out.all == best.curve.back().held_out.all);
  CHECK(last.final_nmse.all == last.curve.back().held_out.all);
  CHECK(last.best_epoch == 300);
  const auto lowest = std::min_element(best.curve.begin(), best.curve.end(), [](const auto& a, const auto& b) {
    return a.held_out.all < b.held_out.all;
  });
  // It did overfit, so early stopping has something to choose.
  CHECK(lowest->held_out.all < 0.8 * best.curve.back().held_out.all);
  CHECK(best.best_epoch == lowest->epoch);
  CHECK(best.final_nmse.all == lowest->held_out.all);
  CHECK_THAT(best.message, Catch::Contains("the weights of epoch " + std::to_string(lowest->epoch)));
  auto ws = best_net.makeWorkspace();
  CHECK(heldOutNmse(best_net, ws, toMatrices(best_net, held_out)).all == Approx(best.final_nmse.all).epsilon(1e-9));
}

TEST_CASE("network dynamics: bad input is a kinegrad error", "[dynamics]") {
  NetworkDynamicsOptions o;
  o.hidden = {4};
  CHECK_THROWS_AS(NetworkDynamics(0, 2, o), SizeError);
  o.keypoint_dims = 4;
  CHECK_THROWS_AS(NetworkDynamics(2, 2, o), ValueError);
  o.keypoint_dims = 2;
  o.hidden = {4, 0};
  CHECK_THROWS_AS(NetworkDynamics(2, 2, o), ValueError);
  o.hidden = {4};
  NetworkDynamics net(2, 2, o);
  const KeypointTransitions good = planarTransitions(10, 1);
  CHECK_THROWS_AS(trainNetworkDynamics(net, {}, good), SizeError);
  CHECK_THROWS_AS(trainNetworkDynamics(net, good, {}), SizeError);
  CHECK_THROWS_AS(trainNetworkDynamics(net, good, KeypointTransitions(good.begin(), good.begin() + 1)),
                  SizeError);  // one held-out transition has no variance to normalise by
  KeypointTransitions frozen = good;  // nothing changes over the held-out transitions: the NMSE is undefined
  for (KeypointTransition& t : frozen) {
    t.theta_next = t.theta;
    t.z_next = t.z;
  }
  CHECK_THROWS_AS(trainNetworkDynamics(net, good, frozen), ValueError);
  KeypointTransitions wrong = good;
  wrong[3].u = Eigen::Vector3d::Zero();
  CHECK_THROWS_AS(trainNetworkDynamics(net, wrong, good), SizeError);
  wrong = good;
  wrong[2].z_next = Eigen::Matrix3Xd::Zero(3, 3);
  CHECK_THROWS_AS(trainNetworkDynamics(net, wrong, good), SizeError);
  wrong = good;
  wrong[4].z(1, 0) = std::nan("");
  CHECK_THROWS_AS(trainNetworkDynamics(net, wrong, good), ValueError);
  wrong = good;
  wrong[4].z(2, 0) = std::nan("");  // the depth row is not used by a 2-D model
  CHECK_NOTHROW(checkTransitions(net, wrong, "test"));
  auto ws = net.makeWorkspace();
  const Eigen::VectorXd s0 = net.state(Eigen::Vector2d(0, 1), planarKeypoints(Eigen::Vector2d(0, 1)));
  CHECK_THROWS_AS(rolloutNetwork(net, ws, Eigen::VectorXd::Zero(3), Eigen::MatrixXd::Zero(2, 3)), SizeError);
  CHECK_THROWS_AS(rolloutNetwork(net, ws, s0, Eigen::MatrixXd::Zero(3, 3)), SizeError);
  Eigen::MatrixXd nan_u = Eigen::MatrixXd::Zero(2, 3);
  nan_u(1, 1) = std::nan("");
  CHECK_THROWS_AS(rolloutNetwork(net, ws, s0, nan_u), ValueError);
  control::HorizonCost cost;
  cost.goal = planarKeypoints(Eigen::Vector2d(0.5, 0.5));
  cost.weights[2] = 1.0;  // depth weight on a 2-D model
  CHECK_THROWS_AS(networkRolloutCost(net, ws, s0, Eigen::MatrixXd::Zero(2, 3), cost), ValueError);
  cost.weights[2] = 0.0;
  cost.goal = Eigen::Matrix3Xd::Zero(3, 5);
  CHECK_THROWS_AS(networkRolloutCost(net, ws, s0, Eigen::MatrixXd::Zero(2, 3), cost), SizeError);
  cost.goal = planarKeypoints(Eigen::Vector2d(0.5, 0.5));
  CHECK_THROWS_AS(planWithNetwork(net, Eigen::Vector2d(0, 1), planarKeypoints(Eigen::Vector2d(0, 1)),
                                  Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(1, 1), cost, 5),
                  ValueError);  // θ_0 outside the limits
  CHECK_THROWS_AS(planWithNetwork(net, Eigen::Vector2d(0, 1), planarKeypoints(Eigen::Vector2d(0, 1)),
                                  Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 2), cost, 0),
                  ValueError);  // horizon 0
  Normalization bad = Normalization::identity(net.stateSize());
  bad.scale[0] = 0;
  CHECK_THROWS_AS(net.setNormalization(bad, Normalization::identity(2), Normalization::identity(net.stateSize())),
                  ValueError);
}
