#pragma once
// Forward kinematics of every link and extra frame.

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/scalar.hpp"
#include "kinegrad/spatial/sincos.hpp"

namespace kinegrad {
namespace detail {

/// q's scalar must be the model's, except that plain numbers convert to each
/// other (a float q on a double model). A dual model with a double q would give
/// zero derivatives with respect to q, and a double model with a dual q cannot
/// carry them: both are compile errors with this message (and nothing else: the
/// functions skip their body after the static_assert).
template <class ModelScalar, class QScalar>
constexpr bool kScalarsAgree = std::is_same<ModelScalar, QScalar>::value ||
                               (std::is_arithmetic<ModelScalar>::value && std::is_arithmetic<QScalar>::value);

#define KINEGRAD_DETAIL_SCALAR_MISMATCH_MESSAGE                                                                     \
  "kinegrad: the scalar type of q differs from the model's. To differentiate with dual numbers, cast the model "   \
  "once (model.cast<Dual<double, N>>(), or use DualKinematics in kinematics/dual_jacobian.hpp) and seed q's lanes: " \
  "q[i] = Dual<double, N>(value, i). For derivatives only with respect to the model's parameters, pass "           \
  "q.cast<Dual<double, N>>() explicitly."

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
    KINEGRAD_CHECK(std::isfinite(value(q[i])), ValueError, fn, ": q[", i, "] (joint '",
                   model.coordinateName(static_cast<int>(i)), "') is not finite: ", value(q[i]));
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
  S s, c;
  sinCos(value, s, c);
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
  constexpr bool agree = detail::kScalarsAgree<S, typename Derived::Scalar>;
  static_assert(agree, KINEGRAD_DETAIL_SCALAR_MISMATCH_MESSAGE);
  if constexpr (agree) {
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

namespace detail {

/// world_T_joint = world_T_parent · parent_T_joint, using the origin's structure.
template <class S>
inline void composeJointOrigin(const Joint<S>& j, const RigidTransform<S>& world_T_parent,
                               RigidTransform<S>& world_T_joint) {
  const Matrix3<S>& Rp = world_T_parent.R;
  switch (j.origin_rotation_kind) {
    case RotationKind::Identity: world_T_joint.R = Rp; break;
    case RotationKind::SignedPermutation:
      for (int c = 0; c < 3; ++c) {
        if (j.origin_sign[c] > 0)
          world_T_joint.R.col(c) = Rp.col(j.origin_perm[c]);
        else
          world_T_joint.R.col(c) = -Rp.col(j.origin_perm[c]);
      }
      break;
    case RotationKind::General: world_T_joint.R.noalias() = Rp * j.parent_T_joint.R; break;
  }
  world_T_joint.t.noalias() = Rp * j.parent_T_joint.t;
  world_T_joint.t += world_T_parent.t;
}

/// world_T_child = world_T_joint · motion(value), written in place.
template <class S>
inline void applyJointMotion(const Joint<S>& j, const RigidTransform<S>& world_T_joint, const S& value,
                             RigidTransform<S>& world_T_child) {
  using std::cos;
  using std::sin;
  const Matrix3<S>& P = world_T_joint.R;
  Matrix3<S>& R = world_T_child.R;
  if (j.type == JointType::Fixed) {
    world_T_child = world_T_joint;
    return;
  }
  if (j.type == JointType::Prismatic) {
    R = P;
    switch (j.axis_kind) {
      case AxisKind::X: world_T_child.t = world_T_joint.t + value * P.col(0); break;
      case AxisKind::Y: world_T_child.t = world_T_joint.t + value * P.col(1); break;
      case AxisKind::Z: world_T_child.t = world_T_joint.t + value * P.col(2); break;
      case AxisKind::General: world_T_child.t = world_T_joint.t + P * (j.axis * value); break;
    }
    return;
  }
  S s, c;
  sinCos(value, s, c);
  world_T_child.t = world_T_joint.t;
  switch (j.axis_kind) {
    case AxisKind::X:
      R.col(0) = P.col(0);
      R.col(1) = c * P.col(1) + s * P.col(2);
      R.col(2) = c * P.col(2) - s * P.col(1);
      break;
    case AxisKind::Y:
      R.col(0) = c * P.col(0) - s * P.col(2);
      R.col(1) = P.col(1);
      R.col(2) = s * P.col(0) + c * P.col(2);
      break;
    case AxisKind::Z:
      R.col(0) = c * P.col(0) + s * P.col(1);
      R.col(1) = c * P.col(1) - s * P.col(0);
      R.col(2) = P.col(2);
      break;
    case AxisKind::General: R.noalias() = P * rotationAboutAxis(j.axis, value); break;
  }
}

/// The FK recursion on data.joint_value (already filled).
template <class S>
KINEGRAD_FLATTEN inline void forwardRecursion(const Model<S>& model, Data<S>& data) {
  data.world_T_link[0] = RigidTransform<S>::Identity();
  const Joint<S>* joints = model.joints().data();
  RigidTransform<S>* world_T_link = data.world_T_link.data();
  RigidTransform<S>* world_T_joint = data.world_T_joint.data();
  const S* values = data.joint_value.data();
  const int nj = model.numJoints();
  for (int ji = 0; ji < nj; ++ji) {
    const Joint<S>& j = joints[ji];
    composeJointOrigin(j, world_T_link[j.parent_link], world_T_joint[ji]);
    applyJointMotion(j, world_T_joint[ji], values[ji], world_T_link[j.child_link]);
  }
  updateFramePlacements(model, data);
}
}  // namespace detail

/// forwardKinematics without any check of q or data (size, finiteness): for hot
/// loops that validated their inputs once. Same results as forwardKinematics for
/// valid inputs; undefined behaviour for a wrong-size q or another model's Data.
template <class S, class Derived>
void forwardKinematicsUnchecked(const Model<S>& model, Data<S>& data, const Eigen::MatrixBase<Derived>& q) {
  computeJointValues(model, q, data.joint_value);
  detail::forwardRecursion(model, data);
}

/// Computes data.world_T_link, data.world_T_joint and data.world_T_frame for configuration q
/// (size model.nq(), finite; throws SizeError / ValueError otherwise). The world frame is the root link.
/// q is not checked against the joint limits (q = 100 rad on a revolute joint is a valid
/// pose); see withinLimits / clampToLimits (kinematics/configuration.hpp). q's scalar must be
/// the model's (a static_assert says so otherwise).
template <class S, class Derived>
void forwardKinematics(const Model<S>& model, Data<S>& data, const Eigen::MatrixBase<Derived>& q) {
  detail::checkModelData(model, data, "forwardKinematics");
  detail::checkConfiguration(model, q, "forwardKinematics");
  forwardKinematicsUnchecked(model, data, q);
}

/// The pose world_T_link of one link for configuration q, without a Data
/// (composes only the joints on the path from the root). Checks q like forwardKinematics.
template <class S, class Derived>
KINEGRAD_FLATTEN RigidTransform<S> linkPlacement(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, int link) {
  constexpr bool agree = detail::kScalarsAgree<S, typename Derived::Scalar>;
  static_assert(agree, KINEGRAD_DETAIL_SCALAR_MISMATCH_MESSAGE);
  if constexpr (!agree) {
    return RigidTransform<S>();
  } else {
    detail::checkConfiguration(model, q, "linkPlacement");
    KINEGRAD_CHECK(link >= 0 && link < model.numLinks(), LookupError, "linkPlacement: link index: expected 0..",
                   model.numLinks() - 1, ", got ", link);
    const auto& joints = model.joints();
    const auto& links = model.links();
    // The path root → link, collected leaf-first (on the stack for trees up to 64 deep).
    int path_buffer[64];
    std::vector<int> path_heap;
    int* path = path_buffer;
    int depth = 0;
    for (int ji = links[link].parent_joint; ji >= 0; ji = links[joints[ji].parent_link].parent_joint) {
      if (depth == 64 && path == path_buffer) {
        path_heap.assign(path_buffer, path_buffer + 64);
        path = nullptr;
      }
      if (path) {
        path[depth] = ji;
      } else {
        path_heap.push_back(ji);
      }
      ++depth;
    }
    if (!path) path = path_heap.data();
    RigidTransform<S> world_T_link, world_T_joint;
    for (int k = depth - 1; k >= 0; --k) {
      const Joint<S>& j = joints[path[k]];
      S value(0);
      if (j.q_index >= 0) value = j.isMimic() ? S(j.multiplier * S(q[j.q_index]) + j.offset) : S(q[j.q_index]);
      detail::composeJointOrigin(j, world_T_link, world_T_joint);
      detail::applyJointMotion(j, world_T_joint, value, world_T_link);
    }
    return world_T_link;
  }
}

/// linkPlacement of the link named `link` (LookupError, with suggestions, for an unknown name).
template <class S, class Derived>
RigidTransform<S> linkPlacement(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, const std::string& link) {
  return linkPlacement(model, q, model.linkIndex(link));
}

/// The pose world_T_frame of an extra frame (model.frames()) for configuration q, without a Data.
template <class S, class Derived>
RigidTransform<S> framePlacement(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, int frame) {
  KINEGRAD_CHECK(frame >= 0 && frame < model.numFrames(), LookupError, "framePlacement: frame index: expected 0..",
                 model.numFrames() - 1, ", got ", frame);
  const Frame<S>& f = model.frames()[static_cast<size_t>(frame)];
  return linkPlacement(model, q, f.parent_link) * f.link_T_frame;
}

/// framePlacement of the frame named `frame`.
template <class S, class Derived>
RigidTransform<S> framePlacement(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, const std::string& frame) {
  return framePlacement(model, q, model.frameIndex(frame));
}

}  // namespace kinegrad
