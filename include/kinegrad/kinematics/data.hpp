#pragma once
// Data: the per-thread workspace that kinematics algorithms write into.
// One Data per thread and model; it holds no hidden caches that outlive a call
// beyond the results documented here.

#include <vector>

#include "kinegrad/kinematics/model.hpp"

namespace kinegrad {

template <class S = double>
struct Data {
  explicit Data(const Model<S>& model)
      : world_T_link(static_cast<size_t>(model.numLinks())),
        world_T_frame(static_cast<size_t>(model.numFrames())),
        world_T_joint(static_cast<size_t>(model.numJoints())),
        joint_value(static_cast<size_t>(model.numJoints()), S(0)),
        joint_sin(static_cast<size_t>(model.numJoints()), 0.0),
        joint_cos(static_cast<size_t>(model.numJoints()), 1.0),
        num_links(model.numLinks()),
        num_frames(model.numFrames()),
        num_joints(model.numJoints()),
        nq(model.nq()) {}

  /// Pose of every link frame in the world (root link) frame, after forwardKinematics.
  std::vector<RigidTransform<S>> world_T_link;
  /// Pose of every extra frame in the world frame, after forwardKinematics.
  std::vector<RigidTransform<S>> world_T_frame;
  /// Pose of every joint frame (parent link · origin, before the joint motion):
  /// its origin lies on the joint axis, R · axis is the world axis.
  std::vector<RigidTransform<S>> world_T_joint;
  /// Joint values (mimic relations applied; 0 for fixed joints).
  std::vector<S> joint_value;
  /// Scratch of the double forward kinematics: sin and cos of every joint value (computed
  /// together, in one vectorised loop, before the chain). Unused for other scalars.
  std::vector<double> joint_sin, joint_cos;

  /// Sizes of the model this Data was made for (checked by the algorithms).
  int num_links, num_frames, num_joints, nq;
};

}  // namespace kinegrad
