#pragma once
// The options of the keypoint autoencoder (keypoint_autoencoder.hpp): its
// architecture, loss weights, seed and thread count, and their validation.

#include <cstdint>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"

namespace kinegrad {
namespace nn {

struct KeypointAutoencoderOptions {
  int image_size = 64;          ///< square input side; image_size / feature_map_size must be a power of 2
  int input_channels = 3;       ///< 3 for RGB, 4 for RGB-D
  int num_keypoints = 3;        ///< K
  int initial_filters = 32;     ///< F: channels at full resolution (doubling per level)
  int feature_map_size = 16;     ///< heat-map and appearance-feature side
  int layers_per_scale = 2;      ///< extra 3x3 convolutions per scale
  double leaky_slope = 0.2;     ///< leaky ReLU slope
  double keypoint_sigma = 1.5;  ///< Gaussian map width (see keypoint_ops.hpp)
  int encoder_extra_channels = 0;  ///< extra keypoint-encoder input channels (multimodal)
  int decoder_extra_channels = 0;  ///< extra decoder input channels at feature_map_size (multimodal)
  /// Give the appearance encoder the coordinate channels too. video_structure does not (false); the
  /// keypoint detector (perception/) was trained and measured with them (docs/experiments.md) and keeps them.
  bool appearance_coordinates = false;
  double reconstruction_weight = 1.0;
  double heatmap_sparsity_weight = 0.0;  ///< weight of (1/n) sum |heat maps|
  double separation_weight = 0.0;       ///< weight of the temporal separation loss
  double separation_sigma = 0.1;        ///< its length scale
  double weight_decay = 0.0;            ///< weight of sum ||kernel||^2
  std::uint64_t seed = 1;              ///< initialisation seed
  int num_threads = 0;                 ///< threads of every op: 0 = OpenMP's maximum; results are fixed per count

  int levels() const {
    int l = 0;
    for (int s = feature_map_size; s < image_size; s *= 2) ++l;
    return l;
  }
  void validate() const {
    KINEGRAD_CHECK(image_size > 0 && feature_map_size > 0 && (feature_map_size << levels()) == image_size, ValueError,
                   "KeypointAutoencoderOptions: image_size / feature_map_size must be a power of two, got ", image_size,
                   " / ", feature_map_size);
    KINEGRAD_CHECK(input_channels > 0 && num_keypoints > 0 && num_keypoints <= kMaxKeypoints && initial_filters > 0 &&
                       layers_per_scale >= 0 && encoder_extra_channels >= 0 && decoder_extra_channels >= 0,
                   ValueError,
                   "KeypointAutoencoderOptions: channel counts must be positive (input_channels=", input_channels,
                   ", num_keypoints=", num_keypoints, ", initial_filters=", initial_filters, ")");
    KINEGRAD_CHECK(keypoint_sigma > 0 && separation_sigma > 0, ValueError,
                   "KeypointAutoencoderOptions: sigmas must be positive");
  }
};

}  // namespace nn
}  // namespace kinegrad
