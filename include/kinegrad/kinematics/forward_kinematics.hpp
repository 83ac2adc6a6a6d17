#pragma once
// Forward kinematics of every link and extra frame.

#include <cmath>

#include "kinegrad/errors.hpp"
#include "kinegrad/scalar.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/model.hpp"

namespace kinegrad {
namespace detail {


template <class S>
void checkModelData(const Model<S>& model, const Data<S>& data, const char* fn) {
  KINEGRAD_CHECK(data.num_links == model.numLinks() && data.num_frames == model.numFrames() &&
                     data.num_joints == model.numJoints() && data.nq == model.nq(),
                 SizeError, fn, ": Data was made for another model (links/joints/frames: expected ", model.numLinks(),
                 "/", model.numJoints(), "/", model.numFrames(), ", got ", data.num_links, "/", data.num_joints, "/",
                 data.num_frames, ")");
}

template <class S, class Derived>
void checkConfiguration(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, const char* fn) {
  KINEGRAD_CHECK(q.size() == model.nq(), SizeError, fn, ": q: expected ", model.nq(), " coordinates, got ", q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i)
    KINEGRAD_CHECK(std::isfinite(toDouble(q[i])), ValueError, fn, ": q[", i, "] (joint '",
                   model.coordinateName(static_cast<int>(i)), "') is not finite: ", toDouble(q[i]));
}

/// parent_T_joint · motion(value): the joint's child link pose in its parent link frame.
template <class S>
RigidTransform<S> jointTransform(const Joint<S>& j, const RigidTransform<S>& parent_T_joint, const S& value) {
  using std::cos;
  using std::sin;
  switch (j.type) {
    case JointType::Fixed: return parent_T_joint;
    case JointType::Prismatic:
      return RigidTransform<S>(parent_T_joint.R, parent_T_joint.t + parent_T_joint.R * (j.axis * value));
    case JointType::Revolute:
    case JointType::Continuous: break;
  }
  const S c = cos(value), s = sin(value);
  RigidTransform<S> out;
  out.t = parent_T_joint.t;
  const Matrix3<S>& P = parent_T_joint.R;
  // P · Rot(axis, value), with the cheap forms for coordinate axes.
  switch (j.axis_kind) {
    case AxisKind::X:
      out.R.col(0) = P.col(0);
      out.R.col(1) = c * P.col(1) + s * P.col(2);
      out.R.col(2) = c * P.col(2) - s * P.col(1);
      break;
    case AxisKind::Y:
      out.R.col(0) = c * P.col(0) - s * P.col(2);
      out.R.col(1) = P.col(1);
      out.R.col(2) = s * P.col(0) + c * P.col(2);
      break;
    case AxisKind::Z:
      out.R.col(0) = c * P.col(0) + s * P.col(1);
      out.R.col(1) = c * P.col(1) - s * P.col(0);
      out.R.col(2) = P.col(2);
      break;
    case AxisKind::General: out.R = P * rotationAboutAxis(j.axis, value); break;
  }
  return out;
}

}  // namespace detail

/// Joint values for every joint from the configuration q (mimic relations applied).
template <class S, class Derived>
void computeJointValues(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, std::vector<S>& values) {
  values.resize(static_cast<size_t>(model.numJoints()));
  for (int ji = 0; ji < model.numJoints(); ++ji) {
    const Joint<S>& j = model.joints()[ji];
    if (j.q_index < 0) {
      values[ji] = S(0);
    } else if (j.isMimic()) {
      values[ji] = j.multiplier * S(q[j.q_index]) + j.offset;
    } else {
      values[ji] = S(q[j.q_index]);
    }
  }
}

/// Recomputes data.world_T_frame from data.world_T_link (after forwardKinematics), e.g.
/// after the model's frame parameters changed.
template <class S>
void updateFramePlacements(const Model<S>& model, Data<S>& data) {
  for (int fi = 0; fi < model.numFrames(); ++fi) {
    const Frame<S>& f = model.frames()[fi];
    data.world_T_frame[fi] = data.world_T_link[f.parent_link] * f.link_T_frame;
  }
}

/// Computes data.world_T_link, data.world_T_joint and data.world_T_frame for configuration q
/// (size model.nq(), finite; throws SizeError / ValueError otherwise). The world frame is the root link.
template <class S, class Derived>
void forwardKinematics(const Model<S>& model, Data<S>& data, const Eigen::MatrixBase<Derived>& q) {
  detail::checkModelData(model, data, "forwardKinematics");
  detail::checkConfiguration(model, q, "forwardKinematics");
  computeJointValues(model, q, data.joint_value);
  data.world_T_link[0] = RigidTransform<S>::Identity();
  const auto& joints = model.joints();
  for (int ji = 0; ji < model.numJoints(); ++ji) {
    const Joint<S>& j = joints[ji];
    const RigidTransform<S>& world_T_parent = data.world_T_link[j.parent_link];
    data.world_T_joint[ji] = world_T_parent * j.parent_T_joint;
    data.world_T_link[j.child_link] =
        world_T_parent * detail::jointTransform(j, j.parent_T_joint, data.joint_value[ji]);
  }
  updateFramePlacements(model, data);
}

}  // namespace kinegrad
