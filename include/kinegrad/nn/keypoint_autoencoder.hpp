#pragma once
// The keypoint autoencoder of Minderer et al. 2019 (google-research
// video_structure), phase 1 of Bechtle, Das & Meier (arXiv 2011.03882): the
// networks (keypoint_networks.hpp, where the architecture is described), their
// losses and one training step. Options: keypoint_autoencoder_options.hpp.
//
// Training ("pair mode"): the keypoint encoder runs on targets and references
// (one batch of 2n), the appearance encoder on the references, the decoder
// reconstructs the targets. Loss = sum-of-squares reconstruction
// + heat-map L1 sparsity + temporal separation over the (reference, target)
// pair + L2 weight decay on kernels [+ a caller's keypoint loss].
//
// Multimodal extension points (the kinematic feature map of 2011.03882):
//  * options.encoder_extra_channels > 0: TrainExtras::encoder_extra_target/-Reference
//    ([n, S, S, E], e.g. Gaussian heat maps at projected robot keypoints) are
//    concatenated to the keypoint encoder's input.
//  * options.decoder_extra_channels > 0: TrainExtras::decoder_extra ([n, fm, fm, D])
//    is concatenated to the decoder input.
//  * TrainExtras::keypoint_loss: called after the forward pass with the target
//    and reference keypoints ([n, 1, K, 3]) and two zeroed gradient tensors of
//    the same shape; it adds dL/dkeypoints (e.g. for a kinematic-consistency
//    loss 2 (kp - projected)) and returns its loss value, which is reported in
//    LossTerms::keypoint and added to the total. The injected gradient is
//    back-propagated through the keypoint encoder with the decoder's.
//  * computeGradients() runs forward + backward without an update, for
//    callers that combine losses or optimisers themselves.

#include <cmath>
#include <cstdint>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/keypoint_autoencoder_options.hpp"
#include "kinegrad/nn/keypoint_networks.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/losses.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"

namespace kinegrad {
namespace nn {

/// The loss terms of one step (weighted as in the total). A non-finite total (divergence)
/// is a result, not an exception: `finite` is false, `message` says which terms, and
/// trainStep makes no update.
template <class T>
struct LossTerms {
  T reconstruction = 0, sparsity = 0, separation = 0, weight_decay = 0, keypoint = 0, total = 0;
  bool finite = true;   ///< false when the total is NaN/inf (the step diverged)
  std::string message;  ///< why, when not finite; empty otherwise

  bool diverged() const { return !finite; }
};

/// Optional inputs of a step; see the header comment.
template <class T>
struct TrainExtras {
  using KeypointLoss = std::function<T(const Tensor<T>& target_keypoints, const Tensor<T>& reference_keypoints,
                                       Tensor<T>& d_target, Tensor<T>& d_reference)>;
  const Tensor<T>* encoder_extra_target = nullptr;
  const Tensor<T>* encoder_extra_reference = nullptr;
  const Tensor<T>* decoder_extra = nullptr;
  KeypointLoss keypoint_loss;
};

/// The three networks, their losses and one training step.
template <class T>
class KeypointAutoencoder {
 public:
  explicit KeypointAutoencoder(const KeypointAutoencoderOptions& cfg = {})
      : cfg_((cfg.validate(), cfg)),
        keypoint_encoder_(cfg),
        appearance_encoder_(cfg),
        decoder_(cfg, appearance_encoder_.outChannels()) {
    ws_.num_threads = cfg.num_threads;
    Rng rng(cfg.seed);
    keypoint_encoder_.initialize(rng);
    appearance_encoder_.initialize(rng);
    decoder_.initialize(rng);
    keypoint_encoder_.parameters(params_);
    appearance_encoder_.parameters(params_);
    decoder_.parameters(params_);
  }
  // The parameter list points into the members.
  KeypointAutoencoder(const KeypointAutoencoder&) = delete;
  KeypointAutoencoder& operator=(const KeypointAutoencoder&) = delete;

  const KeypointAutoencoderOptions& options() const { return cfg_; }
  const ParameterList<T>& parameters() const { return params_; }
  std::ptrdiff_t parameterCount() const { return nn::parameterCount(params_); }
  KeypointEncoder<T>& keypointEncoder() { return keypoint_encoder_; }
  AppearanceEncoder<T>& appearanceEncoder() { return appearance_encoder_; }
  KeypointDecoder<T>& decoder() { return decoder_; }

  /// Multiply-adds of one training image's forward pass (pair mode).
  double macsPerTrainingImage() const {
    return 2 * keypoint_encoder_.macsPerImage() + appearance_encoder_.macsPerImage() + decoder_.macsPerImage();
  }

  /// Forward pass and loss only (no gradients).
  LossTerms<T> evaluate(const Tensor<T>& target, const Tensor<T>& reference, const TrainExtras<T>& extras = {}) {
    return run(target, reference, extras, false);
  }

  /// Zeroes the gradients, then forward + backward: parameter gradients of
  /// the total loss are left in parameters()[i]->grad. No update.
  LossTerms<T> computeGradients(const Tensor<T>& target, const Tensor<T>& reference,
                                const TrainExtras<T>& extras = {}) {
    return run(target, reference, extras, true);
  }

  /// computeGradients + one Adam update (none when the loss is not finite: see LossTerms).
  /// `adam` must have been built on parameters().
  LossTerms<T> trainStep(const Tensor<T>& target, const Tensor<T>& reference, Adam<T>& adam,
                         const TrainExtras<T>& extras = {}) {
    KINEGRAD_CHECK(adam.parameters() == params_, ValueError,
                   "KeypointAutoencoder::trainStep: the optimiser was not built on this model's parameters()");
    const LossTerms<T> loss = computeGradients(target, reference, extras);
    if (loss.finite) adam.step();
    return loss;
  }

  /// Keypoints [n, 1, K, 3] of images [n, S, S, C] (inference).
  const Tensor<T>& keypoints(const Tensor<T>& images, const Tensor<T>* encoder_extra = nullptr) {
    return keypoint_encoder_.forward(images, encoder_extra, ws_);
  }

  /// Keypoints of the last training/evaluation forward pass: targets and references.
  const Tensor<T>& targetKeypoints() const { return kp_target_; }
  const Tensor<T>& referenceKeypoints() const { return kp_reference_; }
  /// The reconstruction of the last forward pass.
  const Tensor<T>& reconstruction() const { return decoder_.output(); }


  ConvWorkspace<T>& workspace() { return ws_; }

 private:
  LossTerms<T> run(const Tensor<T>& target, const Tensor<T>& reference, const TrainExtras<T>& extras,
                   bool with_gradients) {
    checkShape("KeypointAutoencoder", "reference images", reference.shape(), target.shape());
    const int n = target.n(), K = cfg_.num_keypoints;
    KINEGRAD_CHECK(n > 0, SizeError, "KeypointAutoencoder: expected a non-empty batch, got ", target.shape().str());
    // One keypoint-encoder batch of [targets; references].
    stackBatch(target, reference, pair_);
    const Tensor<T>* pair_extra = nullptr;
    if (cfg_.encoder_extra_channels > 0) {
      KINEGRAD_CHECK(extras.encoder_extra_target && extras.encoder_extra_reference, SizeError,
                     "KeypointAutoencoder: expected encoder extra channels for targets and references, got none");
      checkShape("KeypointAutoencoder", "reference extra channels", extras.encoder_extra_reference->shape(),
                 extras.encoder_extra_target->shape());
      stackBatch(*extras.encoder_extra_target, *extras.encoder_extra_reference, pair_extra_);
      pair_extra = &pair_extra_;
    }
    if (with_gradients) zeroGradients(params_);
    const Tensor<T>& kp = keypoint_encoder_.forward(pair_, pair_extra, ws_);
    splitBatch(kp, n, kp_target_, kp_reference_);
    const Tensor<T>& features = appearance_encoder_.forward(reference, ws_);
    decoder_.setKeypoints(&kp_target_, &kp_reference_);
    const Tensor<T>& recon = decoder_.forward(kp_target_, kp_reference_, features, reference, extras.decoder_extra, ws_);

    LossTerms<T> L;
    d_recon_.resize(recon.shape());
    d_recon_.setZero();
    L.reconstruction = T(cfg_.reconstruction_weight) * sumSquaresLoss(recon, target, with_gradients ? &d_recon_ : nullptr);
    if (with_gradients && cfg_.reconstruction_weight != 1.0) d_recon_.array() *= T(cfg_.reconstruction_weight);

    const Tensor<T>& heat = keypoint_encoder_.heatmaps();
    d_heat_extra_.resize(heat.shape());
    d_heat_extra_.setZero();
    // Both halves of the pair batch count: (1/2n) sum over 2n maps.
    L.sparsity = l1Loss(heat, T(cfg_.heatmap_sparsity_weight), with_gradients ? &d_heat_extra_ : nullptr);

    // Trajectories of length 2: (reference, target).
    traj_.resize(n, 2, K, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          traj_(i, 0, k, c) = kp_reference_(i, 0, k, c);
          traj_(i, 1, k, c) = kp_target_(i, 0, k, c);
        }
    d_traj_.resize(traj_.shape());
    d_traj_.setZero();
    if (cfg_.separation_weight != 0)
      L.separation = temporalSeparationLoss(traj_, cfg_.separation_sigma, T(cfg_.separation_weight),
                                            with_gradients ? &d_traj_ : nullptr);
    L.weight_decay = weightDecayLoss(params_, T(cfg_.weight_decay), with_gradients && cfg_.weight_decay != 0);

    d_kp_extra_target_.resize(kp_target_.shape());
    d_kp_extra_reference_.resize(kp_reference_.shape());
    d_kp_extra_target_.setZero();
    d_kp_extra_reference_.setZero();
    if (extras.keypoint_loss) L.keypoint = extras.keypoint_loss(kp_target_, kp_reference_, d_kp_extra_target_, d_kp_extra_reference_);
    L.total = L.reconstruction + L.sparsity + L.separation + L.weight_decay + L.keypoint;
    if (!std::isfinite(double(L.total))) {
      L.finite = false;
      std::ostringstream why;
      why << "KeypointAutoencoder: the loss is not finite (reconstruction " << L.reconstruction << ", sparsity "
          << L.sparsity << ", separation " << L.separation << ", keypoint " << L.keypoint
          << "); lower the learning rate or check the inputs";
      L.message = why.str();
      return L;
    }
    if (!with_gradients) return L;

    decoder_.backward(d_recon_, ws_);
    appearance_encoder_.backward(decoder_.dFeatures(), ws_);
    // dL/dkeypoints of the pair batch: decoder + separation + caller.
    d_kp_.resize(kp.shape());
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          d_kp_(i, 0, k, c) = decoder_.dKeypointsTarget()(i, 0, k, c) + d_traj_(i, 1, k, c) + d_kp_extra_target_(i, 0, k, c);
          d_kp_(n + i, 0, k, c) =
              decoder_.dKeypointsReference()(i, 0, k, c) + d_traj_(i, 0, k, c) + d_kp_extra_reference_(i, 0, k, c);
        }
    keypoint_encoder_.backward(d_kp_, &d_heat_extra_, ws_);
    return L;
  }

  static void stackBatch(const Tensor<T>& a, const Tensor<T>& b, Tensor<T>& out) {
    checkShape("KeypointAutoencoder", "second half of the batch", b.shape(), a.shape());
    out.resize(2 * a.n(), a.h(), a.w(), a.c());
    std::copy(a.data(), a.data() + a.size(), out.data());
    std::copy(b.data(), b.data() + b.size(), out.data() + a.size());
  }
  static void splitBatch(const Tensor<T>& kp, int n, Tensor<T>& first, Tensor<T>& second) {
    first.resize(n, kp.h(), kp.w(), kp.c());
    second.resize(n, kp.h(), kp.w(), kp.c());
    std::copy(kp.data(), kp.data() + first.size(), first.data());
    std::copy(kp.data() + first.size(), kp.data() + kp.size(), second.data());
  }

  KeypointAutoencoderOptions cfg_;
  KeypointEncoder<T> keypoint_encoder_;
  AppearanceEncoder<T> appearance_encoder_;
  KeypointDecoder<T> decoder_;
  ParameterList<T> params_;
  ConvWorkspace<T> ws_;
  Tensor<T> pair_, pair_extra_, kp_target_, kp_reference_, d_recon_, d_heat_extra_, traj_, d_traj_, d_kp_;
  Tensor<T> d_kp_extra_target_, d_kp_extra_reference_;
};

}  // namespace nn
}  // namespace kinegrad
