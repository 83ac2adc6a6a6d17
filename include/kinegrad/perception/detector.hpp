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
//   io::saveDetector("detector.kgw", result.detector);      // io/detector_file.hpp
//   auto det = io::loadDetector("detector.kgw");
//   std::vector<perception::DetectedKeypoint> kps = det.detect(rgb, depth);
//
// Pixel convention (as PinholeCamera): pixel (0, 0) is centred at (u, v) = (0, 0)
// and covers [-0.5, 0.5)²; u grows to the right, v down. The network's [-1, 1]
// grid (nn/keypoint_ops.hpp) puts ±1 at the centres of the outer pixels (align
// corners): u = (x + 1)(W − 1) / 2, v = (1 − y)(H − 1) / 2.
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
// Detector files (one checksummed weight file with the configuration as its
// first tensor) are read and written by io/detector_file.hpp.

#include <Eigen/Core>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/nn/losses.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/perception/detector_network.hpp"
#include "kinegrad/data/dataset.hpp"
#include "kinegrad/data/image.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace perception {

enum class FusionVariant {
  FeatureAdd,   ///< o_kin through a learned 1×1 projection, added to the encoder's feature map
  InputConcat,  ///< o_kin concatenated to the input image as one more channel
};
inline const char* toString(FusionVariant f) { return f == FusionVariant::FeatureAdd ? "feature-add" : "input-concat"; }

/// Which frames the rigidity loss compares (TrainDetectorOptions::rigidity_pairs).
enum class RigidityPairs {
  Sequence,  ///< the two frames of each (target, reference) pair, one sequence (rigidityLoss)
  Batch,     ///< every two frames of the batch, any sequences: one grasp per data set (rigidityLossAcrossBatch)
};
inline const char* toString(RigidityPairs p) { return p == RigidityPairs::Sequence ? "sequence" : "batch"; }

/// Everything the network and its inference need; stored in the detector file.
struct DetectorOptions {
  int image_size = 64;           ///< square input side (the training camera's width = height)
  int num_keypoints = 3;         ///< K
  bool use_depth = true;         ///< RGB-D input (4 channels); false: RGB only
  /// F: encoder channels at full resolution (doubling per level). 16 since session 20 (8 before):
  /// docs/experiments.md, "A wider encoder and the rigidity loss".
  int initial_filters = 16;
  int feature_map_size = 16;     ///< heat-map side; image_size / feature_map_size a power of 2
  int layers_per_scale = 0;      ///< extra 3×3 convolutions per scale (0: the fast default, see docs/experiments.md)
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

  /// The encoder's parameters (what a detector file stores, io/detector_file.hpp).
  const nn::ParameterList<float>& parameters() const { return net_->params; }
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
  double rigidity = 0;  ///< the rigidity loss (included in total; 0 when off)
  double metric_separation = 0;  ///< the metric separation loss (included in total; 0 when off)
  double images_per_second = 0;  ///< training images (targets) per second, since the start
  double eta_seconds = 0;
};

struct TrainDetectorOptions {
  DetectorOptions network;            ///< architecture and normalisation (kinematic_branch is set from `multimodal`)
  bool multimodal = false;            ///< o_kin + L_kin (needs the robot); false: the vision-only baseline
  double proprio_share = 1.0;         ///< fraction of training samples carrying joint angles (multimodal only)
  int steps = 6000;                   ///< Adam steps (the loss plateaus by then at 64×64 with map share 0.5; 1500 is too few for it)
  int batch_size = 8;                 ///< (reference, target) pairs per step
  double learning_rate = 3e-3;        ///< Adam step size (cosine-decayed to 10 % over the run)
  double clip_norm = 1.0;             ///< per-tensor gradient-norm clip (0: off)
  double sparsity_weight = 0.002;     ///< λ_spa: heat-map L1 sparsity (per-image sum, batch mean)
  double separation_weight = 0.5;     ///< λ_sep: temporal separation
  double separation_sigma = 0.1;      ///< its length scale (grid units)
  /// λ of nn::spatialSeparationLoss on each frame's keypoints: pushes keypoints closer than
  /// about spatial_separation_sigma apart in the image. The temporal term cannot do this for
  /// keypoints on one rigid object, which move alike (docs/experiments.md, "spatial separation").
  double spatial_separation_weight = 0.0;
  double spatial_separation_sigma = 0.1;  ///< its length scale (grid units)
  double kinematic_weight = 0.5;      ///< λ_kin
  double kinematic_depth_scale = 0.5; ///< L_kin depth residual divided by this (metres per grid unit)
  /// L_kin hinge radius (grid units, [-1, 1] across the image; 0.15 ≈ 4.7 px at 64×64): keypoints
  /// within it of s_ee are not pulled further. 0: the paper's squared distance, which pulls every
  /// keypoint onto the end-effector (docs/experiments.md, "L_kin with a hinge").
  double kinematic_radius = 0.15;
  /// λ_rig of the rigidity loss (perception::rigidityLoss; multimodal only): each keypoint,
  /// back-projected with its depth into the end-effector frame, should be the same point in the
  /// two frames of a pair. 0: off (the paper's losses only).
  double rigidity_weight = 2.0;
  double rigidity_scale = 1.0;        ///< metres per unit of its residual (≈ one grid unit at 2 m, 64 px)
  double rigidity_robust = 0.05;      ///< its Cauchy scale, in units of rigidity_scale (0.05: 5 cm)
  /// The frames it compares: Sequence, the two frames of each pair (one sequence, so only the
  /// wrist's motion between them); Batch, every two frames of the batch across sequences, which
  /// also sees a keypoint sliding over the object between configurations and assumes that the
  /// data set holds one grasp (docs/experiments.md, "Rigidity across the batch").
  RigidityPairs rigidity_pairs = RigidityPairs::Sequence;
  /// λ_rig of the late steps (< 0: off, rigidity_weight throughout). From the fraction
  /// `rigidity_ramp_start` of the steps λ_rig rises linearly, over the next tenth of the steps,
  /// from rigidity_weight to this, and stays there: a strong pull once the keypoints have
  /// settled on the object, where from the start it pulls them onto whatever is rigid to the
  /// end-effector, the gripper included (docs/experiments.md, "Where the rigid error comes from").
  double rigidity_final_weight = -1.0;
  double rigidity_ramp_start = 0.5;
  /// λ_sep3 of the metric separation loss (perception::metricSeparationLoss; multimodal only):
  /// keypoints back-projected with their depth at least `metric_separation_distance` apart.
  double metric_separation_weight = 0.0;
  double metric_separation_distance = 0.03;  ///< d₀ (metres; the distinct goal of docs/experiments.md)
  double kinematic_anneal = 1.0;      ///< λ_kin held for this fraction of the steps, then decayed linearly to 0 (1: constant)
  /// Of the training samples that carry joint angles, the fraction (drawn per sample and step,
  /// seeded) that also get o_kin in the input; L_kin applies to all of them. Below 1, the
  /// encoder must place its keypoints from vision alone on the other samples under L_kin,
  /// which is the test-time condition (docs/experiments.md, "o_kin dropout").
  double kinematic_map_share = 0.5;
  /// Fraction of the steps over which that share falls linearly from 1 to kinematic_map_share
  /// (0: constant from the start). o_kin first bootstraps the keypoints onto the end-effector.
  double kinematic_map_warmup = 0.0;
  /// Multimodal only: also give the training decoder a Gaussian map of every link origin
  /// (FK + camera, one channel per link, for the target and the reference frame), so the
  /// arm's own motion is explained by proprioception and the keypoints are left to the
  /// object. Training only: the detector (the encoder) and its file are unchanged.
  bool arm_maps = false;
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
inline TrainDetectorResult trainDetector(const Dataset& dataset, const TrainDetectorOptions& options,
                                  const Model<double>* robot = nullptr);

// ---------------------------------------------------------------------------
// Implementation

inline void DetectorOptions::validate() const {
  KINEGRAD_CHECK(image_size >= 4 && image_size <= 4096, ValueError, "DetectorOptions: image_size must be in 4..4096, got ",
                 image_size);
  KINEGRAD_CHECK(num_keypoints >= 1 && num_keypoints <= 64, ValueError,
                 "DetectorOptions: num_keypoints must be in 1..64, got ", num_keypoints);
  KINEGRAD_CHECK(initial_filters >= 1 && initial_filters <= 256, ValueError,
                 "DetectorOptions: initial_filters must be in 1..256, got ", initial_filters);
  KINEGRAD_CHECK(layers_per_scale >= 0 && layers_per_scale <= 8, ValueError,
                 "DetectorOptions: layers_per_scale must be in 0..8, got ", layers_per_scale);
  int fm = feature_map_size;
  while (fm > 0 && fm < image_size) fm *= 2;
  KINEGRAD_CHECK(feature_map_size >= 2 && fm == image_size, ValueError,
                 "DetectorOptions: image_size / feature_map_size must be a power of two, got ", image_size, " / ",
                 feature_map_size);
  KINEGRAD_CHECK(std::isfinite(keypoint_sigma) && keypoint_sigma > 0 && std::isfinite(kinematic_sigma) &&
                     kinematic_sigma > 0,
                 ValueError, "DetectorOptions: keypoint_sigma and kinematic_sigma must be positive, got ",
                 keypoint_sigma, ", ", kinematic_sigma);
  KINEGRAD_CHECK(std::isfinite(depth_near) && std::isfinite(depth_far) && 0 <= depth_near && depth_near < depth_far,
                 ValueError, "DetectorOptions: need 0 <= depth_near < depth_far, got ", depth_near, ", ", depth_far);
  KINEGRAD_CHECK(depth_window_radius >= 0 && depth_window_radius <= 16, ValueError,
                 "DetectorOptions: depth_window_radius must be in 0..16, got ", depth_window_radius);
  KINEGRAD_CHECK(std::isfinite(far_plane) && far_plane > 0, ValueError,
                 "DetectorOptions: far_plane must be positive, got ", far_plane);
}

inline EndEffectorPixel endEffectorPixel(const Model<double>& robot, int ee_link, const PinholeCamera& camera,
                                         const Eigen::VectorXd& q) {
  KINEGRAD_CHECK(q.size() == robot.nq(), SizeError, "endEffectorPixel: q: expected ", robot.nq(), " values, got ",
                 q.size());
  KINEGRAD_CHECK(q.allFinite(), ValueError, "endEffectorPixel: q is not finite");
  KINEGRAD_CHECK(ee_link >= 0 && ee_link < robot.numLinks(), LookupError, "endEffectorPixel: link index ", ee_link,
                 " out of range [0, ", robot.numLinks(), ")");
  Data<double> data(robot);
  forwardKinematics(robot, data, q);
  const Projection<double> p = camera.project(Eigen::Vector3d(data.world_T_link[size_t(ee_link)].t));
  KINEGRAD_CHECK(p.in_front, ValueError, "endEffectorPixel: the end-effector is behind the camera");
  return EndEffectorPixel{p.uvd.x(), p.uvd.y(), p.uvd.z()};
}

inline double lookupDepth(const DepthImage& depth, double u, double v, int radius, double far_plane) {
  KINEGRAD_CHECK(depth.channels == 1 && !depth.empty(), SizeError, "lookupDepth: expected a 1-channel depth image, got ",
                 depth.channels, " channel(s), ", depth.width, "x", depth.height);
  if (!std::isfinite(u) || !std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
  const int cx = int(std::lround(u)), cy = int(std::lround(v));
  double window[33 * 33];
  int n = 0;
  const int r = std::min(std::max(radius, 0), 16);
  for (int y = cy - r; y <= cy + r; ++y)
    for (int x = cx - r; x <= cx + r; ++x) {
      if (!depth.contains(x, y)) continue;
      const double d = depth(x, y);
      if (std::isfinite(d) && d > 0 && d < far_plane - kBackgroundMargin) window[n++] = d;
    }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  // Median (the lower middle value for an even count: always a measured depth).
  std::nth_element(window, window + (n - 1) / 2, window + n);
  return window[(n - 1) / 2];
}

namespace detail {

inline EncoderShape encoderShape(const DetectorOptions& o) {
  EncoderShape s;
  s.image_size = o.image_size;
  s.channels = o.inputChannels();
  s.num_keypoints = o.num_keypoints;
  s.initial_filters = o.initial_filters;
  s.feature_map_size = o.feature_map_size;
  s.layers_per_scale = o.layers_per_scale;
  s.kinematic_branch = o.kinematic_branch;
  s.feature_add = o.fusion == FusionVariant::FeatureAdd;
  return s;
}

/// Depth as the network and L_kin see it: holes (≤ 0, NaN) and background → depth_far, then clamped.
inline double clampedDepth(double d, const DetectorOptions& o) {
  if (!(d > 0) || !(d < o.far_plane - kBackgroundMargin)) return o.depth_far;
  return std::min(std::max(d, o.depth_near), o.depth_far);
}

/// Checks one frame's images; `what` names the frame in messages.
inline void checkFrame(const RgbImage& rgb, const DepthImage& depth, const DetectorOptions& o, const std::string& what) {
  KINEGRAD_CHECK(!rgb.empty() && rgb.channels == 3, SizeError, what, ": RGB image: expected 3 channels, got ",
                 rgb.empty() ? 0 : rgb.channels, rgb.empty() ? " (no image)" : "");
  KINEGRAD_CHECK(rgb.width == o.image_size && rgb.height == o.image_size, SizeError, what,
                 ": RGB image: expected ", o.image_size, "x", o.image_size, " (the detector's camera), got ", rgb.width,
                 "x", rgb.height);
  KINEGRAD_CHECK(rgb.pixels.size() == size_t(rgb.width) * size_t(rgb.height) * 3, SizeError, what,
                 ": RGB image: pixel buffer has ", rgb.pixels.size(), " values, expected ",
                 size_t(rgb.width) * size_t(rgb.height) * 3);
  KINEGRAD_CHECK(!depth.empty() && depth.channels == 1, SizeError, what, ": depth image: expected 1 channel, got ",
                 depth.empty() ? 0 : depth.channels, depth.empty() ? " (no image)" : "");
  KINEGRAD_CHECK(depth.width == o.image_size && depth.height == o.image_size, SizeError, what,
                 ": depth image: expected ", o.image_size, "x", o.image_size, ", got ", depth.width, "x",
                 depth.height);
  KINEGRAD_CHECK(depth.pixels.size() == size_t(depth.width) * size_t(depth.height), SizeError, what,
                 ": depth image: pixel buffer has ", depth.pixels.size(), " values, expected ",
                 size_t(depth.width) * size_t(depth.height));
  for (float d : depth.pixels)
    KINEGRAD_CHECK(!std::isinf(d) || d > 0, ValueError, what, ": depth image contains -inf");
}

/// Writes frame (rgb, depth) as image i of x ([n, S, S, C]: rgb / 255 − 0.5, depth mapped from
/// [near, far] to [-0.5, 0.5]) and, when given, its clamped depth in metres into image i of depth_metres.
template <class T>
void fillInput(const RgbImage& rgb, const DepthImage& depth, const DetectorOptions& o, nn::Tensor<T>& x, int i,
               nn::Tensor<T>* depth_metres = nullptr) {
  const int S = o.image_size;
  const double span = o.depth_far - o.depth_near;
  for (int r = 0; r < S; ++r)
    for (int c = 0; c < S; ++c) {
      for (int ch = 0; ch < 3; ++ch) x(i, r, c, ch) = T(rgb(c, r, ch) / 255.0 - 0.5);
      const double d = clampedDepth(depth(c, r), o);
      if (o.use_depth) x(i, r, c, 3) = T((d - o.depth_near) / span - 0.5);
      if (depth_metres) (*depth_metres)(i, r, c, 0) = T(d);
    }
}

/// o_kin of image i at the end-effector pixel (input pixels), at the encoder's map size.
template <class T>
void fillKinematicMap(const EndEffectorPixel& ee, const DetectorOptions& o, int map_size, nn::Tensor<T>& out, int i) {
  // Align-corners grids: input pixel u ↔ map pixel u (m − 1) / (S − 1).
  const double s = double(map_size - 1) / double(o.image_size - 1);
  const double sigma = o.kinematic_sigma * double(map_size) / double(o.feature_map_size);
  renderBlob(ee.u * s, ee.v * s, sigma, map_size, out, i);
}

/// Grid coordinates (align corners) of input pixel (u, v).
inline KinematicTarget kinematicTarget(const EndEffectorPixel& ee, int image_size) {
  KinematicTarget t;
  t.x = 2.0 * ee.u / (image_size - 1) - 1.0;
  t.y = 1.0 - 2.0 * ee.v / (image_size - 1);
  t.depth = ee.depth;
  t.present = true;
  return t;
}

}  // namespace detail

inline KeypointDetector::KeypointDetector(const DetectorOptions& options, const PinholeCamera& camera,
                                          std::uint64_t seed)
    : options_((options.validate(), options)), camera_(camera) {
  KINEGRAD_CHECK(camera.width() == options.image_size && camera.height() == options.image_size, SizeError,
                 "KeypointDetector: camera is ", camera.width(), "x", camera.height(), ", expected ", options.image_size,
                 "x", options.image_size, " (DetectorOptions::image_size)");
  net_ = std::make_unique<detail::DetectorNetwork<float>>(detail::encoderShape(options));
  Rng rng(seed);
  net_->encoder.initialize(rng);
}
inline KeypointDetector::KeypointDetector(KeypointDetector&&) noexcept = default;
inline KeypointDetector& KeypointDetector::operator=(KeypointDetector&&) noexcept = default;
inline KeypointDetector::~KeypointDetector() = default;

inline std::vector<std::vector<DetectedKeypoint>> KeypointDetector::detectBatch(
    const std::vector<const RgbImage*>& rgb, const std::vector<const DepthImage*>& depth,
    const std::vector<EndEffectorPixel>* ee) {
  const int n = int(rgb.size());
  KINEGRAD_CHECK(depth.size() == rgb.size(), SizeError, "KeypointDetector::detect: expected ", rgb.size(),
                 " depth images, got ", depth.size());
  KINEGRAD_CHECK(!ee || ee->size() == rgb.size(), SizeError, "KeypointDetector::detect: expected ", rgb.size(),
                 " end-effector pixels, got ", ee ? ee->size() : 0);
  KINEGRAD_CHECK(!ee || options_.kinematic_branch, ValueError,
                 "KeypointDetector::detect: an end-effector pixel was given, but this detector was trained "
                 "vision-only (no kinematic input)");
  std::vector<std::vector<DetectedKeypoint>> out(static_cast<size_t>(n));
  if (n == 0) return out;
  const int S = options_.image_size, K = options_.num_keypoints;
  nn::Tensor<float> x(n, S, S, options_.inputChannels()), kin;
  for (int i = 0; i < n; ++i) {
    KINEGRAD_CHECK(rgb[size_t(i)] && depth[size_t(i)], ValueError, "KeypointDetector::detect: frame ", i,
                   ": null image");
    detail::checkFrame(*rgb[size_t(i)], *depth[size_t(i)], options_,
                       n == 1 ? std::string("KeypointDetector::detect") : "KeypointDetector::detect: frame " + std::to_string(i));
    detail::fillInput(*rgb[size_t(i)], *depth[size_t(i)], options_, x, i);
  }
  const int m = net_->encoder.kinematicMapSize();
  if (ee && m > 0) {
    kin.resize(n, m, m, 1);
    for (int i = 0; i < n; ++i) {
      const EndEffectorPixel& e = (*ee)[size_t(i)];
      KINEGRAD_CHECK(std::isfinite(e.u) && std::isfinite(e.v) && std::isfinite(e.depth), ValueError,
                     "KeypointDetector::detect: end-effector pixel ", i, " is not finite");
      detail::fillKinematicMap(e, options_, m, kin, i);
    }
  }
  const nn::Tensor<float>& kp = net_->encoder.forward(x, ee && m > 0 ? &kin : nullptr, net_->ws);
  for (int i = 0; i < n; ++i) {
    out[size_t(i)].resize(size_t(K));
    for (int k = 0; k < K; ++k) {
      DetectedKeypoint& d = out[size_t(i)][size_t(k)];
      d.u = (double(kp(i, 0, k, 0)) + 1.0) * 0.5 * (S - 1);
      d.v = (1.0 - double(kp(i, 0, k, 1))) * 0.5 * (S - 1);
      d.intensity = double(kp(i, 0, k, 2));
      // A healthy network maps any valid frame to finite keypoints; a non-finite one means its
      // weights overflow (a checksum-valid file with absurd weights), so say so, not NaN pixels.
      KINEGRAD_CHECK(std::isfinite(d.u) && std::isfinite(d.v) && std::isfinite(d.intensity), ValueError,
                     "KeypointDetector::detect: frame ", i, ": keypoint ", k,
                     " is not finite: the network's output overflowed (are the detector's weights broken?)");
      d.depth = lookupDepth(*depth[size_t(i)], d.u, d.v, options_.depth_window_radius, options_.far_plane);
      d.valid = std::isfinite(d.depth);
    }
  }
  return out;
}

inline std::vector<DetectedKeypoint> KeypointDetector::detect(const RgbImage& rgb, const DepthImage& depth,
                                                              const EndEffectorPixel* ee) {
  std::vector<EndEffectorPixel> e;
  if (ee) e.push_back(*ee);
  return detectBatch({&rgb}, {&depth}, ee ? &e : nullptr).front();
}

// ---------------------------------------------------------------------------
// Training

namespace detail {

/// The training set in network form.
struct TrainingSet {
  int n = 0;
  nn::Tensor<float> inputs, depth_metres;          // [N, S, S, C], [N, S, S, 1]
  std::vector<EndEffectorPixel> ee;                // per frame (multimodal)
  std::vector<RigidTransform<double>> ee_T_camera; // per frame carrying joint angles (rigidity loss)
  std::vector<char> proprio;                       // frame carries joint angles
  std::vector<std::vector<int>> sequences;         // frame indices per sequence (≥ 2 frames)
  int arm_points = 0;                              // links per frame in `arm` (arm_maps)
  std::vector<EndEffectorPixel> arm;               // [frame * arm_points + link]; depth <= 0: behind the camera
};

/// Channel `ch` of image i: a Gaussian blob at input pixel (u, v), drawn at `map_size` (align corners).
template <class T>
void addArmBlob(const EndEffectorPixel& p, const DetectorOptions& o, int map_size, int ch, nn::Tensor<T>& out, int i) {
  if (!(p.depth > 0)) return;
  const double s = double(map_size - 1) / double(o.image_size - 1);
  const double u = p.u * s, v = p.v * s, k = -0.5 / (o.kinematic_sigma * o.kinematic_sigma);
  for (int r = 0; r < map_size; ++r)
    for (int c = 0; c < map_size; ++c)
      out(i, r, c, ch) = T(std::exp(k * ((c - u) * (c - u) + (r - v) * (r - v))));
}

/// λ_rig at `progress` ∈ [0, 1] of the steps (TrainDetectorOptions::rigidity_final_weight).
inline double rigidityWeightAt(const TrainDetectorOptions& o, double progress) {
  if (o.rigidity_final_weight < 0) return o.rigidity_weight;
  const double t = std::clamp((progress - o.rigidity_ramp_start) / 0.1, 0.0, 1.0);
  return o.rigidity_weight + t * (o.rigidity_final_weight - o.rigidity_weight);
}
inline bool usesRigidity(const TrainDetectorOptions& o) { return o.rigidity_weight > 0 || o.rigidity_final_weight > 0; }

inline TrainingSet prepareTrainingSet(const Dataset& ds, const TrainDetectorOptions& opt,
                                      const DetectorOptions& net, const Model<double>* robot) {
  KINEGRAD_CHECK(!ds.samples.empty(), ValueError, "trainDetector: the data set is empty");
  const int S = net.image_size;
  KINEGRAD_CHECK(ds.intrinsics.width == S && ds.intrinsics.height == S, SizeError,
                 "trainDetector: the data set's camera is ", ds.intrinsics.width, "x", ds.intrinsics.height,
                 ", the detector's image_size is ", S);
  TrainingSet t;
  t.n = int(ds.samples.size());
  t.inputs.resize(t.n, S, S, net.inputChannels());
  t.depth_metres.resize(t.n, S, S, 1);
  int ee_link = -1;
  if (opt.multimodal) {
    KINEGRAD_CHECK(robot != nullptr, ValueError,
                   "trainDetector: multimodal training needs the robot model (for the end-effector's projection)");
    KINEGRAD_CHECK(robot->nq() == int(ds.joint_names.size()), SizeError, "trainDetector: the robot has ", robot->nq(),
                   " joint coordinates, the data set ", ds.joint_names.size());
    ee_link = robot->linkIndex(ds.ee_link);
  }
  const PinholeCamera camera = ds.camera();
  Rng rng(opt.seed ^ 0x9E3779B97F4A7C15ULL);
  t.ee.resize(size_t(t.n));
  t.proprio.assign(size_t(t.n), 0);
  std::vector<std::vector<int>> seqs(size_t(std::max(1, ds.numSequences())));
  std::unique_ptr<Data<double>> fk_data;  // FK workspace for the rigidity loss and the arm maps
  if (robot && (usesRigidity(opt) || opt.arm_maps)) fk_data = std::make_unique<Data<double>>(*robot);
  for (int i = 0; i < t.n; ++i) {
    const Sample& s = ds.samples[size_t(i)];
    const std::string what = "trainDetector: sample " + std::to_string(i) + " (sequence " + std::to_string(s.sequence) +
                             ", frame " + std::to_string(s.frame) + ")";
    checkFrame(s.rgb, s.depth, net, what);
    fillInput(s.rgb, s.depth, net, t.inputs, i, &t.depth_metres);
    KINEGRAD_CHECK(s.sequence >= 0, ValueError, what, ": negative sequence index");
    seqs[size_t(s.sequence)].push_back(i);
    const bool carries = opt.multimodal && rng.uniform() < opt.proprio_share;
    if (carries) {
      KINEGRAD_CHECK(s.q.allFinite(), ValueError, what, ": joint angles are not finite");
      t.ee[size_t(i)] = endEffectorPixel(*robot, ee_link, camera, s.q);
      t.proprio[size_t(i)] = 1;
      if (fk_data) forwardKinematics(*robot, *fk_data, s.q);  // one FK for both
      const Data<double>* fk = fk_data.get();
      if (usesRigidity(opt)) {
        if (t.ee_T_camera.empty()) t.ee_T_camera.resize(size_t(t.n));
        t.ee_T_camera[size_t(i)] = fk->world_T_link[size_t(ee_link)].inverse() * camera.world_T_camera();
      }
      if (opt.arm_maps) {
        if (t.arm_points == 0) {
          t.arm_points = robot->numLinks();
          t.arm.assign(size_t(t.n) * size_t(t.arm_points), EndEffectorPixel{0, 0, -1});
        }
        for (int l = 0; l < t.arm_points; ++l) {
          const Projection<double> p = camera.project(Eigen::Vector3d(fk->world_T_link[size_t(l)].t));
          if (p.in_front)
            t.arm[size_t(i) * size_t(t.arm_points) + size_t(l)] = EndEffectorPixel{p.uvd.x(), p.uvd.y(), p.uvd.z()};
        }
      }
    }
  }
  for (auto& s : seqs)
    if (s.size() >= 2) t.sequences.push_back(std::move(s));
  KINEGRAD_CHECK(!t.sequences.empty(), ValueError,
                 "trainDetector: no sequence has two frames (pairs come from the same sequence)");
  return t;
}

inline void checkTrainOptions(const TrainDetectorOptions& o) {
  KINEGRAD_CHECK(o.steps >= 1 && o.batch_size >= 1, ValueError, "trainDetector: steps and batch_size must be >= 1, got ",
                 o.steps, ", ", o.batch_size);
  KINEGRAD_CHECK(std::isfinite(o.proprio_share) && o.proprio_share >= 0 && o.proprio_share <= 1, ValueError,
                 "trainDetector: proprio_share must be in [0, 1], got ", o.proprio_share);
  KINEGRAD_CHECK(std::isfinite(o.learning_rate) && o.learning_rate > 0, ValueError,
                 "trainDetector: learning_rate must be positive, got ", o.learning_rate);
  KINEGRAD_CHECK(std::isfinite(o.rigidity_weight) && o.rigidity_weight >= 0 && std::isfinite(o.rigidity_scale) &&
                     o.rigidity_scale > 0 && std::isfinite(o.rigidity_robust) && o.rigidity_robust > 0,
                 ValueError, "trainDetector: rigidity_weight must be >= 0, rigidity_scale and rigidity_robust "
                 "positive, got ", o.rigidity_weight, ", ", o.rigidity_scale, ", ", o.rigidity_robust);
  KINEGRAD_CHECK(std::isfinite(o.rigidity_final_weight) && std::isfinite(o.rigidity_ramp_start) &&
                     o.rigidity_ramp_start >= 0 && o.rigidity_ramp_start <= 1,
                 ValueError, "trainDetector: rigidity_final_weight must be finite and rigidity_ramp_start in [0, 1], "
                 "got ", o.rigidity_final_weight, ", ", o.rigidity_ramp_start);
  KINEGRAD_CHECK(o.rigidity_pairs == RigidityPairs::Sequence || o.rigidity_pairs == RigidityPairs::Batch,
                 ValueError, "trainDetector: rigidity_pairs is not a RigidityPairs value (",
                 static_cast<int>(o.rigidity_pairs), ")");
  KINEGRAD_CHECK(std::isfinite(o.metric_separation_weight) && o.metric_separation_weight >= 0 &&
                     std::isfinite(o.metric_separation_distance) && o.metric_separation_distance > 0,
                 ValueError, "trainDetector: metric_separation_weight must be >= 0 and metric_separation_distance "
                 "positive, got ", o.metric_separation_weight, ", ", o.metric_separation_distance);
  for (double w : {o.sparsity_weight, o.separation_weight, o.spatial_separation_weight, o.kinematic_weight,
                   o.weight_decay, o.clip_norm})
    KINEGRAD_CHECK(std::isfinite(w) && w >= 0, ValueError, "trainDetector: loss weights must be finite and >= 0");
  KINEGRAD_CHECK(std::isfinite(o.kinematic_radius) && o.kinematic_radius >= 0 && std::isfinite(o.kinematic_anneal) &&
                     o.kinematic_anneal >= 0 && o.kinematic_anneal <= 1 && std::isfinite(o.kinematic_map_share) &&
                     o.kinematic_map_share >= 0 && o.kinematic_map_share <= 1 &&
                     std::isfinite(o.kinematic_map_warmup) && o.kinematic_map_warmup >= 0 && o.kinematic_map_warmup <= 1,
                 ValueError,
                 "trainDetector: kinematic_radius must be >= 0, kinematic_anneal, kinematic_map_share and "
                 "kinematic_map_warmup in [0, 1], got ",
                 o.kinematic_radius, ", ", o.kinematic_anneal, ", ", o.kinematic_map_share, ", ", o.kinematic_map_warmup);
  KINEGRAD_CHECK(std::isfinite(o.spatial_separation_sigma) && o.spatial_separation_sigma > 0, ValueError,
                 "trainDetector: spatial_separation_sigma must be positive, got ", o.spatial_separation_sigma);
  KINEGRAD_CHECK(o.separation_sigma > 0 && o.kinematic_depth_scale > 0 && o.progress_every >= 1 &&
                     o.max_pair_offset >= 0 && o.threads >= 0 && o.plateau_tolerance >= 0,
                 ValueError, "trainDetector: separation_sigma, kinematic_depth_scale and progress_every must be positive");
}

}  // namespace detail

inline TrainDetectorResult trainDetector(const Dataset& dataset, const TrainDetectorOptions& options,
                                         const Model<double>* robot) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  detail::checkTrainOptions(options);
  DetectorOptions netopt = options.network;
  netopt.kinematic_branch = options.multimodal;
  netopt.far_plane = dataset.far_plane;
  netopt.validate();
  const detail::TrainingSet data = detail::prepareTrainingSet(dataset, options, netopt, robot);

  TrainDetectorResult result{KeypointDetector(netopt, dataset.camera(), options.seed), optim::Status::MaxIterations,
                             "", {}, 0};
  auto& net = result.detector.network();
  FusedKeypointEncoder<float>& enc = net.encoder;
  net.ws.num_threads = options.threads;
  const nn::KeypointAutoencoderOptions& cfg = enc.autoencoderOptions();
  nn::AppearanceEncoder<float> appearance(cfg);
  const int arm_links = data.arm_points;
  nn::KeypointAutoencoderOptions decoder_cfg = cfg;
  decoder_cfg.decoder_extra_channels = 2 * arm_links;
  nn::KeypointDecoder<float> decoder(decoder_cfg, appearance.outChannels());
  {
    Rng rng(options.seed * 7919 + 17);
    appearance.initialize(rng);
    decoder.initialize(rng);
  }
  nn::ParameterList<float> params = net.params;
  appearance.parameters(params);
  decoder.parameters(params);
  nn::AdamStepOptions ao;
  ao.learning_rate = options.learning_rate;
  ao.clip_norm = options.clip_norm;
  nn::Adam<float> adam(params, ao);

  const int B = options.batch_size, S = netopt.image_size, C = netopt.inputChannels(), K = netopt.num_keypoints;
  const int m = enc.kinematicMapSize();
  nn::Tensor<float> pair(2 * B, S, S, C), reference(B, S, S, C), target(B, S, S, C), depth_pair(2 * B, S, S, 1);
  nn::Tensor<float> kin(m > 0 ? 2 * B : 0, m, m, 1);
  const int fm = cfg.feature_map_size;
  nn::Tensor<float> arm_extra(arm_links > 0 ? B : 0, fm, fm, 2 * arm_links);
  nn::Tensor<float> kp_target, kp_reference, d_recon, d_heat, traj, d_traj, d_kin, d_kp;
  std::vector<KinematicTarget> targets(size_t(2 * B));
  Rng rng(options.seed + 0x5EED);
  const size_t image_floats = size_t(S) * S * C;

  TrainProgress acc;
  int acc_steps = 0;
  for (int step = 1; step <= options.steps; ++step) {
    const double progress = double(step - 1) / double(std::max(1, options.steps - 1));
    const double map_share =
        options.kinematic_map_warmup > 0 && progress < options.kinematic_map_warmup
            ? 1.0 - (1.0 - options.kinematic_map_share) * progress / options.kinematic_map_warmup
            : options.kinematic_map_share;
    // Batch: B pairs (target, reference) from random sequences; rows 0..B-1 targets, B..2B-1 references.
    for (int b = 0; b < B; ++b) {
      const std::vector<int>& seq = data.sequences[size_t(rng.uniform() * double(data.sequences.size()))];
      const int L = int(seq.size());
      const int a = int(rng.uniform() * L);
      int c = a;
      while (c == a) {
        if (options.max_pair_offset > 0) {
          const int lo = std::max(0, a - options.max_pair_offset), hi = std::min(L - 1, a + options.max_pair_offset);
          c = lo + int(rng.uniform() * (hi - lo + 1));
        } else {
          c = int(rng.uniform() * L);
        }
      }
      const int frames[2] = {seq[size_t(a)], seq[size_t(c)]};
      for (int h = 0; h < 2; ++h) {
        const int row = b + h * B, f = frames[h];
        std::copy(data.inputs.image(f), data.inputs.image(f) + image_floats, pair.image(row));
        std::copy(data.depth_metres.image(f), data.depth_metres.image(f) + size_t(S) * S, depth_pair.image(row));
        nn::Tensor<float>& half = h == 0 ? target : reference;
        std::copy(data.inputs.image(f), data.inputs.image(f) + image_floats, half.image(b));
        targets[size_t(row)] = KinematicTarget{};
        if (arm_links > 0) {
          // Channels [0, L): the target frame's links; [L, 2L): the reference frame's.
          for (int r = 0; r < fm; ++r)
            for (int cc = 0; cc < fm; ++cc)
              for (int l = 0; l < arm_links; ++l) arm_extra(b, r, cc, h * arm_links + l) = 0.0f;
          if (data.proprio[size_t(f)])
            for (int l = 0; l < arm_links; ++l)
              detail::addArmBlob(data.arm[size_t(f) * size_t(arm_links) + size_t(l)], netopt, fm, h * arm_links + l,
                                 arm_extra, b);
        }
        if (m > 0) {
          const bool map = data.proprio[size_t(f)] && (map_share >= 1.0 || rng.uniform() < map_share);
          if (data.proprio[size_t(f)]) {
            targets[size_t(row)] = detail::kinematicTarget(data.ee[size_t(f)], S);
            if (!data.ee_T_camera.empty()) {
              targets[size_t(row)].ee_R_camera = data.ee_T_camera[size_t(f)].R;
              targets[size_t(row)].ee_t_camera = data.ee_T_camera[size_t(f)].t;
            }
          }
          if (map) {
            detail::fillKinematicMap(data.ee[size_t(f)], netopt, m, kin, row);
          } else {
            std::fill(kin.image(row), kin.image(row) + size_t(m) * m, 0.0f);
          }
        }
      }
    }
    // Cosine decay of the step size to 10 %.
    adam.setLearningRate(options.learning_rate * (0.1 + 0.9 * 0.5 * (1 + std::cos(kPi * progress))));

    nn::zeroGradients(params);
    const nn::Tensor<float>& kp = enc.forward(pair, m > 0 ? &kin : nullptr, net.ws);
    kp_target.resize(B, 1, K, 3);
    kp_reference.resize(B, 1, K, 3);
    std::copy(kp.data(), kp.data() + kp_target.size(), kp_target.data());
    std::copy(kp.data() + kp_target.size(), kp.data() + kp.size(), kp_reference.data());
    const nn::Tensor<float>& features = appearance.forward(reference, net.ws);
    decoder.setKeypoints(&kp_target, &kp_reference);
    const nn::Tensor<float>& recon =
        decoder.forward(kp_target, kp_reference, features, reference, arm_links > 0 ? &arm_extra : nullptr, net.ws);

    d_recon.resize(recon.shape());
    d_recon.setZero();
    const double l_rec = nn::sumSquaresLoss(recon, target, &d_recon);
    d_heat.resize(enc.heatmaps().shape());
    d_heat.setZero();
    const double l_spa = nn::l1Loss(enc.heatmaps(), float(options.sparsity_weight), &d_heat);
    traj.resize(B, 2, K, 3);
    for (int i = 0; i < B; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          traj(i, 0, k, c) = kp_reference(i, 0, k, c);
          traj(i, 1, k, c) = kp_target(i, 0, k, c);
        }
    d_traj.resize(traj.shape());
    d_traj.setZero();
    const double l_sep =
        options.separation_weight > 0
            ? nn::temporalSeparationLoss(traj, options.separation_sigma, float(options.separation_weight), &d_traj)
            : 0.0;
    const double l_spatial =
        options.spatial_separation_weight > 0
            ? nn::spatialSeparationLoss(traj, options.spatial_separation_sigma,
                                        float(options.spatial_separation_weight), &d_traj)
            : 0.0;
    const double l_wd = nn::weightDecayLoss(params, float(options.weight_decay), options.weight_decay > 0);
    d_kin.resize(kp.shape());
    d_kin.setZero();
    double kin_weight = options.kinematic_weight;
    if (options.kinematic_anneal < 1.0)
      kin_weight *= std::clamp((1.0 - progress) / (1.0 - options.kinematic_anneal), 0.0, 1.0);
    const double l_kin = m > 0 && kin_weight > 0
                             ? kinematicConsistencyLoss(kp, targets, depth_pair, kin_weight,
                                                        options.kinematic_depth_scale, &d_kin, options.kinematic_radius)
                             : 0.0;
    const Intrinsics& intr = dataset.intrinsics;
    const double rig_weight = detail::rigidityWeightAt(options, progress);
    const double l_rig =
        m > 0 && rig_weight > 0
            ? (options.rigidity_pairs == RigidityPairs::Batch
                   ? rigidityLossAcrossBatch(kp, targets, depth_pair, intr.fx, intr.fy, intr.cx, intr.cy,
                                             rig_weight, options.rigidity_scale, options.rigidity_robust, &d_kin)
                   : rigidityLoss(kp, targets, depth_pair, intr.fx, intr.fy, intr.cx, intr.cy, rig_weight,
                                  options.rigidity_scale, options.rigidity_robust, &d_kin))
            : 0.0;
    const double l_msep = m > 0 && options.metric_separation_weight > 0
                              ? metricSeparationLoss(kp, depth_pair, intr.fx, intr.fy, intr.cx, intr.cy,
                                                     options.metric_separation_weight,
                                                     options.metric_separation_distance, &d_kin)
                              : 0.0;
    const double total = l_rec + l_spa + l_sep + l_spatial + l_wd + l_kin + l_rig + l_msep;
    if (!std::isfinite(total)) {
      result.status = optim::Status::NonFiniteCost;
      result.message = "the loss became non-finite at step " + std::to_string(step) +
                       "; lower the learning rate or check the inputs";
      break;
    }
    decoder.backward(d_recon, net.ws);
    appearance.backward(decoder.dFeatures(), net.ws);
    d_kp.resize(kp.shape());
    for (int i = 0; i < B; ++i)
      for (int k = 0; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          d_kp(i, 0, k, c) = decoder.dKeypointsTarget()(i, 0, k, c) + d_traj(i, 1, k, c) + d_kin(i, 0, k, c);
          d_kp(B + i, 0, k, c) =
              decoder.dKeypointsReference()(i, 0, k, c) + d_traj(i, 0, k, c) + d_kin(B + i, 0, k, c);
        }
    enc.backward(d_kp, &d_heat, net.ws);
    adam.step();

    acc.reconstruction += l_rec;
    acc.sparsity += l_spa;
    acc.separation += l_sep + l_spatial;
    acc.kinematic += l_kin;
    acc.rigidity += l_rig;
    acc.metric_separation += l_msep;
    acc.total += total;
    ++acc_steps;
    if (step % options.progress_every == 0 || step == options.steps) {
      TrainProgress p;
      p.step = step;
      p.steps = options.steps;
      p.reconstruction = acc.reconstruction / acc_steps;
      p.sparsity = acc.sparsity / acc_steps;
      p.separation = acc.separation / acc_steps;
      p.kinematic = acc.kinematic / acc_steps;
      p.rigidity = acc.rigidity / acc_steps;
      p.metric_separation = acc.metric_separation / acc_steps;
      p.total = acc.total / acc_steps;
      const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
      p.images_per_second = double(step) * B / std::max(elapsed, 1e-9);
      p.eta_seconds = elapsed / step * (options.steps - step);
      result.history.push_back(p);
      if (options.progress) options.progress(p);
      acc = TrainProgress{};
      acc_steps = 0;
    }
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (result.status == optim::Status::MaxIterations) {
    // Plateau: mean loss of the last 20 % of reports against the 20 % before.
    const int h = int(result.history.size()), w = std::max(1, h / 5);
    if (h < 2 * w || h < 4) {
      result.message = "too few progress reports (" + std::to_string(h) + ") to judge a plateau";
    } else {
      double last = 0, before = 0;
      for (int i = h - w; i < h; ++i) last += result.history[size_t(i)].total / w;
      for (int i = h - 2 * w; i < h - w; ++i) before += result.history[size_t(i)].total / w;
      const double gain = (before - last) / std::max(std::abs(before), 1e-12);
      char buf[160];
      std::snprintf(buf, sizeof buf, "loss %.4g -> %.4g over the last %d%% of steps (%.1f%% improvement)", before,
                    last, 20, 100 * gain);
      result.message = buf;
      if (gain < options.plateau_tolerance) {
        result.status = optim::Status::CostChangeTooSmall;
        result.message += ": plateau reached";
      } else {
        result.message += ": still improving, not converged";
      }
    }
  }
  return result;
}

}  // namespace perception
}  // namespace kinegrad
