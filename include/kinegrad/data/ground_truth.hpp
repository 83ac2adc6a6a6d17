#pragma once
// Ground truth for the paper's metrics at one configuration: the end-effector's
// pose and projection, the object keypoints (world and image) and the object's
// centre line (world and image). Plain data: the scene computes it
// (scene/ground_truth.hpp), the data-set files store it.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {

struct GroundTruth {
  RigidTransform<double> world_T_ee;
  /// (u, v, depth) of the end-effector origin; u, v NaN when it is behind the camera.
  Eigen::Vector3d ee_uvd = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool ee_in_front = false;
  /// Object keypoints: world positions and (u, v, depth) (u, v NaN when behind). Empty without an object.
  std::vector<Eigen::Vector3d> keypoints_world;
  std::vector<Eigen::Vector3d> keypoints_uvd;
  /// Centre-line end points, world and (u, v, depth).
  std::array<Eigen::Vector3d, 2> centre_line_world{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector3d, 2> centre_line_uvd{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};

  /// True when every keypoint is in front of the camera and at least `margin`
  /// pixels inside the image.
  bool keypointsInImage(const PinholeCamera& cam, double margin = 0.0) const {
    for (const auto& k : keypoints_uvd) {
      if (!std::isfinite(k.x()) || !std::isfinite(k.y()) || !(k.z() > PinholeCamera::kMinDepth)) return false;
      if (k.x() < margin - 0.5 || k.y() < margin - 0.5 || k.x() > cam.width() - 0.5 - margin ||
          k.y() > cam.height() - 0.5 - margin)
        return false;
    }
    return true;
  }
};

}  // namespace kinegrad
