#pragma once
// The phase-1 keypoint detector of Bechtle, Das & Meier (arXiv 2011.03882):
// a keypoint encoder trained on RGB-D pairs of the same sequence, vision-only
// (Minderer et al. 2019) or multimodal (the kinematic feature map o_kin and the
// kinematic-consistency loss L_kin), run at test time from vision alone.
//
//   perception::TrainDetectorOptions opt;             // fast defaults (see docs/experiments.md)
//   opt.multimodal = true;
//   auto robot = robots::iiwa14();
//   auto result = perception::trainDetector(dataset, opt, &robot);
//   result.detector.save("detector.kgw");
//   auto det = perception::KeypointDetector::load("detector.kgw");
//   std::vector<perception::DetectedKeypoint> kps = det.detect(rgb, depth);
//
// Pixel convention (as PinholeCamera): pixel (0, 0) is centred at (u, v) = (0, 0)
// and covers [-0.5, 0.5)²; u grows to the right, v down. The network's [-1, 1]
// grid maps the image's outer pixel edges to ±1: u = (x + 1) W / 2 − 0.5,
// v = (1 − y) H / 2 − 0.5.
//
// Depth of a keypoint: the median of the valid depths (finite, > 0 and closer
// than the far plane less kBackgroundMargin) in the (2r+1)² window around the
// nearest pixel (r = DetectorOptions::depth_window_radius); no valid depth →
// valid = false and depth NaN (never the far plane).
//
// The network (detector_network.hpp): ImageEncoder (nn/) → fusion with o_kin
// → 3×3 fusion conv → 1×1 softplus heat maps → keypoints. Fusion variants:
//  * FeatureAdd (the paper's o_joint = o_visual + o_kin): o_kin, a Gaussian blob
//    at the end-effector's projection rendered at the feature-map resolution,
//    goes through a learned 1×1 projection (1 → C channels) and is added to
//    the encoder's features.
//  * InputConcat: o_kin at the input resolution is concatenated to the RGB-D
//    input as one more channel.
// Samples without joint angles (and detection from vision alone) use o_kin = 0.
//
// The detector file is one checksummed weight file (nn/weights_file.hpp
// format) whose first tensor, "detector/config", holds the configuration (see
// docs/nn_weights.md); KeypointDetector::load validates all of it before use.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/scene/data_collection.hpp"  // Dataset, Sample (data types; moving to data/)
#include "kinegrad/scene/image.hpp"

namespace kinegrad {
namespace perception {

using RgbImage = scene::RgbImage;
using DepthImage = scene::DepthImage;
using LabelImage = scene::LabelImage;

enum class FusionVariant {
  FeatureAdd,   ///< o_kin through a learned 1×1 projection, added to the encoder's feature map
  InputConcat,  ///< o_kin concatenated to the input image as one more channel
};
inline const char* toString(FusionVariant f) { return f == FusionVariant::FeatureAdd ? "feature-add" : "input-concat"; }

/// Everything the network and its inference need; stored in the detector file.
struct DetectorOptions {
  int image_size = 64;           ///< square input side (the training camera's width = height)
  int num_keypoints = 3;         ///< K
  bool use_depth = true;         ///< RGB-D input (4 channels); false: RGB only
  int initial_filters = 8;       ///< F: encoder channels at full resolution (doubling per level)
  int feature_map_size = 16;     ///< heat-map side; image_size / feature_map_size a power of 2
  int layers_per_scale = 1;      ///< extra 3×3 convolutions per scale
  double keypoint_sigma = 1.5;   ///< decoder Gaussian-map width (feature-map pixels)
  bool kinematic_branch = false; ///< has the o_kin input (trained multimodal)
  FusionVariant fusion = FusionVariant::FeatureAdd;
  double kinematic_sigma = 1.0;  ///< o_kin blob width, in feature-map pixels (scaled to input pixels for InputConcat)
  double depth_near = 0.5;       ///< input normalisation: depth clamped to [near, far] and mapped to [-0.5, 0.5]
  double depth_far = 4.0;        ///< holes and background enter as depth_far
  int depth_window_radius = 1;   ///< depth lookup window (2r+1)² around the keypoint's pixel
  double far_plane = 10.0;       ///< the data's background depth (values ≥ far_plane − kBackgroundMargin are background)

  int inputChannels() const { return use_depth ? 4 : 3; }
  /// Throws ValueError naming the first field out of range.
  inline void validate() const;
};

/// Depths at or beyond far_plane − kBackgroundMargin are background, not measurements.
constexpr double kBackgroundMargin = 1e-3;

/// One detected keypoint, in pixels of the input image (see the pixel convention above).
struct DetectedKeypoint {
  double u = 0, v = 0;
  double depth = std::numeric_limits<double>::quiet_NaN();  ///< metres; NaN when !valid
  double intensity = 0;   ///< the keypoint's heat-map mass relative to the strongest (0..1]
  bool valid = false;     ///< depth was read from at least one valid pixel
};

/// The end-effector's projection (u, v in pixels, depth in metres): the input of o_kin.
struct EndEffectorPixel {
  double u = 0, v = 0, depth = 0;
};

/// The end-effector's projection at q: FK of `robot` to `ee_link`, then `camera`.
/// Throws ValueError when q has the wrong size or is not finite, or the end-effector is behind the camera.
inline EndEffectorPixel endEffectorPixel(const Model<double>& robot, int ee_link, const PinholeCamera& camera,
                                  const Eigen::VectorXd& q);

namespace detail {
template <class T>
class DetectorNetwork;
}

/// A trained keypoint encoder and everything inference needs. Movable, not copyable;
/// detect() is not thread-safe (it reuses the network's buffers).
class KeypointDetector {
 public:
  /// A freshly initialised (untrained) detector; the camera's size must be image_size².
  KeypointDetector(const DetectorOptions& options, const PinholeCamera& camera, std::uint64_t seed = 1);
  KeypointDetector(KeypointDetector&&) noexcept;
  KeypointDetector& operator=(KeypointDetector&&) noexcept;
  ~KeypointDetector();

  /// K keypoints of one RGB-D frame, from vision alone (o_kin = 0), or with the
  /// kinematic map at `ee` when given (only for a detector with kinematic_branch).
  /// Throws SizeError for a wrong image size or channel count, ValueError for NaN depth
  /// pixels that are not holes (NaN counts as a hole) — see docs/cli.md.
  std::vector<DetectedKeypoint> detect(const RgbImage& rgb, const DepthImage& depth,
                                       const EndEffectorPixel* ee = nullptr);
  /// Many frames at once (faster); the same results as detect() frame by frame.
  std::vector<std::vector<DetectedKeypoint>> detectBatch(const std::vector<const RgbImage*>& rgb,
                                                         const std::vector<const DepthImage*>& depth,
                                                         const std::vector<EndEffectorPixel>* ee = nullptr);

  const DetectorOptions& options() const { return options_; }
  const PinholeCamera& camera() const { return camera_; }
  int numKeypoints() const { return options_.num_keypoints; }
  int imageSize() const { return options_.image_size; }

  /// One file: configuration + camera + weights (atomic write).
  void save(const std::string& path) const;
  /// Validates the whole file (format, checksum, configuration, camera, every tensor) before use;
  /// FileError naming the file and the problem otherwise.
  static KeypointDetector load(const std::string& path);

  detail::DetectorNetwork<float>& network() { return *net_; }

 private:
  DetectorOptions options_;
  PinholeCamera camera_;
  std::unique_ptr<detail::DetectorNetwork<float>> net_;
};

/// Robust depth at (u, v): median of the valid depths in the (2r+1)² window around
/// the nearest pixel; NaN when there is none (holes: ≤ 0 or NaN; background: ≥ far_plane − kBackgroundMargin).
inline double lookupDepth(const DepthImage& depth, double u, double v, int radius, double far_plane);

/// Reported by trainDetector every TrainDetectorOptions::progress_every steps (and at the end).
struct TrainProgress {
  int step = 0, steps = 0;
  double reconstruction = 0, sparsity = 0, separation = 0, kinematic = 0, total = 0;  ///< means since the last report
  double images_per_second = 0;  ///< training images (targets) per second, since the start
  double eta_seconds = 0;
};

struct TrainDetectorOptions {
  DetectorOptions network;            ///< architecture and normalisation (kinematic_branch is set from `multimodal`)
  bool multimodal = false;            ///< o_kin + L_kin (needs the robot); false: the vision-only baseline
  double proprio_share = 1.0;         ///< fraction of training samples carrying joint angles (multimodal only)
  int steps = 1500;                   ///< Adam steps
  int batch_size = 8;                 ///< (reference, target) pairs per step
  double learning_rate = 2e-3;        ///< Adam step size (cosine-decayed to 10 % over the run)
  double clip_norm = 1.0;             ///< per-tensor gradient-norm clip (0: off)
  double sparsity_weight = 0.02;      ///< λ_spa: heat-map L1 sparsity
  double separation_weight = 0.5;     ///< λ_sep: temporal separation
  double separation_sigma = 0.1;      ///< its length scale (grid units)
  double kinematic_weight = 0.5;      ///< λ_kin
  double kinematic_depth_scale = 0.5; ///< L_kin depth residual divided by this (metres per grid unit)
  double weight_decay = 1e-5;
  int max_pair_offset = 0;            ///< |target − reference| frame offset ≤ this; 0: any two frames of a sequence
  std::uint64_t seed = 1;             ///< initialisation, pairs, proprioception flags
  int threads = 0;                    ///< nn threads (0: nn default)
  int progress_every = 50;            ///< report period (steps); also the loss-curve resolution
  std::function<void(const TrainProgress&)> progress;  ///< optional callback
  double plateau_tolerance = 0.03;    ///< converged when the last 20 % of steps improve the mean loss by < this fraction over the 20 % before
};

struct TrainDetectorResult {
  KeypointDetector detector;
  optim::Status status = optim::Status::MaxIterations;  ///< CostChangeTooSmall: loss plateau reached
  std::string message;
  std::vector<TrainProgress> history;  ///< the loss curve (one entry per report)
  double seconds = 0;
  bool converged() const { return optim::isConverged(status); }
};

/// Trains a detector on `dataset` (RGB-D frames in sequences; ≥ 2 frames in some sequence).
/// `robot` (its ee link is dataset.ee_link) is needed when multimodal. Throws ValueError for
/// an empty data set, missing images, mismatched sizes, or bad options.
inline TrainDetectorResult trainDetector(const scene::Dataset& dataset, const TrainDetectorOptions& options,
                                  const Model<double>* robot = nullptr);

}  // namespace perception
}  // namespace kinegrad
