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

/// f(0), f(1), f(2): a loop over three rows or columns, unrolled at every optimisation level
/// (GCC does not unroll small loops at -O2, and an indexed array stays in memory).
template <class F>
KINEGRAD_ALWAYS_INLINE void unroll3(F&& f) {
  f(0);
  f(1);
  f(2);
}

/// A pose as 12 named scalars (R column-major, then t) for the FK recursion. Every access
/// uses a constant index, so the compiler keeps a pose in registers through the chain.
/// With Eigen's 3-vectors it kept the pose in memory, stored as 16 + 8 bytes per column and
/// reloaded 16 bytes at other offsets: a store-to-load forwarding stall on every joint.
template <class S>
struct ChainPose {
  S R[9];
  S t[3];

  static ChainPose identity() {
    ChainPose p;
    unroll3([&](int c) {
      unroll3([&](int r) { p.R[3 * c + r] = S(r == c ? 1 : 0); });
      p.t[c] = S(0);
    });
    return p;
  }
  static ChainPose from(const RigidTransform<S>& T) {
    ChainPose p;
    unroll3([&](int c) {
      unroll3([&](int r) { p.R[3 * c + r] = T.R(r, c); });
      p.t[c] = T.t[c];
    });
    return p;
  }
  void store(RigidTransform<S>& T) const {
    unroll3([&](int c) {
      unroll3([&](int r) { T.R(r, c) = R[3 * c + r]; });
      T.t[c] = t[c];
    });
  }
  void copyRotation(const ChainPose& P) {
    unroll3([&](int c) { unroll3([&](int r) { R[3 * c + r] = P.R[3 * c + r]; }); });
  }
  RigidTransform<S> transform() const {
    RigidTransform<S> T;
    store(T);
    return T;
  }
};

/// Column `perm` of R, times `sign`, into out[0..2] (constant indices in every branch).
template <class S>
inline void signedColumn(const S* R, signed char perm, signed char sign, S* out) {
  const int c = perm == 0 ? 0 : (perm == 1 ? 3 : 6);
  S x, y, z;
  if (c == 0) {
    x = R[0], y = R[1], z = R[2];
  } else if (c == 3) {
    x = R[3], y = R[4], z = R[5];
  } else {
    x = R[6], y = R[7], z = R[8];
  }
  if (sign < 0) {
    out[0] = -x, out[1] = -y, out[2] = -z;
  } else {
    out[0] = x, out[1] = y, out[2] = z;
  }
}

/// The 9 rotation scalars (column-major) and 3 translation scalars of a pose: a ChainPose
/// (locals, for double) or a RigidTransform in Data (written in place, for dual scalars, whose
/// poses are too large to copy around).
template <class S>
inline S* poseR(ChainPose<S>& p) { return p.R; }
template <class S>
inline const S* poseR(const ChainPose<S>& p) { return p.R; }
template <class S>
inline S* poseT(ChainPose<S>& p) { return p.t; }
template <class S>
inline const S* poseT(const ChainPose<S>& p) { return p.t; }
template <class S>
inline S* poseR(RigidTransform<S>& p) { return p.R.data(); }
template <class S>
inline const S* poseR(const RigidTransform<S>& p) { return p.R.data(); }
template <class S>
inline S* poseT(RigidTransform<S>& p) { return p.t.data(); }
template <class S>
inline const S* poseT(const RigidTransform<S>& p) { return p.t.data(); }

/// world_T_joint = world_T_parent · parent_T_joint, using the origin's structure.
template <class S, class PIn, class POut>
inline void composeJointOrigin(const Joint<S>& j, const PIn& P, POut& out) {
  const S* PR = poseR(P);
  const S* Pt = poseT(P);
  S* oR = poseR(out);
  S* ot = poseT(out);
  const Vector3<S>& o = j.parent_T_joint.t;
  unroll3([&](int r) { ot[r] = PR[r] * o[0] + PR[3 + r] * o[1] + PR[6 + r] * o[2] + Pt[r]; });
  if (j.origin_rotation_kind == RotationKind::Identity) {
    unroll3([&](int k) { unroll3([&](int r) { oR[3 * k + r] = PR[3 * k + r]; }); });
  } else if (j.origin_rotation_kind == RotationKind::SignedPermutation) {
    signedColumn(PR, j.origin_perm[0], j.origin_sign[0], oR);
    signedColumn(PR, j.origin_perm[1], j.origin_sign[1], oR + 3);
    signedColumn(PR, j.origin_perm[2], j.origin_sign[2], oR + 6);
  } else {
    const Matrix3<S>& O = j.parent_T_joint.R;
    unroll3([&](int c) {
      unroll3([&](int r) { oR[3 * c + r] = PR[r] * O(0, c) + PR[3 + r] * O(1, c) + PR[6 + r] * O(2, c); });
    });
  }
}

/// world_T_child = world_T_joint · motion(value), given s = sin(value) and c = cos(value)
/// (used by revolute and continuous joints only).
template <class S, class T, class PIn, class POut>
inline void applyJointMotion(const Joint<S>& j, const PIn& P, const S& value, const T& s, const T& c, POut& out) {
  const S* PR = poseR(P);
  const S* Pt = poseT(P);
  S* oR = poseR(out);
  S* ot = poseT(out);
  if (j.type == JointType::Fixed) {
    unroll3([&](int k) {
      unroll3([&](int r) { oR[3 * k + r] = PR[3 * k + r]; });
      ot[k] = Pt[k];
    });
    return;
  }
  if (j.type == JointType::Prismatic) {
    unroll3([&](int k) { unroll3([&](int r) { oR[3 * k + r] = PR[3 * k + r]; }); });
    switch (j.axis_kind) {
      case AxisKind::X:
        unroll3([&](int r) { ot[r] = Pt[r] + value * PR[r]; });
        break;
      case AxisKind::Y:
        unroll3([&](int r) { ot[r] = Pt[r] + value * PR[3 + r]; });
        break;
      case AxisKind::Z:
        unroll3([&](int r) { ot[r] = Pt[r] + value * PR[6 + r]; });
        break;
      default: {
        const S a0 = j.axis[0] * value, a1 = j.axis[1] * value, a2 = j.axis[2] * value;
        unroll3([&](int r) { ot[r] = Pt[r] + PR[r] * a0 + PR[3 + r] * a1 + PR[6 + r] * a2; });
        break;
      }
    }
    return;
  }
  unroll3([&](int r) { ot[r] = Pt[r]; });
  // P · Rot(axis, value), with the cheap forms for coordinate axes.
  switch (j.axis_kind) {
    case AxisKind::X:
      unroll3([&](int r) {
        oR[r] = PR[r];
        oR[3 + r] = c * PR[3 + r] + s * PR[6 + r];
        oR[6 + r] = c * PR[6 + r] - s * PR[3 + r];
      });
      break;
    case AxisKind::Y:
      unroll3([&](int r) {
        oR[r] = c * PR[r] - s * PR[6 + r];
        oR[3 + r] = PR[3 + r];
        oR[6 + r] = s * PR[r] + c * PR[6 + r];
      });
      break;
    case AxisKind::Z:
      unroll3([&](int r) {
        oR[r] = c * PR[r] + s * PR[3 + r];
        oR[3 + r] = c * PR[3 + r] - s * PR[r];
        oR[6 + r] = PR[6 + r];
      });
      break;
    default: {  // AxisKind::General
      const Matrix3<S> M = rotationAboutAxisSinCos(j.axis, S(s), S(c));
      unroll3([&](int k) {
        unroll3([&](int r) { oR[3 * k + r] = PR[r] * M(0, k) + PR[3 + r] * M(1, k) + PR[6 + r] * M(2, k); });
      });
      break;
    }
  }
}

/// The same, computing sin and cos of the value (revolute and continuous joints).
template <class S, class PIn, class POut>
inline void applyJointMotion(const Joint<S>& j, const PIn& P, const S& value, POut& out) {
  S s(0), c(1);
  if (j.type == JointType::Revolute || j.type == JointType::Continuous) sinCos(value, s, c);
  applyJointMotion(j, P, value, s, c, out);
}

/// The FK recursion on data.joint_value (already filled). For double, the pose being extended
/// stays in a local (registers) while the joints form a chain; Data is only written, and read
/// back only where the tree branches (a joint whose parent is not the previous joint's child).
/// Dual poses (12 × (N + 1) scalars) are written in place in Data: copying them cost more.
template <class S>
KINEGRAD_FLATTEN inline void forwardRecursion(const Model<S>& model, Data<S>& data) {
  RigidTransform<S>* world_T_link = data.world_T_link.data();
  RigidTransform<S>* world_T_joint = data.world_T_joint.data();
  const Joint<S>* joints = model.joints().data();
  const S* values = data.joint_value.data();
  const int nj = model.numJoints();
  // Every joint's sin and cos first, in one vectorised loop: the chain then only multiplies.
  double* sines = data.joint_sin.data();
  double* cosines = data.joint_cos.data();
  if constexpr (std::is_same<S, double>::value) sinCosArray(values, sines, cosines, nj);
  if constexpr (std::is_same<S, double>::value) {
    ChainPose<S> current = ChainPose<S>::identity();  // world_T_link[current_link]
    int current_link = 0;
    current.store(world_T_link[0]);
    for (int ji = 0; ji < nj; ++ji) {
      const Joint<S>& j = joints[ji];
      if (j.parent_link != current_link) current = ChainPose<S>::from(world_T_link[j.parent_link]);
      ChainPose<S> joint_pose;
      composeJointOrigin(j, current, joint_pose);
      joint_pose.store(world_T_joint[ji]);
      applyJointMotion(j, joint_pose, values[ji], sines[ji], cosines[ji], current);
      current_link = j.child_link;
      current.store(world_T_link[current_link]);
    }
  } else {
    world_T_link[0] = RigidTransform<S>::Identity();
    for (int ji = 0; ji < nj; ++ji) {
      const Joint<S>& j = joints[ji];
      composeJointOrigin(j, world_T_link[j.parent_link], world_T_joint[ji]);
      applyJointMotion(j, world_T_joint[ji], values[ji], world_T_link[j.child_link]);
    }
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
/// (composes only the link's support joints, model.supportJoints(link)). Checks q like forwardKinematics.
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
    const Joint<S>* joints = model.joints().data();
    const IndexRange support = model.supportJoints(link);
    const int n = support.size();
    auto jointValue = [&](const Joint<S>& j) {
      if (j.q_index < 0) return S(0);
      return j.isMimic() ? S(j.multiplier * S(q[j.q_index]) + j.offset) : S(q[j.q_index]);
    };
    detail::ChainPose<S> world_T_link = detail::ChainPose<S>::identity(), world_T_joint;
    constexpr int kBatch = 64;  // chains up to this long get their sines and cosines in one loop
    if constexpr (std::is_same<S, double>::value) {
      if (n <= kBatch) {
        double values[kBatch], sines[kBatch], cosines[kBatch];
        for (int k = 0; k < n; ++k) values[k] = jointValue(joints[support[k]]);
        sinCosArray(values, sines, cosines, n);
        for (int k = 0; k < n; ++k) {
          const Joint<S>& j = joints[support[k]];
          detail::composeJointOrigin(j, world_T_link, world_T_joint);
          detail::applyJointMotion(j, world_T_joint, values[k], sines[k], cosines[k], world_T_link);
        }
        return world_T_link.transform();
      }
    }
    for (const int ji : support) {
      const Joint<S>& j = joints[ji];
      detail::composeJointOrigin(j, world_T_link, world_T_joint);
      detail::applyJointMotion(j, world_T_joint, jointValue(j), world_T_link);
    }
    return world_T_link.transform();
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
