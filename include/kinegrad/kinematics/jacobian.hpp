#pragma once
// Analytic Jacobians of link frames, extra frames, points and point sets.
//
// All functions read the poses that forwardKinematics(model, data, q) left in
// `data` (call it first, with the same q); they never modify `data`.
//
// Layout: a frame Jacobian is 6×nq with rows (vx, vy, vz, ωx, ωy, ωz) and one
// column per configuration coordinate, in configuration order
// (model.coordinateName(i)). A mimic joint adds multiplier × its column to its
// master's coordinate (the chain rule); fixed joints contribute nothing.
// What (v, ω) mean is chosen by ReferenceFrame:
//  - WorldAligned: v is the velocity of the frame origin, v and ω in world axes
//    (d/dt of world_T_frame.t, and the world angular velocity). The default.
//  - Local: the same twist expressed in the frame's own axes: v_local = Rᵀ v, ω_local = Rᵀ ω.
//  - World: the spatial twist: ω in world axes and v the velocity of the body
//    point that currently coincides with the world origin, v_O = v − ω × p.
// A point Jacobian is 3×nq: ∂(world position)/∂q of a point fixed to a link;
// a point-set Jacobian stacks K of them into 3K×nq (rows 3k..3k+2 for point k),
// which is what a camera projection chains onto.

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()
#include <string>
#include <type_traits>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/model.hpp"

namespace kinegrad {

template <class S>
using Matrix6X = Eigen::Matrix<S, 6, Eigen::Dynamic>;
template <class S>
using Matrix3X = Eigen::Matrix<S, 3, Eigen::Dynamic>;

/// Where a frame Jacobian's reference point is and in which axes it is expressed.
enum class ReferenceFrame {
  WorldAligned,  ///< reference point at the frame origin, world axes
  Local,         ///< reference point at the frame origin, frame axes
  World          ///< reference point at the world origin, world axes (spatial twist)
};

inline const char* toString(ReferenceFrame rf) {
  switch (rf) {
    case ReferenceFrame::WorldAligned: return "world-aligned";
    case ReferenceFrame::Local: return "local";
    case ReferenceFrame::World: return "world";
  }
  return "unknown";
}

namespace detail {

template <class S>
void checkLinkIndex(const Model<S>& model, int link, const char* fn) {
  KINEGRAD_CHECK(link >= 0 && link < model.numLinks(), LookupError, fn, ": link index: expected 0..",
                 model.numLinks() - 1, ", got ", link);
}

template <class S>
void checkFrameIndex(const Model<S>& model, int frame, const char* fn) {
  KINEGRAD_CHECK(frame >= 0 && frame < model.numFrames(), LookupError, fn, ": frame index: expected 0..",
                 model.numFrames() - 1, ", got ", frame);
}

/// A joint's world axis (see worldAxis) as three scalars, always inlined: the Jacobian loops
/// keep them in registers (an Eigen 3-vector returned through memory stalled them on
/// store-to-load forwarding).
template <class S>
KINEGRAD_ALWAYS_INLINE void worldAxisScalars(const Joint<S>& j, const RigidTransform<S>& wTj, S& ax, S& ay, S& az) {
  switch (j.axis_kind) {
    case AxisKind::X: ax = wTj.R(0, 0), ay = wTj.R(1, 0), az = wTj.R(2, 0); return;
    case AxisKind::Y: ax = wTj.R(0, 1), ay = wTj.R(1, 1), az = wTj.R(2, 1); return;
    case AxisKind::Z: ax = wTj.R(0, 2), ay = wTj.R(1, 2), az = wTj.R(2, 2); return;
    default: {
      const Vector3<S>& u = j.axis;
      ax = wTj.R(0, 0) * u[0] + wTj.R(0, 1) * u[1] + wTj.R(0, 2) * u[2];
      ay = wTj.R(1, 0) * u[0] + wTj.R(1, 1) * u[1] + wTj.R(1, 2) * u[2];
      az = wTj.R(2, 0) * u[0] + wTj.R(2, 1) * u[1] + wTj.R(2, 2) * u[2];
    }
  }
}

/// The world direction of a joint's axis (the axis is fixed in the joint frame
/// and unchanged by the joint's own rotation).
template <class S>
Vector3<S> worldAxis(const Joint<S>& j, const RigidTransform<S>& world_T_joint) {
  Vector3<S> a;
  worldAxisScalars(j, world_T_joint, a[0], a[1], a[2]);
  return a;
}

/// Adds into J (6×nq or its top 3 rows, zeroed by the caller) the world-aligned
/// columns of every joint supporting `link` (model.movingSupportJoints, stored when the
/// model was built), reference point p_world.
/// Rows = 6 writes (v; ω), Rows = 3 writes v only. J's columns start at J.col(0).
template <int Rows, class S, class JD>
void accumulateSupport(const Model<S>& model, const Data<S>& data, int link, const Vector3<S>& p_world,
                       Eigen::MatrixBase<JD>& J) {
  const Joint<S>* joints = model.joints().data();
  const RigidTransform<S>* world_T_joint = data.world_T_joint.data();
  const S px = p_world[0], py = p_world[1], pz = p_world[2];
  for (const int ji : model.movingSupportJoints(link)) {
    const Joint<S>& j = joints[ji];
    const RigidTransform<S>& wTj = world_T_joint[ji];
    S ax, ay, az;
    worldAxisScalars(j, wTj, ax, ay, az);
    const S m = j.isMimic() ? j.multiplier : S(1);
    const Eigen::Index col = j.q_index;
    if (j.type == JointType::Prismatic) {
      // v = a, ω = 0.
      J.coeffRef(0, col) += m * ax;
      J.coeffRef(1, col) += m * ay;
      J.coeffRef(2, col) += m * az;
      continue;
    }
    // v = a × (p − o), ω = a.
    const S dx = px - wTj.t[0], dy = py - wTj.t[1], dz = pz - wTj.t[2];
    J.coeffRef(0, col) += m * (ay * dz - az * dy);
    J.coeffRef(1, col) += m * (az * dx - ax * dz);
    J.coeffRef(2, col) += m * (ax * dy - ay * dx);
    if constexpr (Rows == 6) {
      J.coeffRef(3, col) += m * ax;
      J.coeffRef(4, col) += m * ay;
      J.coeffRef(5, col) += m * az;
    }
  }
}

/// grad += J_pᵀ b summed over points p_k fixed to `link`, without forming J_p: given
/// sum_b = Σ_k b_k and sum_p_cross_b = Σ_k p_k × b_k (world coordinates), each revolute joint
/// adds a · (Σ p_k × b_k − o × Σ b_k) = Σ_k b_k · (a × (p_k − o)) and each prismatic joint a · Σ b_k
/// (times the multiplier for a mimic joint) at its coordinate. grad has nq entries.
template <class S, class G>
void accumulateSupportTranspose(const Model<S>& model, const Data<S>& data, int link, const Vector3<S>& sum_b,
                                const Vector3<S>& sum_p_cross_b, G& grad) {
  const Joint<S>* joints = model.joints().data();
  const RigidTransform<S>* world_T_joint = data.world_T_joint.data();
  const S bx = sum_b[0], by = sum_b[1], bz = sum_b[2];
  for (const int ji : model.movingSupportJoints(link)) {
    const Joint<S>& j = joints[ji];
    const RigidTransform<S>& wTj = world_T_joint[ji];
    S ax, ay, az;
    worldAxisScalars(j, wTj, ax, ay, az);
    S g;
    if (j.type == JointType::Prismatic) {
      g = ax * bx + ay * by + az * bz;
    } else {
      const S ox = wTj.t[0], oy = wTj.t[1], oz = wTj.t[2];
      g = ax * (sum_p_cross_b[0] - (oy * bz - oz * by)) + ay * (sum_p_cross_b[1] - (oz * bx - ox * bz)) +
          az * (sum_p_cross_b[2] - (ox * by - oy * bx));
    }
    grad[j.q_index] += j.isMimic() ? S(j.multiplier * g) : g;
  }
}

template <class S>
void convertReference(const RigidTransform<S>& world_T_frame, ReferenceFrame rf, Matrix6X<S>& J) {
  switch (rf) {
    case ReferenceFrame::WorldAligned: return;
    case ReferenceFrame::Local: {
      const Matrix3<S> Rt = world_T_frame.R.transpose();
      J.template topRows<3>() = (Rt * J.template topRows<3>()).eval();
      J.template bottomRows<3>() = (Rt * J.template bottomRows<3>()).eval();
      return;
    }
    case ReferenceFrame::World: {
      // v_O = v_p − ω × p = v_p + p × ω.
      const Vector3<S>& p = world_T_frame.t;
      for (Eigen::Index c = 0; c < J.cols(); ++c) {
        const Vector3<S> w = J.template block<3, 1>(3, c);
        J.template block<3, 1>(0, c) += p.cross(w);
      }
      return;
    }
  }
}

template <class S>
void frameLikeJacobian(const Model<S>& model, const Data<S>& data, int link, const RigidTransform<S>& world_T_frame,
                       ReferenceFrame rf, Matrix6X<S>& J) {
  J.setZero(6, model.nq());
  accumulateSupport<6>(model, data, link, world_T_frame.t, J);
  convertReference(world_T_frame, rf, J);
}

}  // namespace detail

/// 6×nq Jacobian of link `link`'s frame (see the file comment for the layout).
/// Needs forwardKinematics(model, data, q) first.
template <class S>
void linkJacobian(const Model<S>& model, const Data<S>& data, int link, ReferenceFrame rf, Matrix6X<S>& J_link_q) {
  detail::checkModelData(model, data, "linkJacobian");
  detail::checkLinkIndex(model, link, "linkJacobian");
  detail::frameLikeJacobian(model, data, link, data.world_T_link[link], rf, J_link_q);
}

template <class S>
Matrix6X<S> linkJacobian(const Model<S>& model, const Data<S>& data, int link,
                         ReferenceFrame rf = ReferenceFrame::WorldAligned) {
  Matrix6X<S> J;
  linkJacobian(model, data, link, rf, J);
  return J;
}

/// linkJacobian of the link named `link` (LookupError, with suggestions, for an unknown name).
template <class S>
Matrix6X<S> linkJacobian(const Model<S>& model, const Data<S>& data, const std::string& link,
                         ReferenceFrame rf = ReferenceFrame::WorldAligned) {
  return linkJacobian(model, data, model.linkIndex(link), rf);
}

/// 6×nq Jacobian of extra frame `frame` (model.frames()); needs forwardKinematics first.
template <class S>
void frameJacobian(const Model<S>& model, const Data<S>& data, int frame, ReferenceFrame rf, Matrix6X<S>& J_frame_q) {
  detail::checkModelData(model, data, "frameJacobian");
  detail::checkFrameIndex(model, frame, "frameJacobian");
  detail::frameLikeJacobian(model, data, model.frames()[frame].parent_link, data.world_T_frame[frame], rf, J_frame_q);
}

template <class S>
Matrix6X<S> frameJacobian(const Model<S>& model, const Data<S>& data, int frame,
                          ReferenceFrame rf = ReferenceFrame::WorldAligned) {
  Matrix6X<S> J;
  frameJacobian(model, data, frame, rf, J);
  return J;
}

/// frameJacobian of the extra frame named `frame`.
template <class S>
Matrix6X<S> frameJacobian(const Model<S>& model, const Data<S>& data, const std::string& frame,
                          ReferenceFrame rf = ReferenceFrame::WorldAligned) {
  return frameJacobian(model, data, model.frameIndex(frame), rf);
}

/// World position of the point p_link fixed to link `link` (given in link
/// coordinates; any Eigen 3-vector expression), and optionally its 3×nq Jacobian
/// J_p_q = ∂p_world/∂q (a Matrix3X<S>, a MatrixX<S> or any resizable matrix of S).
/// Needs forwardKinematics first.
template <class S, class P>
Vector3<S> pointPosition(const Model<S>& model, const Data<S>& data, int link, const Eigen::MatrixBase<P>& p_link,
                         Matrix3X<S>* J_p_q = nullptr) {
  detail::checkModelData(model, data, "pointPosition");
  detail::checkLinkIndex(model, link, "pointPosition");
  KINEGRAD_CHECK(p_link.rows() == 3 && p_link.cols() == 1, SizeError, "pointPosition: p_link: expected 3x1, got ",
                 p_link.rows(), "x", p_link.cols());
  const Vector3<S> p_world = data.world_T_link[link] * p_link.template cast<S>();
  if (J_p_q) {
    J_p_q->setZero(3, model.nq());
    detail::accumulateSupport<3>(model, data, link, p_world, *J_p_q);
  }
  return p_world;
}

template <class S, class P, class JD>
Vector3<S> pointPosition(const Model<S>& model, const Data<S>& data, int link, const Eigen::MatrixBase<P>& p_link,
                         Eigen::PlainObjectBase<JD>* J_p_q) {
  static_assert(std::is_same<typename JD::Scalar, S>::value,
                "kinegrad::pointPosition: the Jacobian's scalar must be the model's");
  if (!J_p_q) return pointPosition(model, data, link, p_link);
  Matrix3X<S> J;
  const Vector3<S> p = pointPosition(model, data, link, p_link, &J);
  *J_p_q = J;
  return p;
}

/// pointPosition on the link named `link` (LookupError, with suggestions, for an unknown name).
template <class S, class P>
Vector3<S> pointPosition(const Model<S>& model, const Data<S>& data, const std::string& link,
                         const Eigen::MatrixBase<P>& p_link, Matrix3X<S>* J_p_q = nullptr) {
  return pointPosition(model, data, model.linkIndex(link), p_link, J_p_q);
}

template <class S, class P, class JD>
Vector3<S> pointPosition(const Model<S>& model, const Data<S>& data, const std::string& link,
                         const Eigen::MatrixBase<P>& p_link, Eigen::PlainObjectBase<JD>* J_p_q) {
  return pointPosition(model, data, model.linkIndex(link), p_link, J_p_q);
}

/// 3×nq Jacobian of the point p_link fixed to link `link`; needs forwardKinematics first.
template <class S, class P>
void pointJacobian(const Model<S>& model, const Data<S>& data, int link, const Eigen::MatrixBase<P>& p_link,
                   Matrix3X<S>& J_p_q) {
  pointPosition(model, data, link, p_link, &J_p_q);
}

template <class S, class P>
Matrix3X<S> pointJacobian(const Model<S>& model, const Data<S>& data, const std::string& link,
                          const Eigen::MatrixBase<P>& p_link) {
  Matrix3X<S> J;
  pointPosition(model, data, model.linkIndex(link), p_link, &J);
  return J;
}

/// K points, point k fixed to link links[k] at points_link.col(k) (link
/// coordinates). Writes their world positions (3×K) and, if requested, the
/// stacked 3K×nq Jacobian (rows 3k..3k+2 belong to point k). Needs forwardKinematics first.
template <class S, class P>
void pointSetPositions(const Model<S>& model, const Data<S>& data, const std::vector<int>& links,
                       const Eigen::MatrixBase<P>& points_link, Matrix3X<S>& world_points,
                       MatrixX<S>* J_points_q = nullptr) {
  detail::checkModelData(model, data, "pointSetPositions");
  const Eigen::Index K = static_cast<Eigen::Index>(links.size());
  KINEGRAD_CHECK(points_link.rows() == 3 && points_link.cols() == K, SizeError,
                 "pointSetPositions: points_link: expected 3x", K, " (one column per link index), got ",
                 points_link.rows(), "x", points_link.cols());
  for (Eigen::Index k = 0; k < K; ++k) detail::checkLinkIndex(model, links[k], "pointSetPositions");
  world_points.resize(3, K);
  if (J_points_q) J_points_q->setZero(3 * K, model.nq());
  for (Eigen::Index k = 0; k < K; ++k) {
    const int l = links[static_cast<size_t>(k)];
    const Vector3<S> p = data.world_T_link[l] * points_link.col(k).template cast<S>();
    world_points.col(k) = p;
    if (J_points_q) {
      auto rows = J_points_q->middleRows(3 * k, 3);
      detail::accumulateSupport<3>(model, data, l, p, rows);
    }
  }
}

/// The same for the origins of extra frames: world positions (3×K) of
/// model.frames()[frames[k]] and their stacked 3K×nq Jacobian.
template <class S>
void framePositions(const Model<S>& model, const Data<S>& data, const std::vector<int>& frames,
                    Matrix3X<S>& world_points, MatrixX<S>* J_points_q = nullptr) {
  detail::checkModelData(model, data, "framePositions");
  const Eigen::Index K = static_cast<Eigen::Index>(frames.size());
  for (Eigen::Index k = 0; k < K; ++k) detail::checkFrameIndex(model, frames[k], "framePositions");
  world_points.resize(3, K);
  if (J_points_q) J_points_q->setZero(3 * K, model.nq());
  for (Eigen::Index k = 0; k < K; ++k) {
    const int f = frames[static_cast<size_t>(k)];
    const Vector3<S>& p = data.world_T_frame[f].t;
    world_points.col(k) = p;
    if (J_points_q) {
      auto rows = J_points_q->middleRows(3 * k, 3);
      detail::accumulateSupport<3>(model, data, model.frames()[f].parent_link, p, rows);
    }
  }
}

}  // namespace kinegrad
