#pragma once
// Ground truth for the paper's metrics at one configuration: the end-effector's
// pose and projection, the object keypoints (world and image) and the object's
// centre line (world and image).

#include <Eigen/Core>
#include <array>
#include <limits>
#include <vector>

#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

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

/// Ground truth from a Data on which forwardKinematics(scene.robot, data, q) has run.
inline GroundTruth computeGroundTruth(const Scene& scene, const Data<double>& data) {
  KINEGRAD_CHECK(data.num_links == scene.robot.numLinks(), SizeError,
                 "computeGroundTruth: Data was made for another model (links: expected ", scene.robot.numLinks(),
                 ", got ", data.num_links, ")");
  GroundTruth gt;
  gt.world_T_ee = data.world_T_link[static_cast<size_t>(scene.ee_link)];
  const Projection<double> pe = scene.camera.project(Eigen::Vector3d(gt.world_T_ee.t));
  gt.ee_uvd = pe.uvd;
  gt.ee_in_front = pe.in_front;
  if (scene.has_object) {
    const RigidTransform<double> world_T_object = gt.world_T_ee * scene.object.ee_T_object;
    for (const auto& k : scene.object.keypoints_in_object) {
      const Eigen::Vector3d p = world_T_object * k;
      gt.keypoints_world.push_back(p);
      gt.keypoints_uvd.push_back(scene.camera.project(p).uvd);
    }
    for (int i = 0; i < 2; ++i) {
      gt.centre_line_world[i] = world_T_object * scene.object.centre_line_in_object[i];
      gt.centre_line_uvd[i] = scene.camera.project(gt.centre_line_world[i]).uvd;
    }
  }
  return gt;
}

/// Ground truth at configuration q (runs forward kinematics).
inline GroundTruth computeGroundTruth(const Scene& scene, const Eigen::VectorXd& q) {
  Data<double> data(scene.robot);
  forwardKinematics(scene.robot, data, q);
  return computeGroundTruth(scene, data);
}

}  // namespace scene
}  // namespace kinegrad
