#pragma once
// The keypoint autoencoder of Minderer et al. 2019 (google-research
// video_structure), phase 1 of Bechtle, Das & Meier (arXiv 2011.03882).
//
// Architecture for a S x S input with C channels (S = 64, C = 3 or 4 by
// default), F = initialFilters, L = log2(S / featureMapSize) levels and
// `layersPerScale` extra convolutions per scale; all 3x3 convolutions use
// TensorFlow 'same' padding and leaky ReLU (slope 0.2):
//
//   ImageEncoder:  CoordConv -> conv3x3 F -> layersPerScale x conv3x3 F
//                  per level: conv3x3 stride 2 (2x channels) -> layersPerScale x conv3x3
//                  (F = 32: 32 ch @ 64 px, 64 @ 32, 128 @ 16)
//   KeypointEncoder:   ImageEncoder -> conv1x1 K + softplus (heat maps) -> keypoints
//   AppearanceEncoder: ImageEncoder (reference features, F 2^L ch at featureMapSize)
//   KeypointDecoder:   [gauss(target kp), ref features, gauss(ref kp), decoder extra, coords]
//                      -> conv1x1 F 2^L -> per level: layersPerScale x conv3x3, bilinear x2
//                      (align corners), channels / 2 -> layersPerScale x conv3x3
//                      -> conv1x1 C (linear) -> + reference image
//
// Training ("pair mode"): the keypoint encoder runs on targets and references
// (one batch of 2n), the appearance encoder on the references, the decoder
// reconstructs the targets. Loss = sum-of-squares reconstruction
// + heat-map L1 sparsity + temporal separation over the (reference, target)
// pair + L2 weight decay on kernels [+ a caller's keypoint loss].
//
// Multimodal extension points (the kinematic feature map of 2011.03882):
//  * config.encoderExtraChannels > 0: TrainExtras::encoderExtraTarget/-Reference
//    ([n, S, S, E], e.g. Gaussian heat maps at projected robot keypoints) are
//    concatenated to the keypoint encoder's input.
//  * config.decoderExtraChannels > 0: TrainExtras::decoderExtra ([n, fm, fm, D])
//    is concatenated to the decoder input.
//  * TrainExtras::keypointLoss: called after the forward pass with the target
//    and reference keypoints ([n, 1, K, 3]) and two zeroed gradient tensors of
//    the same shape; it adds dL/dkeypoints (e.g. for a kinematic-consistency
//    loss 2 (kp - projected)) and returns its loss value, which is reported in
//    LossParts::keypoint and added to the total. The injected gradient is
//    back-propagated through the keypoint encoder with the decoder's.
//  * computeGradients() runs forward + backward without an update, for
//    callers that combine losses or optimisers themselves.

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/losses.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"

namespace kinegrad {
namespace nn {

struct KeypointAutoencoderConfig {
  int imageSize = 64;          ///< square input side; imageSize / featureMapSize must be a power of 2
  int inputChannels = 3;       ///< 3 for RGB, 4 for RGB-D
  int numKeypoints = 3;        ///< K
  int initialFilters = 32;     ///< F: channels at full resolution (doubling per level)
  int featureMapSize = 16;     ///< heat-map and appearance-feature side
  int layersPerScale = 2;      ///< extra 3x3 convolutions per scale
  double leakySlope = 0.2;     ///< leaky ReLU slope
  double keypointSigma = 1.5;  ///< Gaussian map width (see keypoint_ops.hpp)
  int encoderExtraChannels = 0;  ///< extra keypoint-encoder input channels (multimodal)
  int decoderExtraChannels = 0;  ///< extra decoder input channels at featureMapSize (multimodal)
  double reconstructionWeight = 1.0;
  double heatmapSparsityWeight = 0.0;  ///< weight of (1/n) sum |heat maps|
  double separationWeight = 0.0;       ///< weight of the temporal separation loss
  double separationSigma = 0.1;        ///< its length scale
  double weightDecay = 0.0;            ///< weight of sum ||kernel||^2
  std::uint64_t seed = 1;              ///< initialisation seed

  int levels() const {
    int l = 0;
    for (int s = featureMapSize; s < imageSize; s *= 2) ++l;
    return l;
  }
  void validate() const {
    KINEGRAD_CHECK(imageSize > 0 && featureMapSize > 0 && (featureMapSize << levels()) == imageSize, ValueError,
                   "KeypointAutoencoderConfig: imageSize / featureMapSize must be a power of two, got ", imageSize,
                   " / ", featureMapSize);
    KINEGRAD_CHECK(inputChannels > 0 && numKeypoints > 0 && numKeypoints <= kMaxKeypoints && initialFilters > 0 &&
                       layersPerScale >= 0 && encoderExtraChannels >= 0 && decoderExtraChannels >= 0,
                   ValueError,
                   "KeypointAutoencoderConfig: channel counts must be positive (inputChannels=", inputChannels,
                   ", numKeypoints=", numKeypoints, ", initialFilters=", initialFilters, ")");
    KINEGRAD_CHECK(keypointSigma > 0 && separationSigma > 0, ValueError,
                   "KeypointAutoencoderConfig: sigmas must be positive");
  }
};

/// The loss terms of one step (weighted as in the total).
template <class T>
struct LossParts {
  T reconstruction = 0, sparsity = 0, separation = 0, weightDecay = 0, keypoint = 0, total = 0;
};

/// Optional inputs of a step; see the header comment.
template <class T>
struct TrainExtras {
  using KeypointLoss = std::function<T(const Tensor<T>& targetKeypoints, const Tensor<T>& referenceKeypoints,
                                       Tensor<T>& dTarget, Tensor<T>& dReference)>;
  const Tensor<T>* encoderExtraTarget = nullptr;
  const Tensor<T>* encoderExtraReference = nullptr;
  const Tensor<T>* decoderExtra = nullptr;
  KeypointLoss keypointLoss;
};

/// A stack of convolutions (3x3, leaky ReLU) from image to features; its
/// input already carries the coordinate channels.
template <class T>
class ImageEncoder {
 public:
  ImageEncoder() = default;
  ImageEncoder(const std::string& name, int inChannels, const KeypointAutoencoderConfig& cfg) {
    int ch = cfg.initialFilters;
    auto conv = [&](int cin, int cout, int stride) {
      Conv2dOptions o;
      o.inChannels = cin;
      o.outChannels = cout;
      o.kernel = 3;
      o.stride = stride;
      o.activation = Activation::LeakyRelu;
      o.slope = cfg.leakySlope;
      layers_.emplace_back(name + "/conv" + std::to_string(layers_.size()), o);
    };
    conv(inChannels, ch, 1);
    for (int j = 0; j < cfg.layersPerScale; ++j) conv(ch, ch, 1);
    for (int l = 0; l < cfg.levels(); ++l) {
      conv(ch, 2 * ch, 2);
      ch *= 2;
      for (int j = 0; j < cfg.layersPerScale; ++j) conv(ch, ch, 1);
    }
    acts_.resize(layers_.size());
  }
  int outChannels() const { return layers_.back().options().outChannels; }
  const Tensor<T>& output() const { return acts_.back(); }
  void initialize(Rng& rng) {
    for (auto& l : layers_) l.initialize(rng);
  }
  void parameters(ParameterList<T>& out) {
    for (auto& l : layers_) l.parameters(out);
  }
  const Tensor<T>& forward(const Tensor<T>& x, ConvWorkspace<T>& ws) {
    const Tensor<T>* in = &x;
    for (std::size_t i = 0; i < layers_.size(); ++i) {
      layers_[i].forward(*in, acts_[i], ws);
      in = &acts_[i];
    }
    return acts_.back();
  }
  /// dOut (dL/d output, overwritten) -> parameter gradients; the input's
  /// gradient is not formed (the input is data).
  void backward(const Tensor<T>& x, Tensor<T>& dOut, ConvWorkspace<T>& ws) {
    Tensor<T>* g = &dOut;
    for (std::size_t i = layers_.size(); i-- > 0;) {
      Tensor<T>* next = (g == &grad_[0]) ? &grad_[1] : &grad_[0];
      layers_[i].backward(i ? acts_[i - 1] : x, acts_[i], *g, i ? next : nullptr, ws);
      g = next;
    }
  }
  double macsPerImage(Shape in) const {
    double m = 0;
    for (const auto& l : layers_) {
      m += l.macsPerImage(in);
      in = l.outputShape(in);
    }
    return m;
  }

 private:
  std::vector<Conv2d<T>> layers_;
  std::vector<Tensor<T>> acts_;
  Tensor<T> grad_[2];
};

/// Image -> K heat maps -> keypoints (x, y, intensity).
template <class T>
class KeypointEncoder {
 public:
  KeypointEncoder() = default;
  explicit KeypointEncoder(const KeypointAutoencoderConfig& cfg)
      : cfg_(cfg),
        encoder_("keypoint_encoder", cfg.inputChannels + cfg.encoderExtraChannels + 2, cfg),
        heat_("keypoint_encoder/heatmaps", heatOptions(cfg, encoder_.outChannels())) {}

  void initialize(Rng& rng) {
    encoder_.initialize(rng);
    heat_.initialize(rng);
  }
  void parameters(ParameterList<T>& out) {
    encoder_.parameters(out);
    heat_.parameters(out);
  }

  /// Keypoints [n, 1, K, 3] of images [n, S, S, C] (+ extra [n, S, S, E]).
  const Tensor<T>& forward(const Tensor<T>& images, const Tensor<T>* extra, ConvWorkspace<T>& ws) {
    const Shape want{images.n(), cfg_.imageSize, cfg_.imageSize, cfg_.inputChannels};
    checkShape("KeypointEncoder", "images", images.shape(), want);
    if (cfg_.encoderExtraChannels > 0) {
      KINEGRAD_CHECK(extra != nullptr, SizeError, "KeypointEncoder: expected ", cfg_.encoderExtraChannels,
                     " extra input channels, got none");
      checkShape("KeypointEncoder", "extra channels", extra->shape(),
                 Shape{images.n(), cfg_.imageSize, cfg_.imageSize, cfg_.encoderExtraChannels});
      concatChannels<T>({&images, extra}, joined_);
      addCoordChannels(joined_, input_);
    } else {
      addCoordChannels(images, input_);
    }
    heat_.forward(encoder_.forward(input_, ws), heatmaps_, ws);
    heatmapsToKeypoints(heatmaps_, keypoints_);
    return keypoints_;
  }
  const Tensor<T>& heatmaps() const { return heatmaps_; }
  const Tensor<T>& keypoints() const { return keypoints_; }

  /// Backward from dL/dkeypoints plus an optional extra dL/dheatmaps.
  void backward(const Tensor<T>& dKeypoints, const Tensor<T>* dHeatmapsExtra, ConvWorkspace<T>& ws) {
    heatmapsToKeypointsBackward(heatmaps_, keypoints_, dKeypoints, dHeat_);
    if (dHeatmapsExtra) dHeat_.array() += dHeatmapsExtra->array();
    heat_.backward(encoder_.output(), heatmaps_, dHeat_, &dFeatures_, ws);
    encoder_.backward(input_, dFeatures_, ws);
  }
  double macsPerImage() const {
    const Shape in{1, cfg_.imageSize, cfg_.imageSize, cfg_.inputChannels + cfg_.encoderExtraChannels + 2};
    const Shape f{1, cfg_.featureMapSize, cfg_.featureMapSize, encoder_.outChannels()};
    return encoder_.macsPerImage(in) + heat_.macsPerImage(f);
  }

 private:
  static Conv2dOptions heatOptions(const KeypointAutoencoderConfig& cfg, int in) {
    Conv2dOptions o;
    o.inChannels = in;
    o.outChannels = cfg.numKeypoints;
    o.kernel = 1;
    o.activation = Activation::Softplus;
    return o;
  }

  KeypointAutoencoderConfig cfg_;
  ImageEncoder<T> encoder_;
  Conv2d<T> heat_;
  Tensor<T> joined_, input_, heatmaps_, keypoints_, dHeat_, dFeatures_;
};

/// Reference image -> appearance features at featureMapSize.
template <class T>
class AppearanceEncoder {
 public:
  AppearanceEncoder() = default;
  explicit AppearanceEncoder(const KeypointAutoencoderConfig& cfg)
      : cfg_(cfg), encoder_("appearance_encoder", cfg.inputChannels + 2, cfg) {}
  void initialize(Rng& rng) { encoder_.initialize(rng); }
  void parameters(ParameterList<T>& out) { encoder_.parameters(out); }
  int outChannels() const { return encoder_.outChannels(); }

  const Tensor<T>& forward(const Tensor<T>& images, ConvWorkspace<T>& ws) {
    checkShape("AppearanceEncoder", "images", images.shape(),
               Shape{images.n(), cfg_.imageSize, cfg_.imageSize, cfg_.inputChannels});
    addCoordChannels(images, input_);
    return encoder_.forward(input_, ws);
  }
  const Tensor<T>& features() const { return encoder_.output(); }
  /// dFeatures is overwritten.
  void backward(Tensor<T>& dFeatures, ConvWorkspace<T>& ws) { encoder_.backward(input_, dFeatures, ws); }
  double macsPerImage() const {
    return encoder_.macsPerImage(Shape{1, cfg_.imageSize, cfg_.imageSize, cfg_.inputChannels + 2});
  }

 private:
  KeypointAutoencoderConfig cfg_;
  ImageEncoder<T> encoder_;
  Tensor<T> input_;
};

/// Gaussian maps of target and reference keypoints + reference features ->
/// image, added to the reference frame.
template <class T>
class KeypointDecoder {
 public:
  KeypointDecoder() = default;
  KeypointDecoder(const KeypointAutoencoderConfig& cfg, int featureChannels) : cfg_(cfg) {
    featureChannels_ = featureChannels;
    const int K = cfg.numKeypoints;
    inChannels_ = 2 * K + featureChannels + cfg.decoderExtraChannels + 2;
    int ch = featureChannels;
    auto conv = [&](int cin, int cout, int k, Activation act) {
      Conv2dOptions o;
      o.inChannels = cin;
      o.outChannels = cout;
      o.kernel = k;
      o.activation = act;
      o.slope = cfg.leakySlope;
      steps_.push_back(int(convs_.size()));
      convs_.emplace_back("decoder/conv" + std::to_string(convs_.size()), o);
    };
    conv(inChannels_, ch, 1, Activation::LeakyRelu);
    int prev = ch;
    for (int l = 0; l < cfg.levels(); ++l) {
      for (int j = 0; j < cfg.layersPerScale; ++j) {
        conv(prev, ch, 3, Activation::LeakyRelu);
        prev = ch;
      }
      steps_.push_back(kUpsample);
      ch = std::max(1, ch / 2);
    }
    for (int j = 0; j < cfg.layersPerScale; ++j) {
      conv(prev, ch, 3, Activation::LeakyRelu);
      prev = ch;
    }
    conv(prev, cfg.inputChannels, 1, Activation::None);
    acts_.resize(steps_.size());
  }
  void initialize(Rng& rng) {
    for (auto& c : convs_) c.initialize(rng);
  }
  void parameters(ParameterList<T>& out) {
    for (auto& c : convs_) c.parameters(out);
  }

  const Tensor<T>& forward(const Tensor<T>& kpTarget, const Tensor<T>& kpReference, const Tensor<T>& features,
                           const Tensor<T>& reference, const Tensor<T>* extra, ConvWorkspace<T>& ws) {
    const int n = reference.n(), fm = cfg_.featureMapSize;
    checkShape("KeypointDecoder", "target keypoints", kpTarget.shape(), keypointShape(n, cfg_.numKeypoints));
    checkShape("KeypointDecoder", "reference keypoints", kpReference.shape(), keypointShape(n, cfg_.numKeypoints));
    checkShape("KeypointDecoder", "reference features", features.shape(), Shape{n, fm, fm, featureChannels_});
    if (cfg_.decoderExtraChannels > 0) {
      KINEGRAD_CHECK(extra != nullptr, SizeError, "KeypointDecoder: expected ", cfg_.decoderExtraChannels,
                     " extra input channels, got none");
      checkShape("KeypointDecoder", "extra channels", extra->shape(), Shape{n, fm, fm, cfg_.decoderExtraChannels});
    } else {
      extra = nullptr;
    }
    keypointsToGaussianMaps(kpTarget, fm, fm, cfg_.keypointSigma, gaussTarget_);
    keypointsToGaussianMaps(kpReference, fm, fm, cfg_.keypointSigma, gaussReference_);
    concatChannels<T>({&gaussTarget_, &features, &gaussReference_, extra}, joined_);
    addCoordChannels(joined_, input_);
    const Tensor<T>* in = &input_;
    for (std::size_t s = 0; s < steps_.size(); ++s) {
      if (steps_[s] == kUpsample)
        resizeBilinear(*in, 2 * in->h(), 2 * in->w(), acts_[s]);
      else
        convs_[std::size_t(steps_[s])].forward(*in, acts_[s], ws);
      in = &acts_[s];
    }
    add(acts_.back(), reference, output_);
    return output_;
  }
  const Tensor<T>& output() const { return output_; }
  const Tensor<T>& gaussianTarget() const { return gaussTarget_; }

  /// dOutput (overwritten) -> parameter gradients and dL/d(target kp,
  /// reference kp, features).
  void backward(Tensor<T>& dOutput, ConvWorkspace<T>& ws) {
    Tensor<T>* g = &dOutput;
    for (std::size_t s = steps_.size(); s-- > 0;) {
      const Tensor<T>& in = s ? acts_[s - 1] : input_;
      Tensor<T>* next = (g == &grad_[0]) ? &grad_[1] : &grad_[0];
      if (steps_[s] == kUpsample)
        resizeBilinearBackward(*g, in.shape(), *next);
      else
        convs_[std::size_t(steps_[s])].backward(in, acts_[s], *g, next, ws);
      g = next;
    }
    const int K = cfg_.numKeypoints;
    concatChannelsBackward<T>(*g, {{&dGaussTarget_, K}, {&dFeatures_, featureChannels_}, {&dGaussReference_, K},
                                   {nullptr, cfg_.decoderExtraChannels}, {nullptr, 2}});
    keypointsToGaussianMapsBackward(kpTarget(), cfg_.keypointSigma, dGaussTarget_, dKpTarget_);
    keypointsToGaussianMapsBackward(kpReference(), cfg_.keypointSigma, dGaussReference_, dKpReference_);
  }
  Tensor<T>& dKeypointsTarget() { return dKpTarget_; }
  Tensor<T>& dKeypointsReference() { return dKpReference_; }
  Tensor<T>& dFeatures() { return dFeatures_; }

  /// The keypoints the last forward used (kept for backward).
  void setKeypoints(const Tensor<T>* target, const Tensor<T>* reference) {
    kpTarget_ = target;
    kpReference_ = reference;
  }
  double macsPerImage() const {
    const int fm = cfg_.featureMapSize;
    Shape in{1, fm, fm, inChannels_};
    double m = 0;
    for (int s : steps_) {
      if (s == kUpsample) {
        in.h *= 2;
        in.w *= 2;
        continue;
      }
      m += convs_[std::size_t(s)].macsPerImage(in);
      in = convs_[std::size_t(s)].outputShape(in);
    }
    return m;
  }

 private:
  static constexpr int kUpsample = -1;
  const Tensor<T>& kpTarget() const { return *kpTarget_; }
  const Tensor<T>& kpReference() const { return *kpReference_; }

  KeypointAutoencoderConfig cfg_;
  int featureChannels_ = 0, inChannels_ = 0;
  std::vector<Conv2d<T>> convs_;
  std::vector<int> steps_;  // conv index, or kUpsample
  std::vector<Tensor<T>> acts_;
  Tensor<T> gaussTarget_, gaussReference_, joined_, input_, output_, grad_[2];
  Tensor<T> dGaussTarget_, dGaussReference_, dFeatures_, dKpTarget_, dKpReference_;
  const Tensor<T>* kpTarget_ = nullptr;
  const Tensor<T>* kpReference_ = nullptr;
};

/// The three networks, their losses and one training step.
template <class T>
class KeypointAutoencoder {
 public:
  explicit KeypointAutoencoder(const KeypointAutoencoderConfig& cfg = {})
      : cfg_((cfg.validate(), cfg)),
        keypointEncoder_(cfg),
        appearanceEncoder_(cfg),
        decoder_(cfg, appearanceEncoder_.outChannels()) {
    Rng rng(cfg.seed);
    keypointEncoder_.initialize(rng);
    appearanceEncoder_.initialize(rng);
    decoder_.initialize(rng);
    keypointEncoder_.parameters(params_);
    appearanceEncoder_.parameters(params_);
    decoder_.parameters(params_);
  }
  // The parameter list points into the members.
  KeypointAutoencoder(const KeypointAutoencoder&) = delete;
  KeypointAutoencoder& operator=(const KeypointAutoencoder&) = delete;

  const KeypointAutoencoderConfig& config() const { return cfg_; }
  const ParameterList<T>& parameters() const { return params_; }
  std::ptrdiff_t parameterCount() const { return nn::parameterCount(params_); }
  KeypointEncoder<T>& keypointEncoder() { return keypointEncoder_; }
  AppearanceEncoder<T>& appearanceEncoder() { return appearanceEncoder_; }
  KeypointDecoder<T>& decoder() { return decoder_; }

  /// Multiply-adds of one training image's forward pass (pair mode).
  double macsPerTrainingImage() const {
    return 2 * keypointEncoder_.macsPerImage() + appearanceEncoder_.macsPerImage() + decoder_.macsPerImage();
  }

  /// Forward pass and loss only (no gradients).
  LossParts<T> evaluate(const Tensor<T>& target, const Tensor<T>& reference, const TrainExtras<T>& extras = {}) {
    return run(target, reference, extras, false);
  }

  /// Zeroes the gradients, then forward + backward: parameter gradients of
  /// the total loss are left in parameters()[i]->grad. No update.
  LossParts<T> computeGradients(const Tensor<T>& target, const Tensor<T>& reference,
                                const TrainExtras<T>& extras = {}) {
    return run(target, reference, extras, true);
  }

  /// computeGradients + one Adam update. `adam` must have been built on parameters().
  LossParts<T> trainStep(const Tensor<T>& target, const Tensor<T>& reference, Adam<T>& adam,
                         const TrainExtras<T>& extras = {}) {
    KINEGRAD_CHECK(adam.parameters() == params_, ValueError,
                   "KeypointAutoencoder::trainStep: the optimiser was not built on this model's parameters()");
    const LossParts<T> loss = computeGradients(target, reference, extras);
    adam.step();
    return loss;
  }

  /// Keypoints [n, 1, K, 3] of images [n, S, S, C] (inference).
  const Tensor<T>& keypoints(const Tensor<T>& images, const Tensor<T>* encoderExtra = nullptr) {
    return keypointEncoder_.forward(images, encoderExtra, ws_);
  }

  /// Keypoints of the last training/evaluation forward pass: targets and references.
  const Tensor<T>& targetKeypoints() const { return kpTarget_; }
  const Tensor<T>& referenceKeypoints() const { return kpReference_; }
  /// The reconstruction of the last forward pass.
  const Tensor<T>& reconstruction() const { return decoder_.output(); }


  ConvWorkspace<T>& workspace() { return ws_; }

 private:
  LossParts<T> run(const Tensor<T>& target, const Tensor<T>& reference, const TrainExtras<T>& extras,
                   bool withGradients) {
    checkShape("KeypointAutoencoder", "reference images", reference.shape(), target.shape());
    const int n = target.n(), K = cfg_.numKeypoints;
    KINEGRAD_CHECK(n > 0, SizeError, "KeypointAutoencoder: expected a non-empty batch, got ", target.shape().str());
    // One keypoint-encoder batch of [targets; references].
    stackBatch(target, reference, pair_);
    const Tensor<T>* pairExtra = nullptr;
    if (cfg_.encoderExtraChannels > 0) {
      KINEGRAD_CHECK(extras.encoderExtraTarget && extras.encoderExtraReference, SizeError,
                     "KeypointAutoencoder: expected encoder extra channels for targets and references, got none");
      checkShape("KeypointAutoencoder", "reference extra channels", extras.encoderExtraReference->shape(),
                 extras.encoderExtraTarget->shape());
      stackBatch(*extras.encoderExtraTarget, *extras.encoderExtraReference, pairExtra_);
      pairExtra = &pairExtra_;
    }
    if (withGradients) zeroGradients(params_);
    const Tensor<T>& kp = keypointEncoder_.forward(pair_, pairExtra, ws_);
    splitBatch(kp, n, kpTarget_, kpReference_);
    const Tensor<T>& features = appearanceEncoder_.forward(reference, ws_);
    decoder_.setKeypoints(&kpTarget_, &kpReference_);
    const Tensor<T>& recon = decoder_.forward(kpTarget_, kpReference_, features, reference, extras.decoderExtra, ws_);

    LossParts<T> L;
    dRecon_.resize(recon.shape());
    dRecon_.setZero();
    L.reconstruction = T(cfg_.reconstructionWeight) * sumSquaresLoss(recon, target, withGradients ? &dRecon_ : nullptr);
    if (withGradients && cfg_.reconstructionWeight != 1.0) dRecon_.array() *= T(cfg_.reconstructionWeight);

    const Tensor<T>& heat = keypointEncoder_.heatmaps();
    dHeatExtra_.resize(heat.shape());
    dHeatExtra_.setZero();
    // Both halves of the pair batch count: (1/2n) sum over 2n maps.
    L.sparsity = l1Loss(heat, T(cfg_.heatmapSparsityWeight), withGradients ? &dHeatExtra_ : nullptr);

    // Trajectories of length 2: (reference, target).
    traj_.resize(n, 2, K, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          traj_(i, 0, k, c) = kpReference_(i, 0, k, c);
          traj_(i, 1, k, c) = kpTarget_(i, 0, k, c);
        }
    dTraj_.resize(traj_.shape());
    dTraj_.setZero();
    if (cfg_.separationWeight != 0)
      L.separation = temporalSeparationLoss(traj_, cfg_.separationSigma, T(cfg_.separationWeight),
                                            withGradients ? &dTraj_ : nullptr);
    L.weightDecay = weightDecayLoss(params_, T(cfg_.weightDecay), withGradients && cfg_.weightDecay != 0);

    dKpExtraTarget_.resize(kpTarget_.shape());
    dKpExtraReference_.resize(kpReference_.shape());
    dKpExtraTarget_.setZero();
    dKpExtraReference_.setZero();
    if (extras.keypointLoss) L.keypoint = extras.keypointLoss(kpTarget_, kpReference_, dKpExtraTarget_, dKpExtraReference_);
    L.total = L.reconstruction + L.sparsity + L.separation + L.weightDecay + L.keypoint;
    KINEGRAD_CHECK(std::isfinite(double(L.total)), ValueError,
                   "KeypointAutoencoder: the loss is not finite (reconstruction ", L.reconstruction, ", sparsity ",
                   L.sparsity, ", separation ", L.separation, ", keypoint ", L.keypoint,
                   "); lower the learning rate or check the inputs");
    if (!withGradients) return L;

    decoder_.backward(dRecon_, ws_);
    appearanceEncoder_.backward(decoder_.dFeatures(), ws_);
    // dL/dkeypoints of the pair batch: decoder + separation + caller.
    dKp_.resize(kp.shape());
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          dKp_(i, 0, k, c) = decoder_.dKeypointsTarget()(i, 0, k, c) + dTraj_(i, 1, k, c) + dKpExtraTarget_(i, 0, k, c);
          dKp_(n + i, 0, k, c) =
              decoder_.dKeypointsReference()(i, 0, k, c) + dTraj_(i, 0, k, c) + dKpExtraReference_(i, 0, k, c);
        }
    keypointEncoder_.backward(dKp_, &dHeatExtra_, ws_);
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

  KeypointAutoencoderConfig cfg_;
  KeypointEncoder<T> keypointEncoder_;
  AppearanceEncoder<T> appearanceEncoder_;
  KeypointDecoder<T> decoder_;
  ParameterList<T> params_;
  ConvWorkspace<T> ws_;
  Tensor<T> pair_, pairExtra_, kpTarget_, kpReference_, dRecon_, dHeatExtra_, traj_, dTraj_, dKp_;
  Tensor<T> dKpExtraTarget_, dKpExtraReference_;
};

}  // namespace nn
}  // namespace kinegrad
