#pragma once
// The stages of examples/iiwa_pipeline.cpp, each compiled in its own translation unit (issue 14:
// no TU above 1.5 GB of compiler memory): train.cpp trains the detector, source.cpp turns frames
// into keypoints (detector or ground truth plus noise), fit.cpp regresses the virtual links,
// place.cpp plans, executes and draws a placing run. The program's main() only sequences them.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/scene/scene.hpp"
#include "support/pipeline_support.hpp"

namespace kinegrad_examples::pipeline {

constexpr int kImageSize = 64;               // the detector's input, the data set's images
constexpr double kSigmaPx = 1.0;             // simulated keypoint noise (ground-truth mode), px at 64×64
constexpr double kSigmaDepth = 0.005;        // m
constexpr double kMaxHeldOutMedianPx = 2.0;  // schema vs held-out detections, median |error|
constexpr double kMaxPlacingRmsePx = 2.0;    // the paper's metric and the ground-truth one, at 64×64
constexpr double kMaxGtFitErrorM = 0.005;    // ground-truth mode: |φ − φ̄|
constexpr int kMaxFramesToNotice = 5;

inline const scene::Rgb kGoalColour{255, 230, 0};      // goal keypoints: yellow "+"
inline const scene::Rgb kAchievedColour{0, 255, 255};  // detected / achieved keypoints: cyan square
inline const scene::Rgb kBadColour{255, 40, 40};       // outlier-flagged detections: red square

/// Step 2 (train.cpp): the multimodal detector with the TrainDetectorOptions defaults (`steps` > 0
/// overrides the step count), retrained from another seed while its self-check fails (at most
/// `max_trainings` trainings), progress on stderr; saved to `save_path`. `summary` gets the table row.
std::shared_ptr<perception::KeypointDetector> trainPipelineDetector(const Dataset& ds, const scene::Scene& sc,
                                                                    std::uint64_t seed, int steps,
                                                                    int feature_map_size, int max_trainings,
                                                                    const std::string& save_path,
                                                                    std::string& summary);

/// The detector's own option check (perception::DetectorOptions::validate) for a heat-map side
/// `feature_map_size` (> 0) at `image_size`, run before any work: the error message, or "" when valid.
std::string detectorFeatureMapError(int image_size, int feature_map_size);

/// Where keypoints come from (source.cpp): the trained detector, or (ground-truth mode) the scene's truth.
class KeypointSource {
 public:
  KeypointSource(std::shared_ptr<perception::KeypointDetector> detector, std::uint64_t noise_seed)
      : detector_(std::move(detector)), rng_(noise_seed) {}
  bool usesDetector() const { return detector_ != nullptr; }

  /// One keypoint sample per frame. Detector: (u, v, depth), a keypoint without valid depth
  /// is marked missing. Ground truth: truth + noise, `bad_fraction` gross errors, `miss_fraction` misses.
  schema::KeypointDataset observe(const std::vector<const Sample*>& frames, double bad_fraction = 0.01,
                                  double miss_fraction = 0.01);

  /// The keypoints of one image (a goal or a final image): detected, or the exact truth.
  Eigen::Matrix3Xd keypointsOf(const scene::RenderResult& r, const Eigen::VectorXd& q);

 private:
  std::shared_ptr<perception::KeypointDetector> detector_;
  Rng rng_;
};

/// Step 4 (fit.cpp): the virtual links by LM + Cauchy loss, σ = (1 px, 1 px, depth_sigma).
struct SchemaFit {
  schema::VirtualLinks links;
  optim::Status status = optim::Status::MaxIterations;
  std::string message;
  int iterations = 0;
  double seconds = 0;
  double rms_pixel_error = 0;
  std::vector<int> outlier_samples;
  bool converged() const { return optim::isConverged(status); }
};
SchemaFit fitSchema(const scene::Scene& sc, const schema::KeypointDataset& frames, double depth_sigma,
                    const Eigen::Matrix3Xd* initial_phi = nullptr);

/// A seeded reachable goal (place.cpp): near `home`, within the limits less 0.1 rad, keypoints at
/// least 10 % of the width inside the image, arm and object above the table, the object covering
/// >= 1 % of the image, and some keypoint moved by >= 15 % of the width from home.
Eigen::VectorXd pickGoal(const scene::Scene& sc, const Eigen::VectorXd& home, std::uint64_t seed, int& attempts);

/// One placing run (place.cpp): goal image → goal keypoints → plan (schema, T = 10, restarts) →
/// feedforward execution in the scene → final image → final keypoints; scored by both metrics.
struct PlacingRun {
  Eigen::Matrix3Xd goal;       // keypoints of the goal image (detected, or true in ground-truth mode)
  Eigen::Matrix3Xd final_kp;   // keypoints of the final image
  Eigen::Matrix3Xd predicted;  // the plan's predicted keypoints at the last step
  optim::Status status = optim::Status::MaxIterations;
  int iterations = 0;
  double max_pixel_error = 0;  // the plan's predicted max error, px
  int restarts = 0;
  std::vector<Eigen::VectorXd> executed;
  double paper_rmse = 0;  // px, detections final vs goal
  double truth_rmse = 0;  // px, the object's true keypoints final vs goal
  double seconds = 0;
};
PlacingRun place(const scene::Scene& sc, KeypointSource& source, const schema::VirtualLinks& links,
                 const Eigen::VectorXd& home, const Eigen::VectorXd& q_goal, std::uint64_t seed);
void printPlacing(const char* what, const PlacingRun& run);

/// A 256×256 render (3×3 supersampled) with 64×64 keypoints drawn: goal "+", others squares.
RgbImage annotated(const scene::Scene& sc64, const Eigen::VectorXd& q, const Eigen::Matrix3Xd* goal,
                   const Eigen::Matrix3Xd* achieved);

}  // namespace kinegrad_examples::pipeline
