#pragma once
// Computing the ground truth (data/ground_truth.hpp) of a scene at one
// configuration: the end-effector's pose and projection, the object keypoints
// and the object's centre line, in the world and in the image.

#include <Eigen/Core>
#include <vector>

#include "kinegrad/data/ground_truth.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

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
