#pragma once
// A rigid transform a_T_b = (R, t): maps coordinates in frame b to frame a,
// p_a = R p_b + t. Stored as a 3×3 rotation and a translation (no 4×4
// homogeneous storage), so composition is 27 + 9 multiply-adds.

#include <Eigen/Core>

#include "kinegrad/spatial/rotation.hpp"

namespace kinegrad {

template <class S>
struct RigidTransform {
  Matrix3<S> R = Matrix3<S>::Identity();
  Vector3<S> t = Vector3<S>::Zero();

  RigidTransform() = default;
  RigidTransform(const Matrix3<S>& rotation, const Vector3<S>& translation) : R(rotation), t(translation) {}

  static RigidTransform Identity() { return RigidTransform(); }
  static RigidTransform fromTranslation(const Vector3<S>& translation) {
    return RigidTransform(Matrix3<S>::Identity(), translation);
  }
  static RigidTransform fromRotation(const Matrix3<S>& rotation) {
    return RigidTransform(rotation, Vector3<S>::Zero());
  }
  /// URDF <origin xyz rpy>.
  static RigidTransform fromXyzRpy(const Vector3<S>& xyz, const Vector3<S>& rpy) {
    return RigidTransform(rotationFromRpy(rpy.x(), rpy.y(), rpy.z()), xyz);
  }

  /// Composition: (a_T_b * b_T_c) = a_T_c.
  RigidTransform operator*(const RigidTransform& b_T_c) const {
    return RigidTransform(R * b_T_c.R, R * b_T_c.t + t);
  }
  /// Action on a point: p_a = a_T_b * p_b.
  template <class P>
  Vector3<S> operator*(const Eigen::MatrixBase<P>& p_b) const {
    return R * p_b + t;
  }
  RigidTransform inverse() const {
    const Matrix3<S> Rt = R.transpose();
    return RigidTransform(Rt, -(Rt * t));
  }
  Eigen::Matrix<S, 4, 4> matrix() const {
    Eigen::Matrix<S, 4, 4> M = Eigen::Matrix<S, 4, 4>::Identity();
    M.template topLeftCorner<3, 3>() = R;
    M.template topRightCorner<3, 1>() = t;
    return M;
  }
  template <class NewScalar>
  RigidTransform<NewScalar> cast() const {
    return RigidTransform<NewScalar>(R.template cast<NewScalar>(), t.template cast<NewScalar>());
  }
};

}  // namespace kinegrad
