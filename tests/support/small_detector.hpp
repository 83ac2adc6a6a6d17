// The pipeline test's detector (tests/test_pipeline.cpp): the multimodal keypoint detector in
// a tiny configuration, trained on a data set of the scene and used through its detections
// only. Defined in small_detector.cpp, its own translation unit, so that test_pipeline.cpp
// (the regression, the planner, the scene) does not also compile the detector's training:
// the one file needed 2.2 GB of compiler memory under ASan + UBSan (docs/benchmarks.md).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"

namespace kinegrad {
namespace perception {
class KeypointDetector;
}  // namespace perception
}  // namespace kinegrad

namespace kgtest {

class SmallDetector {
 public:
  /// Trains on `train` (images of `image_size` pixels, 3 keypoints, 300 Adam steps, seeded),
  /// with the kinematic terms from `robot`.
  SmallDetector(const kinegrad::Dataset& train, const kinegrad::Model<double>& robot, int image_size,
                std::uint64_t seed);
  ~SmallDetector();
  SmallDetector(const SmallDetector&) = delete;
  SmallDetector& operator=(const SmallDetector&) = delete;

  /// One keypoint sample per frame: q from the frame, z the detections (u, v, depth), a
  /// keypoint without valid depth marked not visible.
  kinegrad::schema::KeypointDataset detect(const std::vector<kinegrad::Sample>& frames);

 private:
  std::unique_ptr<kinegrad::perception::KeypointDetector> detector_;
};

}  // namespace kgtest
