#pragma once
// The training half of `kinegrad train-keypoints` (tools/train_detector.cpp), behind a plain
// function so that cmd_train_keypoints.cpp (arguments, the data set, the robot, output) does
// not instantiate the training, and train_detector.cpp not the data-set reader, the URDF
// loader or the JSON writer: each translation unit then needs well under the compiler memory
// the one file needed (1.6 GB under ASan + UBSan at -O0; docs/benchmarks.md).

#include <cstdint>
#include <string>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/perception/detector.hpp"

namespace kinegrad_cli {

struct TrainedDetectorSummary {
  std::string fusion;   ///< perception::toString of the trained detector's fusion
  std::string status;   ///< optim::toString of the training status
  bool converged = false;
  std::string message;
  double seconds = 0;
  double final_loss = 0;  ///< the last logged total loss (0 without a log)
  bool self_checked = false;   ///< a robot with its geometry was given: the detector was self-checked
  bool self_check_passed = false;
  std::string self_check;      ///< perception::SelfCheckReport::summary() of the kept detector
  int trainings = 1;           ///< trainings run (restarts while the self-check failed)
  int kept = 1;                ///< which of them was kept (1-based)
  std::uint64_t seed = 0;      ///< the kept training's seed
};

/// Trains the detector on `dataset` with `options` (`robot`: the model for the multimodal
/// terms, or null) and writes it to `out` atomically. With `geometry` (the robot's visuals)
/// the detector is self-checked on its training frames and retrained from seed + 1000, ...
/// while the check fails, `max_trainings` trainings at most (perception::trainDetectorWithRestarts).
/// Throws std::runtime_error when the kept training ends with a non-finite cost (nothing is
/// written then), and kinegrad's errors for bad options, data or an unwritable file.
TrainedDetectorSummary trainAndSaveDetector(const kinegrad::Dataset& dataset,
                                            const kinegrad::perception::TrainDetectorOptions& options,
                                            const kinegrad::Model<double>* robot,
                                            const kinegrad::GeometryModel* geometry, int max_trainings,
                                            const std::string& out);

}  // namespace kinegrad_cli
