#pragma once
// The paper's neural-network dynamics baselines (arXiv 2011.03882, Sec. VI, a–d):
// a feedforward network g_β that predicts the next state from the current state
// and action,
//
//   s = [θ, z],  z = the K detected keypoints, (u, v) per keypoint (2-D models)
//                    or (u, v, depth) (3-D models), stacked keypoint by keypoint;
//   x_t = [(s_t − μ_s) / σ_s, (u_t − μ_u) / σ_u]          (normalised input)
//   s_{t+1} = s_t + μ_Δ + σ_Δ ⊙ MLP_β(x_t)                 (a normalised residual)
//
// μ and σ are the per-coordinate mean and standard deviation of s_t, u_t and
// Δs = s_{t+1} − s_t over the training transitions (a σ below 1e-9 is taken as 1),
// set by trainNetworkDynamics (dynamics/training.hpp) before training. Predicting
// the residual keeps the identity part (θ_{t+1} ≈ θ_t + u_t, keypoints that move
// little) out of what the network must learn; normalising makes pixels, metres
// and radians comparable for the loss and for Adam.
//
// The MLP is nn::Dense layers (tanh hidden layers by default: smooth, so the
// planner's gradients and the finite-difference tests behave) and a linear
// output layer. The network itself is immutable during planning: a Workspace
// holds a copy of the layers (their backward passes accumulate parameter
// gradients there, which planning ignores) and the per-step activations.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/dense.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace dynamics {

struct NetworkDynamicsOptions {
  int keypoint_dims = 2;                                ///< 2: (u, v) per keypoint; 3: (u, v, depth)
  std::vector<int> hidden = {128, 128};                 ///< widths of the hidden layers
  nn::Activation activation = nn::Activation::Tanh;     ///< of the hidden layers (the output layer is linear)
  std::uint64_t seed = 0;                               ///< weight initialisation (Glorot uniform for tanh)
};

/// Per-coordinate affine normalisation: x̂ = (x − mean) / scale.
struct Normalization {
  Eigen::VectorXd mean, scale;
  /// From the columns of `samples` (coordinates × n); a standard deviation below 1e-9 becomes 1.
  static Normalization fromSamples(const Eigen::MatrixXd& samples) {
    Normalization n;
    const Eigen::Index count = samples.cols();
    n.mean = count ? Eigen::VectorXd(samples.rowwise().mean()) : Eigen::VectorXd::Zero(samples.rows());
    n.scale.resize(samples.rows());
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
      const double var = count > 1 ? (samples.row(i).array() - n.mean[i]).square().sum() / double(count - 1) : 0.0;
      n.scale[i] = std::sqrt(var) > 1e-9 ? std::sqrt(var) : 1.0;
    }
    return n;
  }
  static Normalization identity(Eigen::Index size) {
    return {Eigen::VectorXd::Zero(size), Eigen::VectorXd::Ones(size)};
  }
};

class NetworkDynamics {
 public:
  NetworkDynamics(int nq, int num_keypoints, const NetworkDynamicsOptions& options = {})
      : nq_(nq), K_(num_keypoints), options_(options) {
    KINEGRAD_CHECK(nq > 0 && num_keypoints > 0, SizeError,
                   "NetworkDynamics: need nq > 0 and num_keypoints > 0, got ", nq, " and ", num_keypoints);
    KINEGRAD_CHECK(options.keypoint_dims == 2 || options.keypoint_dims == 3, ValueError,
                   "NetworkDynamics: keypoint_dims must be 2 (u, v) or 3 (u, v, depth), got ", options.keypoint_dims);
    for (int h : options.hidden)
      KINEGRAD_CHECK(h > 0, ValueError, "NetworkDynamics: hidden layer widths must be positive, got ", h);
    int in = inputSize();
    for (size_t i = 0; i < options.hidden.size(); ++i) {
      layers_.emplace_back("dynamics/dense" + std::to_string(i), in, options.hidden[i], options.activation);
      in = options.hidden[i];
    }
    layers_.emplace_back("dynamics/out", in, stateSize(), nn::Activation::None);
    Rng rng(options.seed);
    for (auto& l : layers_) l.initialize(rng);
    state_norm_ = Normalization::identity(stateSize());
    action_norm_ = Normalization::identity(nq);
    delta_norm_ = Normalization::identity(stateSize());
  }

  int nq() const { return nq_; }
  int numKeypoints() const { return K_; }
  int keypointDims() const { return options_.keypoint_dims; }
  int stateSize() const { return nq_ + K_ * options_.keypoint_dims; }
  int inputSize() const { return stateSize() + nq_; }
  const NetworkDynamicsOptions& options() const { return options_; }

  /// s = [θ, z]: z (3×K; depth ignored by 2-D models) stacked keypoint by keypoint.
  Eigen::VectorXd state(const Eigen::VectorXd& theta, const Eigen::Matrix3Xd& z) const {
    KINEGRAD_CHECK(theta.size() == nq_, SizeError, "NetworkDynamics::state: theta: expected ", nq_, ", got ",
                   theta.size());
    KINEGRAD_CHECK(z.cols() == K_, SizeError, "NetworkDynamics::state: keypoints: expected 3x", K_, ", got 3x",
                   z.cols());
    Eigen::VectorXd s(stateSize());
    s.head(nq_) = theta;
    const int d = keypointDims();
    for (int k = 0; k < K_; ++k) s.segment(nq_ + d * k, d) = z.col(k).head(d);
    return s;
  }
  /// The keypoints of a state as 3×K; the depth row is NaN for 2-D models.
  Eigen::Matrix3Xd keypoints(const Eigen::VectorXd& s) const {
    checkState(s, "NetworkDynamics::keypoints");
    Eigen::Matrix3Xd z(3, K_);
    const int d = keypointDims();
    for (int k = 0; k < K_; ++k) {
      z.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
      z.col(k).head(d) = s.segment(nq_ + d * k, d);
    }
    return z;
  }

  void setNormalization(const Normalization& state, const Normalization& action, const Normalization& delta) {
    checkNorm(state, stateSize(), "state");
    checkNorm(action, nq_, "action");
    checkNorm(delta, stateSize(), "delta");
    state_norm_ = state;
    action_norm_ = action;
    delta_norm_ = delta;
  }
  const Normalization& stateNormalization() const { return state_norm_; }
  const Normalization& actionNormalization() const { return action_norm_; }
  const Normalization& deltaNormalization() const { return delta_norm_; }

  std::vector<nn::Dense<double>>& layers() { return layers_; }
  const std::vector<nn::Dense<double>>& layers() const { return layers_; }
  nn::ParameterList<double> parameters() {
    nn::ParameterList<double> p;
    for (auto& l : layers_) l.parameters(p);
    return p;
  }

  /// Normalised network input for a batch: S (state × n), U (nq × n) → x̂ (input × n).
  Eigen::MatrixXd normalizedInput(const Eigen::MatrixXd& S, const Eigen::MatrixXd& U) const {
    KINEGRAD_CHECK(S.rows() == stateSize() && U.rows() == nq_ && S.cols() == U.cols(), SizeError,
                   "NetworkDynamics: batch: expected states ", stateSize(), "xn and actions ", nq_, "xn, got ",
                   S.rows(), "x", S.cols(), " and ", U.rows(), "x", U.cols());
    Eigen::MatrixXd x(inputSize(), S.cols());
    x.topRows(stateSize()) = (S.colwise() - state_norm_.mean).array().colwise() / state_norm_.scale.array();
    x.bottomRows(nq_) = (U.colwise() - action_norm_.mean).array().colwise() / action_norm_.scale.array();
    return x;
  }

  /// Per-thread scratch for forward/backward passes: a copy of the layers and the activations.
  struct Workspace {
    std::vector<nn::Dense<double>> layers;
    /// acts[t][l]: input of layer l at step t (acts[t][0] = x̂_t), acts[t][L] = network output.
    std::vector<std::vector<nn::Tensor<double>>> acts;
    nn::Tensor<double> grad_a, grad_b;
  };
  Workspace makeWorkspace() const {
    Workspace ws;
    ws.layers = layers_;
    return ws;
  }
  /// Copies the current weights into a workspace made before training changed them.
  void refresh(Workspace& ws) const { ws.layers = layers_; }

  /// Runs the MLP on the normalised inputs x̂ (input × n) and keeps the activations in
  /// ws.acts[slot]; returns the normalised output (state × n).
  const nn::Tensor<double>& forwardNormalized(Workspace& ws, const Eigen::MatrixXd& x, size_t slot = 0) const {
    KINEGRAD_CHECK(ws.layers.size() == layers_.size(), SizeError,
                   "NetworkDynamics: the workspace belongs to another network (", ws.layers.size(), " layers, expected ",
                   layers_.size(), ")");
    if (ws.acts.size() <= slot) ws.acts.resize(slot + 1);
    auto& a = ws.acts[slot];
    a.resize(layers_.size() + 1);
    a[0].resize(int(x.cols()), 1, 1, int(x.rows()));
    a[0].mat() = x;
    for (size_t l = 0; l < ws.layers.size(); ++l) ws.layers[l].forward(a[l], a[l + 1]);
    return a.back();
  }

  /// Backpropagates dL/d(normalised output) (state × n, from slot's forward pass) to
  /// dL/dx̂ (input × n). Accumulates the workspace layers' parameter gradients (training
  /// reads them from there; planning ignores them).
  Eigen::MatrixXd backwardNormalized(Workspace& ws, const Eigen::MatrixXd& dL_dy, size_t slot = 0) const {
    return backwardImpl(ws, dL_dy, slot);
  }

  /// s_{t+1} for a batch (S: state × n, U: nq × n).
  Eigen::MatrixXd predict(Workspace& ws, const Eigen::MatrixXd& S, const Eigen::MatrixXd& U, size_t slot = 0) const {
    const Eigen::MatrixXd x = normalizedInput(S, U);
    const nn::Tensor<double>& y = forwardNormalized(ws, x, slot);
    return S + ((y.mat().array().colwise() * delta_norm_.scale.array()).colwise() + delta_norm_.mean.array()).matrix();
  }

  /// One step with its Jacobians: J_next_s (state × state) and J_next_u (state × nq).
  Eigen::VectorXd step(Workspace& ws, const Eigen::VectorXd& s, const Eigen::VectorXd& u,
                       Eigen::MatrixXd* J_next_s = nullptr, Eigen::MatrixXd* J_next_u = nullptr) const {
    checkState(s, "NetworkDynamics::step");
    KINEGRAD_CHECK(u.size() == nq_, SizeError, "NetworkDynamics::step: action: expected ", nq_, ", got ", u.size());
    const Eigen::VectorXd next = predict(ws, s, u);
    if (J_next_s || J_next_u) {
      // Row i of the Jacobian: backpropagate e_i σ_Δ,i through the network.
      const int S = stateSize();
      Eigen::MatrixXd Jx(S, inputSize());
      for (int i = 0; i < S; ++i) {
        Eigen::MatrixXd e = Eigen::MatrixXd::Zero(S, 1);
        e(i, 0) = delta_norm_.scale[i];
        Jx.row(i) = backwardNormalized(ws, e).col(0).transpose();
      }
      if (J_next_s)
        *J_next_s = Eigen::MatrixXd::Identity(S, S) +
                    (Jx.leftCols(S).array().rowwise() / state_norm_.scale.transpose().array()).matrix();
      if (J_next_u) *J_next_u = (Jx.rightCols(nq_).array().rowwise() / action_norm_.scale.transpose().array()).matrix();
    }
    return next;
  }

  void checkState(const Eigen::VectorXd& s, const char* fn) const {
    KINEGRAD_CHECK(s.size() == stateSize(), SizeError, fn, ": state: expected ", stateSize(), " entries (nq ", nq_,
                   " + ", K_, " keypoints x ", keypointDims(), "), got ", s.size());
  }

 private:
  Eigen::MatrixXd backwardImpl(Workspace& ws, const Eigen::MatrixXd& dL_dy, size_t slot) const {
    KINEGRAD_CHECK(slot < ws.acts.size() && ws.acts[slot].size() == layers_.size() + 1, ValueError,
                   "NetworkDynamics::backwardNormalized: no forward pass in slot ", slot);
    auto& a = ws.acts[slot];
    KINEGRAD_CHECK(dL_dy.rows() == stateSize() && dL_dy.cols() == a.back().n(), SizeError,
                   "NetworkDynamics::backwardNormalized: gradient: expected ", stateSize(), "x", a.back().n(), ", got ",
                   dL_dy.rows(), "x", dL_dy.cols());
    ws.grad_a.resize(a.back().shape());
    ws.grad_a.mat() = dL_dy;
    for (size_t l = ws.layers.size(); l-- > 0;) {
      ws.layers[l].backward(a[l], a[l + 1], ws.grad_a, &ws.grad_b);
      std::swap(ws.grad_a, ws.grad_b);
    }
    return ws.grad_a.mat();
  }
  void checkNorm(const Normalization& n, int size, const char* what) const {
    KINEGRAD_CHECK(n.mean.size() == size && n.scale.size() == size, SizeError, "NetworkDynamics::setNormalization: ",
                   what, ": expected ", size, " entries, got ", n.mean.size(), " and ", n.scale.size());
    KINEGRAD_CHECK(n.mean.allFinite() && n.scale.allFinite() && (n.scale.array() > 0).all(), ValueError,
                   "NetworkDynamics::setNormalization: ", what, ": means and scales must be finite, scales > 0");
  }

  int nq_, K_;
  NetworkDynamicsOptions options_;
  std::vector<nn::Dense<double>> layers_;
  Normalization state_norm_, action_norm_, delta_norm_;
};

}  // namespace dynamics
}  // namespace kinegrad
