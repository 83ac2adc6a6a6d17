#pragma once
// Training data and training of the network dynamics baselines.
//
// A KeypointTransition is (θ_t, u_t, θ_{t+1}) from the sine-motion data set
// (scene::sineMotionDataset) together with the keypoints detected in the frames
// at θ_t and θ_{t+1} (or ground truth plus noise, in tests). The loss is the mean
// squared error of the normalised residual (see network_dynamics.hpp), minimised
// with Adam on shuffled minibatches.
//
// Held-out normalised MSE (the stopping rule, "trained until NMSE < 0.1"):
//   NMSE = (1/D) Σ_d Σ_i (ŝ_{i,d} − s_{i,d})² / Σ_i (Δs_{i,d} − mean_i Δs_{i,d})²
// over the state coordinates d whose held-out residual Δs = s_{t+1} − s_t varies.
// It is normalised by the variance of the *change*, not of the state, so
// "nothing moves" (ŝ_{t+1} = s_t) scores about 1 and a perfect model 0. The
// keypoint part alone (d over the keypoint coordinates) is reported next to it.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace dynamics {

struct KeypointTransition {
  Eigen::VectorXd theta, u, theta_next;
  Eigen::Matrix3Xd z, z_next;  ///< 3×K keypoints (u, v, depth) at θ_t and θ_{t+1}
};
using KeypointTransitions = std::vector<KeypointTransition>;

/// Throws a kinegrad error for an empty set, wrong sizes or non-finite entries the model uses.
inline void checkTransitions(const NetworkDynamics& net, const KeypointTransitions& data, const char* fn) {
  KINEGRAD_CHECK(!data.empty(), SizeError, fn, ": expected at least 1 transition, got 0");
  const int d = net.keypointDims();
  for (size_t i = 0; i < data.size(); ++i) {
    const KeypointTransition& t = data[i];
    KINEGRAD_CHECK(t.theta.size() == net.nq() && t.u.size() == net.nq() && t.theta_next.size() == net.nq(), SizeError,
                   fn, ": transition ", i, ": theta, u, theta_next: expected ", net.nq(), " entries, got ",
                   t.theta.size(), ", ", t.u.size(), ", ", t.theta_next.size());
    KINEGRAD_CHECK(t.z.cols() == net.numKeypoints() && t.z_next.cols() == net.numKeypoints(), SizeError, fn,
                   ": transition ", i, ": keypoints: expected 3x", net.numKeypoints(), ", got 3x", t.z.cols(),
                   " and 3x", t.z_next.cols());
    KINEGRAD_CHECK(t.theta.allFinite() && t.u.allFinite() && t.theta_next.allFinite() &&
                       t.z.topRows(d).allFinite() && t.z_next.topRows(d).allFinite(),
                   ValueError, fn, ": transition ", i,
                   " has a NaN or infinite entry (drop transitions with missed detections)");
  }
}

/// States, actions and next states of a transition set as matrices (columns = transitions).
struct TransitionMatrices {
  Eigen::MatrixXd S, U, S_next;
};
inline TransitionMatrices toMatrices(const NetworkDynamics& net, const KeypointTransitions& data) {
  TransitionMatrices m;
  const Eigen::Index n = static_cast<Eigen::Index>(data.size());
  m.S.resize(net.stateSize(), n);
  m.U.resize(net.nq(), n);
  m.S_next.resize(net.stateSize(), n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const KeypointTransition& t = data[static_cast<size_t>(i)];
    m.S.col(i) = net.state(t.theta, t.z);
    m.U.col(i) = t.u;
    m.S_next.col(i) = net.state(t.theta_next, t.z_next);
  }
  return m;
}

struct NmseResult {
  double all = 0;        ///< over every varying state coordinate
  /// Over the varying keypoint coordinates only; NaN when there are keypoint coordinates but none
  /// of them varies (a detector that gives the same keypoints on every frame): their NMSE is
  /// undefined, and 0 would read as a perfect model.
  double keypoints = 0;
  int constant_keypoint_coordinates = 0;  ///< keypoint coordinates whose change never varies (left out)
  /// True when some keypoint coordinate exists and none varies.
  bool keypointsUndefined() const { return std::isnan(keypoints); }
};

/// Normalised MSE (see the file comment) of the predictions `pred` of `S_next` from `S` (one column
/// per transition); rows from `first_keypoint_row` on are keypoint coordinates. Any model's one-step
/// predictions can be scored by it, so a network and the schema are judged by one formula.
inline NmseResult normalisedMse(const Eigen::MatrixXd& S, const Eigen::MatrixXd& S_next, const Eigen::MatrixXd& pred,
                                Eigen::Index first_keypoint_row) {
  KINEGRAD_CHECK(S.rows() == S_next.rows() && S.cols() == S_next.cols() && pred.rows() == S.rows() &&
                     pred.cols() == S.cols(),
                 SizeError, "normalisedMse: S, S_next and pred must have the same size, got ", S.rows(), "x", S.cols(),
                 ", ", S_next.rows(), "x", S_next.cols(), " and ", pred.rows(), "x", pred.cols());
  KINEGRAD_CHECK(S.cols() >= 2, SizeError, "normalisedMse: expected at least 2 transitions, got ", S.cols());
  KINEGRAD_CHECK(first_keypoint_row >= 0 && first_keypoint_row <= S.rows(), SizeError,
                 "normalisedMse: first_keypoint_row ", first_keypoint_row, " is outside [0, ", S.rows(), "]");
  KINEGRAD_CHECK(S.allFinite() && S_next.allFinite() && pred.allFinite(), ValueError,
                 "normalisedMse: a state or prediction is NaN or infinite");
  const Eigen::MatrixXd delta = S_next - S;
  NmseResult r;
  int n_all = 0, n_kp = 0;
  for (Eigen::Index d = 0; d < delta.rows(); ++d) {
    const double var = (delta.row(d).array() - delta.row(d).mean()).square().sum();
    if (!(var > 1e-18)) {
      if (d >= first_keypoint_row) ++r.constant_keypoint_coordinates;
      continue;
    }
    const double e = (pred.row(d) - S_next.row(d)).squaredNorm() / var;
    r.all += e;
    ++n_all;
    if (d >= first_keypoint_row) {
      r.keypoints += e;
      ++n_kp;
    }
  }
  KINEGRAD_CHECK(n_all > 0, ValueError,
                 "normalisedMse: no state coordinate changes over the transitions, so the NMSE is undefined");
  r.all /= n_all;
  r.keypoints = n_kp                                 ? r.keypoints / n_kp
                : first_keypoint_row < delta.rows() ? std::numeric_limits<double>::quiet_NaN()
                                                    : 0.0;
  return r;
}

/// Held-out normalised MSE of the network's one-step prediction (see the file comment).
inline NmseResult heldOutNmse(const NetworkDynamics& net, NetworkDynamics::Workspace& ws,
                              const TransitionMatrices& m) {
  return normalisedMse(m.S, m.S_next, net.predict(ws, m.S, m.U), net.nq());
}

struct NetworkTrainingOptions {
  int max_epochs = 3000;          ///< MaxIterations after this many passes over the training set
  int batch_size = 64;            ///< transitions per Adam step
  double learning_rate = 1e-3;    ///< Adam step size
  double final_learning_rate = 1e-4;  ///< cosine decay from learning_rate to this over max_epochs
  double target_nmse = 0.1;       ///< held-out NMSE (all coordinates) below which training has converged
  bool stop_at_target = true;     ///< stop as soon as the target is met (the paper's rule); false: run max_epochs
  /// When training ends without meeting the target, return the weights of the evaluation with
  /// the lowest held-out NMSE (early stopping) rather than the last ones. A network fitted to
  /// noisy keypoints overfits: its held-out NMSE falls for tens of epochs and then rises.
  bool keep_best = true;
  int eval_every = 5;             ///< epochs between held-out evaluations (and curve points)
  std::uint64_t seed = 0;         ///< minibatch shuffling
  /// Called after each evaluation with (epoch, train loss, held-out NMSE); false stops.
  std::function<bool(int, double, const NmseResult&)> progress;
};

struct TrainingCurvePoint {
  int epoch = 0;
  double train_loss = 0;  ///< mean squared normalised residual error over the epoch
  NmseResult held_out;
};

struct NetworkTrainingResult {
  optim::Status status = optim::Status::MaxIterations;
  std::string message;
  std::vector<TrainingCurvePoint> curve;
  NmseResult final_nmse;  ///< of the returned weights (the best evaluation's under keep_best)
  int epochs = 0;          ///< epochs run
  int best_epoch = 0;      ///< the evaluation whose weights are returned (the last one unless keep_best chose another)
  double seconds = 0;
  /// Converged = the held-out NMSE reached the target.
  bool converged() const { return status == optim::Status::CostBelowThreshold; }
};

/// Sets the normalisation from `train` and trains `net` with Adam; evaluates on `held_out`.
/// Throws before training for bad transitions, fewer than 2 held-out ones (SizeError) or
/// held-out ones over which no state coordinate changes (ValueError: the NMSE is undefined).
inline NetworkTrainingResult trainNetworkDynamics(NetworkDynamics& net, const KeypointTransitions& train,
                                                  const KeypointTransitions& held_out,
                                                  const NetworkTrainingOptions& options = {}) {
  const char* fn = "trainNetworkDynamics";
  checkTransitions(net, train, fn);
  checkTransitions(net, held_out, fn);
  KINEGRAD_CHECK(held_out.size() >= 2, SizeError, fn,
                 ": expected at least 2 held-out transitions (the NMSE divides by their variance), got ",
                 held_out.size());
  KINEGRAD_CHECK(options.max_epochs >= 1 && options.batch_size >= 1 && options.eval_every >= 1, ValueError, fn,
                 ": max_epochs, batch_size and eval_every must be >= 1");
  KINEGRAD_CHECK(options.learning_rate > 0 && options.final_learning_rate > 0 && std::isfinite(options.target_nmse),
                 ValueError, fn, ": learning rates must be positive and target_nmse finite");
  const auto t0 = std::chrono::steady_clock::now();
  const TransitionMatrices tr = toMatrices(net, train), ho = toMatrices(net, held_out);
  normalisedMse(ho.S, ho.S_next, ho.S, net.nq());  // throws now, not after eval_every epochs, if no coordinate changes
  net.setNormalization(Normalization::fromSamples(tr.S), Normalization::fromSamples(tr.U),
                       Normalization::fromSamples(tr.S_next - tr.S));
  const Normalization& dn = net.deltaNormalization();
  // Targets in normalised residual space.
  const Eigen::MatrixXd X = net.normalizedInput(tr.S, tr.U);
  const Eigen::MatrixXd Y =
      ((tr.S_next - tr.S).colwise() - dn.mean).array().colwise() / dn.scale.array();
  NetworkDynamics::Workspace ws = net.makeWorkspace();
  nn::ParameterList<double> params;
  for (auto& l : ws.layers) l.parameters(params);
  nn::AdamStepOptions ao;
  ao.learning_rate = options.learning_rate;
  nn::Adam<double> adam(params, ao);
  Rng rng(options.seed);
  const Eigen::Index n = X.cols();
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index(0));
  const int B = static_cast<int>(std::min<Eigen::Index>(options.batch_size, n));
  Eigen::MatrixXd xb(X.rows(), B), yb(Y.rows(), B);
  NetworkTrainingResult res;
  std::vector<nn::Dense<double>> best_layers;  // keep_best: the weights at the lowest held-out NMSE so far
  NmseResult best_nmse;
  int best_epoch = 0;
  auto finish = [&](optim::Status st, std::string msg) {
    res.status = st;
    res.message = std::move(msg);
    net.layers() = ws.layers;
    if (res.best_epoch == 0) res.best_epoch = res.epochs;
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
  };
  for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
    const double progress = double(epoch - 1) / std::max(1, options.max_epochs - 1);
    adam.setLearningRate(options.final_learning_rate + 0.5 * (options.learning_rate - options.final_learning_rate) *
                                                           (1 + std::cos(kPi * progress)));
    for (Eigen::Index i = n - 1; i > 0; --i)
      std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(rng.next() % std::uint64_t(i + 1))]);
    double loss_sum = 0;
    Eigen::Index seen = 0;
    for (Eigen::Index start = 0; start + B <= n; start += B) {
      for (int b = 0; b < B; ++b) {
        xb.col(b) = X.col(order[static_cast<size_t>(start + b)]);
        yb.col(b) = Y.col(order[static_cast<size_t>(start + b)]);
      }
      const nn::Tensor<double>& out = net.forwardNormalized(ws, xb);
      const Eigen::MatrixXd err = out.mat() - yb;
      const double loss = err.squaredNorm() / double(err.size());
      if (!std::isfinite(loss))
        return finish(optim::Status::NonFiniteCost, "the training loss is not finite at epoch " + std::to_string(epoch));
      loss_sum += loss * B;
      seen += B;
      adam.zeroGrad();
      net.backwardNormalized(ws, (2.0 / double(err.size())) * err);
      adam.step();
    }
    res.epochs = epoch;
    if (epoch % options.eval_every == 0 || epoch == options.max_epochs) {
      TrainingCurvePoint p;
      p.epoch = epoch;
      p.train_loss = loss_sum / double(std::max<Eigen::Index>(1, seen));
      const Eigen::MatrixXd pred = net.predict(ws, ho.S, ho.U);
      if (!pred.allFinite())
        return finish(optim::Status::NonFiniteCost,
                      "the held-out prediction is not finite at epoch " + std::to_string(epoch));
      p.held_out = normalisedMse(ho.S, ho.S_next, pred, net.nq());
      res.curve.push_back(p);
      res.final_nmse = p.held_out;
      if (options.keep_best && (best_epoch == 0 || p.held_out.all < best_nmse.all)) {
        best_layers = ws.layers;
        best_nmse = p.held_out;
        best_epoch = epoch;
      }
      if (options.progress && !options.progress(epoch, p.train_loss, p.held_out))
        return finish(optim::Status::StoppedByCallback, "the progress callback asked to stop");
      if (options.stop_at_target && p.held_out.all < options.target_nmse && !p.held_out.keypointsUndefined())
        return finish(optim::Status::CostBelowThreshold,
                      "held-out NMSE " + std::to_string(p.held_out.all) + " < " + std::to_string(options.target_nmse) +
                          " after " + std::to_string(epoch) + " epochs");
    }
  }
  std::string best;
  if (options.keep_best && best_epoch > 0 && best_epoch != res.epochs) {
    best = " (the weights of epoch " + std::to_string(best_epoch) + ", the lowest; the last evaluation's was " +
           std::to_string(res.final_nmse.all) + ")";
    ws.layers = best_layers;
    res.final_nmse = best_nmse;
    res.best_epoch = best_epoch;
  }
  // Keypoints that never change leave only the joint angles to score: not a trained keypoint model.
  const bool undefined = res.final_nmse.keypointsUndefined();
  const bool met = res.final_nmse.all < options.target_nmse && !undefined;
  return finish(met ? optim::Status::CostBelowThreshold : optim::Status::MaxIterations,
                "held-out NMSE " + std::to_string(res.final_nmse.all) +
                    (res.final_nmse.all < options.target_nmse ? " < " : " >= ") +
                    std::to_string(options.target_nmse) + " after " + std::to_string(options.max_epochs) + " epochs" +
                    best +
                    (undefined ? "; the held-out keypoints never change (a detector giving the same keypoints on "
                                 "every frame?): their NMSE is undefined, so the target is not met"
                               : ""));
}

}  // namespace dynamics
}  // namespace kinegrad
