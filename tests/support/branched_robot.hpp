// Shared by test_usability.cpp and test_usability_schema.cpp: a small branched robot with three
// leaf links.
#pragma once

#include <Eigen/Core>

#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"

namespace kgtest {

// base → arm (revolute z) → palm, and two fingers on the palm: three leaves
// (left, right, and a fixed camera mount on the base).
inline kinegrad::Model<double> branchedRobot() {
  kinegrad::ModelBuilder<double> b("branched");
  b.addLink("base").addLink("arm").addLink("palm").addLink("left").addLink("right").addLink("mount");
  b.addJoint("shoulder", kinegrad::JointType::Revolute, "base", "arm", kinegrad::RigidTransform<double>::Identity(),
             Eigen::Vector3d::UnitZ(), -2.0, 2.0);
  b.addJoint("wrist", kinegrad::JointType::Revolute, "arm", "palm",
             kinegrad::RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.4, 0, 0)), Eigen::Vector3d::UnitY(), -2.0, 2.0);
  b.addJoint("left_slide", kinegrad::JointType::Prismatic, "palm", "left",
             kinegrad::RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.1, 0.05, 0)), Eigen::Vector3d::UnitY(), 0.0,
             0.04);
  b.addJoint("right_spin", kinegrad::JointType::Continuous, "palm", "right",
             kinegrad::RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.1, -0.05, 0)), Eigen::Vector3d::UnitX());
  b.addJoint("mount_fixed", kinegrad::JointType::Fixed, "base", "mount",
             kinegrad::RigidTransform<double>::fromTranslation(Eigen::Vector3d(0, 0, 1)));
  return b.build();
}

}  // namespace kgtest
