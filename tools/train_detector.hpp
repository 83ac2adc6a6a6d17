#pragma once
// The training half of `kinegrad train-keypoints` (tools/train_detector.cpp), behind a plain
// function so that cmd_train_keypoints.cpp (arguments, the data set, the robot, output) does
// not instantiate the training, and train_detector.cpp not the data-set reader, the URDF
// loader or the JSON writer: each translation unit then needs well under the compiler memory
// the one file needed (1.6 GB under ASan + UBSan at -O0; docs/benchmarks.md).

#include <string>

#include "kinegrad/data/dataset.hpp"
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
};

/// Trains the detector on `dataset` with `options` (`robot`: the model for the multimodal
/// terms, or null) and writes it to `out` atomically. Throws std::runtime_error when the
/// training ends with a non-finite cost (nothing is written then), and kinegrad's errors
/// for bad options, data or an unwritable file.
TrainedDetectorSummary trainAndSaveDetector(const kinegrad::Dataset& dataset,
                                            const kinegrad::perception::TrainDetectorOptions& options,
                                            const kinegrad::Model<double>* robot, const std::string& out);

}  // namespace kinegrad_cli
