#pragma once
// Rotation matrices from axis-angle and URDF roll-pitch-yaw, templated on the scalar.

#include <Eigen/Core>
#include <cmath>

namespace kinegrad {

template <class S>
using Vector3 = Eigen::Matrix<S, 3, 1>;
template <class S>
using Matrix3 = Eigen::Matrix<S, 3, 3>;
template <class S>
using VectorX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S>
using MatrixX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

/// Skew-symmetric matrix [w]x with [w]x v = w × v.
template <class S>
Matrix3<S> skew(const Vector3<S>& w) {
  Matrix3<S> K;
  K << S(0), -w.z(), w.y(), w.z(), S(0), -w.x(), -w.y(), w.x(), S(0);
  return K;
}

/// Rotation about the unit vector `axis` by the angle θ with s = sin(θ), c = cos(θ) (Rodrigues):
/// R = I + s [a]x + (1 − c) [a]x².
template <class S, class A>
Matrix3<S> rotationAboutAxisSinCos(const Vector3<A>& axis, const S& s, const S& c) {
  const S one_c = S(1) - c;
  const S x = S(axis.x()), y = S(axis.y()), z = S(axis.z());
  Matrix3<S> R;
  R << c + x * x * one_c, x * y * one_c - z * s, x * z * one_c + y * s,  //
      y * x * one_c + z * s, c + y * y * one_c, y * z * one_c - x * s,   //
      z * x * one_c - y * s, z * y * one_c + x * s, c + z * z * one_c;
  return R;
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues):
/// R = I + sin(θ) [a]x + (1 − cos(θ)) [a]x².
template <class S, class A>
Matrix3<S> rotationAboutAxis(const Vector3<A>& axis, const S& angle) {
  using std::cos;
  using std::sin;
  const S s = sin(angle);
  const S c = cos(angle);
  return rotationAboutAxisSinCos(axis, s, c);
}

/// URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll).
template <class S>
Matrix3<S> rotationFromRpy(const S& roll, const S& pitch, const S& yaw) {
  using std::cos;
  using std::sin;
  const S cr = cos(roll), sr = sin(roll);
  const S cp = cos(pitch), sp = sin(pitch);
  const S cy = cos(yaw), sy = sin(yaw);
  Matrix3<S> R;
  R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return R;
}

/// Inverse of rotationFromRpy for a proper rotation matrix (roll, pitch, yaw).
/// At pitch = ±90° (gimbal lock) roll is set to 0 and yaw absorbs the rotation.
template <class S>
Vector3<S> rpyFromRotation(const Matrix3<S>& R) {
  using std::atan2;
  using std::sqrt;
  const S cp = sqrt(R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0));
  Vector3<S> rpy;
  if (cp > S(1e-10)) {
    rpy << atan2(R(2, 1), R(2, 2)), atan2(-R(2, 0), cp), atan2(R(1, 0), R(0, 0));
  } else {
    rpy << S(0), atan2(-R(2, 0), cp), atan2(-R(0, 1), R(1, 1));
  }
  return rpy;
}

}  // namespace kinegrad
