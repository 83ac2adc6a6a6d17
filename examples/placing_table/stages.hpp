#pragma once
// The parts of examples/placing_table.cpp, each compiled in its own translation unit (issue 14:
// no TU above 1.5 GB of compiler memory): tasks.cpp finds and draws the three tasks, job.cpp runs
// one job, detectors.cpp trains the detectors and detects the sine-motion transitions,
// schema_fit.cpp and schema_model.cpp are "ours", network_train.cpp and network_model.cpp the
// baselines a–d behind one interface, PlacingModel, so that a job plans every method alike.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kinegrad/scene/scene.hpp"
#include "support/pipeline_support.hpp"

namespace kinegrad::dynamics {
class NetworkDynamics;
}  // namespace kinegrad::dynamics

namespace kinegrad_examples::placing {

using Json = nlohmann::ordered_json;

constexpr int kImageSize = 64;
constexpr int kHorizon = 10;
inline const char* const kMethods[] = {"ours", "a", "b", "c", "d"};
inline const char* const kMethodNames[] = {"ours (schema)", "a: NN, 2-D vision-only", "b: NN, 3-D vision-only",
                                           "c: NN, 2-D multimodal", "d: NN, 3-D multimodal"};

// ---- tasks.cpp ----------------------------------------------------------------------------

struct PlacingTask {
  std::string name;
  Eigen::VectorXd start, goal;
  double displacement_px = 0;  // largest keypoint motion start -> goal (64×64)
  double goal_height = 0;      // lowest object keypoint above the table at the goal (m)
};

/// Seeded search for the three tasks on the default scene (see tasks.cpp).
std::vector<PlacingTask> placingTasks();

/// `placing_table tasks`: prints the tasks and draws DIR/placing_tasks.png.
int drawTasks(const std::string& out);

// ---- job.cpp ------------------------------------------------------------------------------

struct JobSpec {
  std::string object;
  int grasp = 0;
  int seed = 0;
  std::string id() const { return object + "_g" + std::to_string(grasp) + "_s" + std::to_string(seed); }
};

struct RunOptions {
  std::string out;
  int shard = 0, shards = 1;
  bool full = false;
  int seeds = 1;
  std::vector<std::string> objects{"t"};
  int grasps = 1;
  /// Adam steps of both detectors (0: perception::TrainDetectorOptions' default, 6000 since session 20). 6000:
  /// on the default job the multimodal detector's keypoints then sit further apart on the T
  /// (4.7 against 1.9–6.9 cm) and stay on it on the tasks' configurations, and ours placed to
  /// 4.6 / 6.8 / 2.7 px against 7.1 / 5.8 / 16.9 px at 1500 steps (both on the protocol's
  /// 5 cm data, before the job collected down to 0.5 cm; docs/experiments.md).
  int detector_steps = 6000;
  /// Trainings of the multimodal detector at most, while its self-check fails (perception::trainDetectorWithRestarts).
  int detector_trainings = 3;
  /// Threads of each detector training (perception::TrainDetectorOptions::threads; 0: nn's default,
  /// every core). Two shards on two cores: 1 each. A training is bit-identical for a fixed count only.
  int detector_threads = 0;
  int max_epochs = 1500;
  std::string multimodal_detector;  ///< load this multimodal detector instead of training one (object t, grasp 0 only)
};

/// One job: data, detectors, the schema, the four networks, the three tasks with every method.
Json runJob(const JobSpec& job, const RunOptions& ro, const std::vector<PlacingTask>& tasks);

// ---- detectors.cpp ------------------------------------------------------------------------

/// A detector trained on `ds` (the TrainDetectorOptions defaults; `steps` > 0 overrides the
/// step count), the multimodal one retrained while its self-check fails (`max_trainings` at
/// most), on `threads` threads (0: nn's default); `info` gets its seconds (all trainings), status,
/// steps, threads and the self-checks.
std::shared_ptr<perception::KeypointDetector> trainJobDetector(const Dataset& ds, const scene::Scene& sc,
                                                               bool multimodal, std::uint64_t seed, int steps,
                                                               int max_trainings, int threads, Json& info);
std::shared_ptr<perception::KeypointDetector> loadJobDetector(const std::string& path);

/// A transition with the keypoints one detector found on its two rendered frames.
struct DetectedTransition {
  Eigen::VectorXd theta, u, theta_next;
  Eigen::Matrix3Xd z, z_next;
};

/// Sine-motion transitions with the keypoints of two detectors on rendered frames; transitions
/// whose two frames keep the object in view and above the table (the protocol's acceptance). A
/// keypoint without valid depth (on the background or a hole) gets kMissingDepth, so the 3-D
/// networks see it as the detectors' input normalisation does.
void sineTransitions(const scene::Scene& sc, perception::KeypointDetector& mm, perception::KeypointDetector& vo,
                     std::uint64_t seed, int wanted, std::vector<DetectedTransition>& out_mm,
                     std::vector<DetectedTransition>& out_vo);

// ---- the models: schema_fit.cpp, schema_model.cpp, network_train.cpp, network_model.cpp ----

struct PlanOutcome {
  Eigen::MatrixXd actions;  // nq × T
  double predicted_max_px = 0;
  std::string status;
  int restarts = 0;
};

/// A model the one T-step gradient planner (with restarts) plans through.
class PlacingModel {
 public:
  virtual ~PlacingModel() = default;
  /// Plans kHorizon actions from `start` (whose detected keypoints are `z_start`) to the goal
  /// keypoints (3 × K; the depth row is costed only by a 3-D model, and only where finite).
  virtual PlanOutcome plan(const Eigen::VectorXd& start, const Eigen::Matrix3Xd& z_start, const Eigen::Matrix3Xd& goal,
                           std::uint64_t seed) const = 0;
  /// The predicted keypoints at qs[1], qs[2], … along the actions U (nq × (qs.size() − 1)) from
  /// qs[0], whose detected keypoints are z0.
  virtual std::vector<Eigen::Matrix3Xd> predict(const std::vector<Eigen::VectorXd>& qs, const Eigen::Matrix3Xd& z0,
                                                const Eigen::MatrixXd& U) const = 0;
};

/// Ours: the virtual links fitted on the multimodal detections (LM + Cauchy loss); `info` gets the
/// regression's status and rms pixel error.
schema::VirtualLinks fitJobSchema(const scene::Scene& sc, const schema::KeypointDataset& obs, Json& info);
std::unique_ptr<PlacingModel> makeSchemaModel(const scene::Scene& sc, const schema::VirtualLinks& links);

/// A baseline: the network g_β(s_t, u_t) trained until its held-out NMSE < 0.1 (at most
/// `max_epochs`); `info` gets the training summary and curve.
std::unique_ptr<PlacingModel> trainNetworkModel(const scene::Scene& sc, int num_keypoints, bool three_d,
                                                std::uint64_t seed, int max_epochs,
                                                const std::vector<DetectedTransition>& train,
                                                const std::vector<DetectedTransition>& held_out, Json& info);

/// The network as a PlacingModel (network_model.cpp; used by network_train.cpp).
std::unique_ptr<PlacingModel> makeNetworkModel(const scene::Scene& sc, std::unique_ptr<dynamics::NetworkDynamics> net);

/// The depth a network state gives a keypoint without valid depth: the detectors' far clamp
/// (perception::DetectorOptions::depth_far), the value background and holes have in their input.
inline constexpr double kMissingDepth = 4.0;

/// z with every non-finite depth set to kMissingDepth (the networks' states must be finite).
inline Eigen::Matrix3Xd networkKeypoints(Eigen::Matrix3Xd z) {
  for (Eigen::Index k = 0; k < z.cols(); ++k)
    if (!std::isfinite(z(2, k))) z(2, k) = kMissingDepth;
  return z;
}

/// The goal of the planners' cost: depth set to 0 (not costed) where not finite or for a 2-D model.
inline Eigen::Matrix3Xd costGoal(Eigen::Matrix3Xd goal, bool three_d) {
  for (Eigen::Index k = 0; k < goal.cols(); ++k)
    if (!std::isfinite(goal(2, k)) || !three_d) goal(2, k) = 0;
  return goal;
}

}  // namespace kinegrad_examples::placing
