#pragma once
// An RGB-D data set in memory: a fixed camera, the robot's joint names and the
// recorded frames, with ground truth where known. Plain data, shared by the
// synthetic protocol (scene/data_collection.hpp), the detector and the
// data-set files (io/dataset_file.hpp); real-robot data fills the same types.

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/data/ground_truth.hpp"
#include "kinegrad/data/image.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {

/// One recorded frame.
struct Sample {
  int sequence = 0;  // which start configuration
  int frame = 0;     // index within the sequence
  double time = 0;   // seconds since the start of the sequence
  Eigen::VectorXd q;
  RgbImage rgb;       // may be empty (not rendered / not loaded)
  DepthImage depth;   // metres
  LabelImage labels;  // may be empty (real data)
  bool has_ground_truth = false;
  GroundTruth ground_truth;
};

/// A recorded data set: a fixed camera, the robot's joint names and the frames.
struct Dataset {
  std::string robot_name;
  std::string ee_link;
  std::vector<std::string> joint_names;
  Intrinsics intrinsics;
  RigidTransform<double> world_T_camera;
  double far_plane = 10.0;
  double rate_hz = 5.0;
  /// The held object, where known (synthetic data): name, grasp and φ̄ = keypoints in the ee frame.
  bool has_object = false;
  std::string object_name;
  RigidTransform<double> ee_T_object;
  std::vector<Eigen::Vector3d> keypoints_in_ee;
  std::vector<Sample> samples;

  PinholeCamera camera() const { return PinholeCamera(intrinsics, world_T_camera); }
  int numSequences() const {
    int n = 0;
    for (const auto& s : samples) n = std::max(n, s.sequence + 1);
    return n;
  }
};

}  // namespace kinegrad
