#pragma once
// Training with seeded restarts on a failed self-check (perception/self_check.hpp), as
// control::planWithRestarts restarts a plan: train, check the detector on its own training
// frames from what the robot knows of itself (no labels), and train again from another
// seed while a keypoint sits on the robot, drifts, or has no depth.
//
// Attempt a (0-based) trains with seed options.seed + a · seed_stride; attempt 0 is exactly
// trainDetector(dataset, options, &robot). The first detector that passes is returned; when
// none does, the one with the fewest failing keypoints (then the lowest rigid RMS).

#include <cstdint>
#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/self_check.hpp"

namespace kinegrad {
namespace perception {

struct RestartOptions {
  int max_attempts = 3;            ///< trainings at most (1: train and check once)
  std::uint64_t seed_stride = 1000;  ///< seed step between attempts; not 0 when max_attempts > 1
  SelfCheckOptions check;          ///< on every check.frame_stride-th training frame
  /// Called after each attempt's check with (attempt, its seed, the report).
  std::function<void(int, std::uint64_t, const SelfCheckReport&)> on_check;
};

struct RestartResult {
  TrainDetectorResult training;             ///< the chosen attempt's
  std::vector<SelfCheckReport> checks;      ///< one per attempt run
  std::vector<std::uint64_t> seeds;         ///< each attempt's seed
  std::vector<double> seconds;              ///< each attempt's training time
  int chosen = 0;
  bool passed() const { return !checks.empty() && checks[size_t(chosen)].passed(); }
};

/// Multimodal or vision-only as `options` says; `robot` is the data set's robot (its
/// ee link is dataset.ee_link) and `self_render` its self-rendering for the data set's camera
/// (e.g. scene::selfRenderer(robot, geometry, dataset.ee_link, dataset.camera(),
/// dataset.far_plane)). Throws as trainDetector and selfCheck do, and ValueError for
/// max_attempts < 1, seed_stride 0 with more than one attempt or an empty `self_render`, before
/// any training.
inline RestartResult trainDetectorWithRestarts(const Dataset& dataset, const TrainDetectorOptions& options,
                                               const Model<double>& robot, const SelfRenderer& self_render,
                                               const RestartOptions& restarts = {}) {
  KINEGRAD_CHECK(restarts.max_attempts >= 1, ValueError, "trainDetectorWithRestarts: max_attempts must be >= 1, got ",
                 restarts.max_attempts);
  KINEGRAD_CHECK(restarts.max_attempts == 1 || restarts.seed_stride != 0, ValueError,
                 "trainDetectorWithRestarts: seed_stride 0 would train every one of the ", restarts.max_attempts,
                 " attempts from the same seed");
  KINEGRAD_CHECK(static_cast<bool>(self_render), ValueError, "trainDetectorWithRestarts: no self-rendering function");
  restarts.check.validate();
  std::vector<int> all(dataset.samples.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = int(i);
  std::optional<TrainDetectorResult> best;
  std::vector<SelfCheckReport> checks;
  std::vector<std::uint64_t> seeds;
  std::vector<double> seconds;
  int chosen = 0;
  for (int a = 0; a < restarts.max_attempts; ++a) {
    TrainDetectorOptions o = options;
    o.seed = options.seed + std::uint64_t(a) * restarts.seed_stride;
    TrainDetectorResult r = trainDetector(dataset, o, &robot);
    SelfCheckReport rep = selfCheck(r.detector, dataset, all, robot, self_render, restarts.check);
    if (restarts.on_check) restarts.on_check(a, o.seed, rep);
    const bool better = !best || rep.failures() < checks[size_t(chosen)].failures() ||
                        (rep.failures() == checks[size_t(chosen)].failures() &&
                         rep.rigid_rms_px < checks[size_t(chosen)].rigid_rms_px);
    seeds.push_back(o.seed);
    seconds.push_back(r.seconds);
    const bool passed = rep.passed();
    checks.push_back(std::move(rep));
    if (better) {
      best.emplace(std::move(r));
      chosen = a;
    }
    if (passed) break;
  }
  return RestartResult{std::move(*best), std::move(checks), std::move(seeds), std::move(seconds), chosen};
}

}  // namespace perception
}  // namespace kinegrad
