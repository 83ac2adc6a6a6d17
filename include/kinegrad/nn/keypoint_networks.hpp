#pragma once
// The four networks of the keypoint autoencoder (training: keypoint_autoencoder.hpp).
//
// The keypoint autoencoder of Minderer et al. 2019 (google-research
// video_structure), phase 1 of Bechtle, Das & Meier (arXiv 2011.03882).
//
// Architecture for a S x S input with C channels (S = 64, C = 3 or 4 by
// default), F = initial_filters, L = log2(S / feature_map_size) levels and
// `layers_per_scale` extra convolutions per scale; all 3x3 convolutions use
// TensorFlow 'same' padding and leaky ReLU (slope 0.2):
//
//   ImageEncoder:  CoordConv -> conv3x3 F -> layers_per_scale x conv3x3 F
//                  per level: conv3x3 stride 2 (2x channels) -> layers_per_scale x conv3x3
//                  (F = 32: 32 ch @ 64 px, 64 @ 32, 128 @ 16)
//   KeypointEncoder:   ImageEncoder -> conv1x1 K + softplus (heat maps) -> keypoints
//   AppearanceEncoder: ImageEncoder on the reference image itself, without coordinate channels
//                      as video_structure's unless appearance_coordinates (F 2^L ch at feature_map_size)
//   KeypointDecoder:   [gauss(target kp), ref features, gauss(ref kp), decoder extra, coords]
//                      -> conv1x1 F 2^L -> per level: bilinear x2 (align corners), channels / 2,
//                      layers_per_scale x conv3x3 -> conv1x1 C (linear) -> + reference image
//                      (video_structure's build_image_decoder: no convolution at feature_map_size)
//

#include <algorithm>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/keypoint_autoencoder_options.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"

namespace kinegrad {
namespace nn {

/// A stack of convolutions (3x3, leaky ReLU) from image to features; the caller
/// adds the coordinate channels where they belong (the keypoint encoder's input).
template <class T>
class ImageEncoder {
 public:
  ImageEncoder() = default;
  ImageEncoder(const std::string& name, int in_channels, const KeypointAutoencoderOptions& cfg) {
    int ch = cfg.initial_filters;
    auto conv = [&](int cin, int cout, int stride) {
      Conv2dOptions o;
      o.in_channels = cin;
      o.out_channels = cout;
      o.kernel = 3;
      o.stride = stride;
      o.activation = Activation::LeakyRelu;
      o.slope = cfg.leaky_slope;
      layers_.emplace_back(name + "/conv" + std::to_string(layers_.size()), o);
    };
    conv(in_channels, ch, 1);
    for (int j = 0; j < cfg.layers_per_scale; ++j) conv(ch, ch, 1);
    for (int l = 0; l < cfg.levels(); ++l) {
      conv(ch, 2 * ch, 2);
      ch *= 2;
      for (int j = 0; j < cfg.layers_per_scale; ++j) conv(ch, ch, 1);
    }
    acts_.resize(layers_.size());
  }
  int outChannels() const { return layers_.back().options().out_channels; }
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
  /// d_out (dL/d output, overwritten) -> parameter gradients; the input's
  /// gradient is not formed (the input is data).
  void backward(const Tensor<T>& x, Tensor<T>& d_out, ConvWorkspace<T>& ws) {
    Tensor<T>* g = &d_out;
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
  explicit KeypointEncoder(const KeypointAutoencoderOptions& cfg)
      : cfg_(cfg),
        encoder_("keypoint_encoder", cfg.input_channels + cfg.encoder_extra_channels + 2, cfg),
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
    const Shape want{images.n(), cfg_.image_size, cfg_.image_size, cfg_.input_channels};
    checkShape("KeypointEncoder", "images", images.shape(), want);
    if (cfg_.encoder_extra_channels > 0) {
      KINEGRAD_CHECK(extra != nullptr, SizeError, "KeypointEncoder: expected ", cfg_.encoder_extra_channels,
                     " extra input channels, got none");
      checkShape("KeypointEncoder", "extra channels", extra->shape(),
                 Shape{images.n(), cfg_.image_size, cfg_.image_size, cfg_.encoder_extra_channels});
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
  void backward(const Tensor<T>& d_keypoints, const Tensor<T>* d_heatmaps_extra, ConvWorkspace<T>& ws) {
    heatmapsToKeypointsBackward(heatmaps_, keypoints_, d_keypoints, d_heat_);
    if (d_heatmaps_extra) d_heat_.array() += d_heatmaps_extra->array();
    heat_.backward(encoder_.output(), heatmaps_, d_heat_, &d_features_, ws);
    encoder_.backward(input_, d_features_, ws);
  }
  double macsPerImage() const {
    const Shape in{1, cfg_.image_size, cfg_.image_size, cfg_.input_channels + cfg_.encoder_extra_channels + 2};
    const Shape f{1, cfg_.feature_map_size, cfg_.feature_map_size, encoder_.outChannels()};
    return encoder_.macsPerImage(in) + heat_.macsPerImage(f);
  }

 private:
  static Conv2dOptions heatOptions(const KeypointAutoencoderOptions& cfg, int in) {
    Conv2dOptions o;
    o.in_channels = in;
    o.out_channels = cfg.num_keypoints;
    o.kernel = 1;
    o.activation = Activation::Softplus;
    return o;
  }

  KeypointAutoencoderOptions cfg_;
  ImageEncoder<T> encoder_;
  Conv2d<T> heat_;
  Tensor<T> joined_, input_, heatmaps_, keypoints_, d_heat_, d_features_;
};

/// Reference image -> appearance features at feature_map_size.
template <class T>
class AppearanceEncoder {
 public:
  AppearanceEncoder() = default;
  explicit AppearanceEncoder(const KeypointAutoencoderOptions& cfg)
      : cfg_(cfg), encoder_("appearance_encoder", cfg.input_channels + (cfg.appearance_coordinates ? 2 : 0), cfg) {}
  void initialize(Rng& rng) { encoder_.initialize(rng); }
  void parameters(ParameterList<T>& out) { encoder_.parameters(out); }
  int outChannels() const { return encoder_.outChannels(); }

  const Tensor<T>& forward(const Tensor<T>& images, ConvWorkspace<T>& ws) {
    checkShape("AppearanceEncoder", "images", images.shape(),
               Shape{images.n(), cfg_.image_size, cfg_.image_size, cfg_.input_channels});
    if (cfg_.appearance_coordinates) {
      addCoordChannels(images, input_);
      images_ = &input_;
    } else {
      images_ = &images;
    }
    return encoder_.forward(*images_, ws);
  }
  const Tensor<T>& features() const { return encoder_.output(); }
  /// d_features is overwritten. The images of the last forward must still be alive.
  void backward(Tensor<T>& d_features, ConvWorkspace<T>& ws) {
    KINEGRAD_CHECK(images_ != nullptr, ValueError, "AppearanceEncoder::backward: no forward pass before it");
    encoder_.backward(*images_, d_features, ws);
  }
  double macsPerImage() const {
    return encoder_.macsPerImage(Shape{1, cfg_.image_size, cfg_.image_size,
                                       cfg_.input_channels + (cfg_.appearance_coordinates ? 2 : 0)});
  }

 private:
  KeypointAutoencoderOptions cfg_;
  ImageEncoder<T> encoder_;
  Tensor<T> input_;
  const Tensor<T>* images_ = nullptr;
};

/// Gaussian maps of target and reference keypoints + reference features ->
/// image, added to the reference frame.
template <class T>
class KeypointDecoder {
 public:
  KeypointDecoder() = default;
  KeypointDecoder(const KeypointAutoencoderOptions& cfg, int feature_channels) : cfg_(cfg) {
    feature_channels_ = feature_channels;
    const int K = cfg.num_keypoints;
    in_channels_ = 2 * K + feature_channels + cfg.decoder_extra_channels + 2;
    int ch = feature_channels;
    auto conv = [&](int cin, int cout, int k, Activation act) {
      Conv2dOptions o;
      o.in_channels = cin;
      o.out_channels = cout;
      o.kernel = k;
      o.activation = act;
      o.slope = cfg.leaky_slope;
      steps_.push_back(int(convs_.size()));
      convs_.emplace_back("decoder/conv" + std::to_string(convs_.size()), o);
    };
    conv(in_channels_, ch, 1, Activation::LeakyRelu);
    int prev = ch;
    // video_structure's build_image_decoder: per level, upsample first, then the extra
    // convolutions at the new scale with half the channels; none at feature_map_size.
    for (int l = 0; l < cfg.levels(); ++l) {
      steps_.push_back(kUpsample);
      ch = std::max(1, ch / 2);
      for (int j = 0; j < cfg.layers_per_scale; ++j) {
        conv(prev, ch, 3, Activation::LeakyRelu);
        prev = ch;
      }
    }
    conv(prev, cfg.input_channels, 1, Activation::None);
    acts_.resize(steps_.size());
  }
  void initialize(Rng& rng) {
    for (auto& c : convs_) c.initialize(rng);
  }
  void parameters(ParameterList<T>& out) {
    for (auto& c : convs_) c.parameters(out);
  }

  const Tensor<T>& forward(const Tensor<T>& kp_target, const Tensor<T>& kp_reference, const Tensor<T>& features,
                           const Tensor<T>& reference, const Tensor<T>* extra, ConvWorkspace<T>& ws) {
    const int n = reference.n(), fm = cfg_.feature_map_size;
    checkShape("KeypointDecoder", "target keypoints", kp_target.shape(), keypointShape(n, cfg_.num_keypoints));
    checkShape("KeypointDecoder", "reference keypoints", kp_reference.shape(), keypointShape(n, cfg_.num_keypoints));
    checkShape("KeypointDecoder", "reference features", features.shape(), Shape{n, fm, fm, feature_channels_});
    if (cfg_.decoder_extra_channels > 0) {
      KINEGRAD_CHECK(extra != nullptr, SizeError, "KeypointDecoder: expected ", cfg_.decoder_extra_channels,
                     " extra input channels, got none");
      checkShape("KeypointDecoder", "extra channels", extra->shape(), Shape{n, fm, fm, cfg_.decoder_extra_channels});
    } else {
      extra = nullptr;
    }
    keypointsToGaussianMaps(kp_target, fm, fm, cfg_.keypoint_sigma, gauss_target_);
    keypointsToGaussianMaps(kp_reference, fm, fm, cfg_.keypoint_sigma, gauss_reference_);
    concatChannels<T>({&gauss_target_, &features, &gauss_reference_, extra}, joined_);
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
  const Tensor<T>& gaussianTarget() const { return gauss_target_; }

  /// d_output (overwritten) -> parameter gradients and dL/d(target kp,
  /// reference kp, features).
  void backward(Tensor<T>& d_output, ConvWorkspace<T>& ws) {
    Tensor<T>* g = &d_output;
    for (std::size_t s = steps_.size(); s-- > 0;) {
      const Tensor<T>& in = s ? acts_[s - 1] : input_;
      Tensor<T>* next = (g == &grad_[0]) ? &grad_[1] : &grad_[0];
      if (steps_[s] == kUpsample)
        resizeBilinearBackward(*g, in.shape(), *next);
      else
        convs_[std::size_t(steps_[s])].backward(in, acts_[s], *g, next, ws);
      g = next;
    }
    const int K = cfg_.num_keypoints;
    concatChannelsBackward<T>(*g, {{&d_gauss_target_, K}, {&d_features_, feature_channels_}, {&d_gauss_reference_, K},
                                   {nullptr, cfg_.decoder_extra_channels}, {nullptr, 2}});
    keypointsToGaussianMapsBackward(kpTarget(), cfg_.keypoint_sigma, d_gauss_target_, d_kp_target_);
    keypointsToGaussianMapsBackward(kpReference(), cfg_.keypoint_sigma, d_gauss_reference_, d_kp_reference_);
  }
  Tensor<T>& dKeypointsTarget() { return d_kp_target_; }
  Tensor<T>& dKeypointsReference() { return d_kp_reference_; }
  Tensor<T>& dFeatures() { return d_features_; }

  /// The keypoints the last forward used (kept for backward).
  void setKeypoints(const Tensor<T>* target, const Tensor<T>* reference) {
    kp_target_ = target;
    kp_reference_ = reference;
  }
  double macsPerImage() const {
    const int fm = cfg_.feature_map_size;
    Shape in{1, fm, fm, in_channels_};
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
  const Tensor<T>& kpTarget() const { return *kp_target_; }
  const Tensor<T>& kpReference() const { return *kp_reference_; }

  KeypointAutoencoderOptions cfg_;
  int feature_channels_ = 0, in_channels_ = 0;
  std::vector<Conv2d<T>> convs_;
  std::vector<int> steps_;  // conv index, or kUpsample
  std::vector<Tensor<T>> acts_;
  Tensor<T> gauss_target_, gauss_reference_, joined_, input_, output_, grad_[2];
  Tensor<T> d_gauss_target_, d_gauss_reference_, d_features_, d_kp_target_, d_kp_reference_;
  const Tensor<T>* kp_target_ = nullptr;
  const Tensor<T>* kp_reference_ = nullptr;
};

}  // namespace nn
}  // namespace kinegrad
