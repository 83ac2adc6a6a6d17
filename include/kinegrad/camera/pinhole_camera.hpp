#pragma once
// Pinhole camera: intrinsics, extrinsics and differentiable projection of
// world points to (u, v, depth).
//
// Camera frame convention (OpenCV): x right, y down, z forward (the optical
// axis). Pixel (u, v) = (fx·x/z + cx, fy·y/z + cy); depth = z, in metres.
// Pixel centres are at integer coordinates: pixel (0, 0) covers u ∈ [-0.5, 0.5).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <type_traits>

#include "kinegrad/errors.hpp"
#include "kinegrad/scalar.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace detail {

/// True for an Eigen expression other than a plain Vector3 of its scalar (which the
/// main overloads take), false for anything else (a scalar given as project<S>).
template <class T, class = void>
struct IsPointExpression : std::false_type {};
template <class T>
struct IsPointExpression<T, std::void_t<decltype(T::RowsAtCompileTime), typename T::Scalar>>
    : std::integral_constant<bool, !std::is_same<T, Vector3<typename T::Scalar>>::value> {};

}  // namespace detail

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  /// Throws ValueError unless fx, fy > 0, cx, cy finite and width, height > 0.
  void validate() const {
    KINEGRAD_CHECK(std::isfinite(fx) && fx > 0 && std::isfinite(fy) && fy > 0, ValueError,
                   "Intrinsics: focal lengths must be finite and positive, got fx=", fx, ", fy=", fy);
    KINEGRAD_CHECK(std::isfinite(cx) && std::isfinite(cy), ValueError,
                   "Intrinsics: principal point must be finite, got cx=", cx, ", cy=", cy);
    KINEGRAD_CHECK(width > 0 && height > 0, ValueError, "Intrinsics: image size must be positive, got ", width, "x",
                   height);
  }
  /// Intrinsics with the given horizontal field of view (radians) and the principal point at the centre.
  static Intrinsics fromFieldOfView(double horizontal_fov, int width, int height) {
    KINEGRAD_CHECK(horizontal_fov > 0 && horizontal_fov < kPi, ValueError,
                   "Intrinsics::fromFieldOfView: field of view must be in (0, pi), got ", horizontal_fov);
    Intrinsics k;
    k.width = width;
    k.height = height;
    k.fx = k.fy = 0.5 * width / std::tan(0.5 * horizontal_fov);
    k.cx = 0.5 * (width - 1);
    k.cy = 0.5 * (height - 1);
    k.validate();
    return k;
  }
};

/// The result of projecting one point. When the point is not in front of the
/// camera (depth ≤ PinholeCamera::kMinDepth) `in_front` is false and u, v are NaN;
/// depth is still the (non-positive) z coordinate.
template <class S>
struct Projection {
  Vector3<S> uvd;  // (u, v, depth)
  /// The point is finite and deeper than kMinDepth. A point at or behind the camera plane, or a
  /// non-finite one (NaN, or at infinity: its pixel is undefined), is not in front: uv NaN.
  bool in_front = false;
};

class PinholeCamera {
 public:
  /// Points closer than this along the optical axis are "not in front".
  static constexpr double kMinDepth = 1e-6;

  PinholeCamera(const Intrinsics& intrinsics, const RigidTransform<double>& world_T_camera)
      : K_(intrinsics), world_T_camera_(world_T_camera), camera_T_world_(world_T_camera.inverse()) {
    K_.validate();
    for (int r = 0; r < 3; ++r) {
      KINEGRAD_CHECK(std::isfinite(world_T_camera.t[r]), ValueError, "PinholeCamera: extrinsics translation is not finite");
      for (int c = 0; c < 3; ++c)
        KINEGRAD_CHECK(std::isfinite(world_T_camera.R(r, c)), ValueError, "PinholeCamera: extrinsics rotation is not finite");
    }
    const double orth = (world_T_camera.R.transpose() * world_T_camera.R - Eigen::Matrix3d::Identity()).norm();
    KINEGRAD_CHECK(orth < 1e-6 && world_T_camera.R.determinant() > 0, ValueError,
                   "PinholeCamera: extrinsics rotation is not a proper rotation (|RᵀR − I| = ", orth, ", det R = ",
                   world_T_camera.R.determinant(), "; a rotation has |RᵀR − I| < 1e-6 and det R = 1)");
  }

  /// A camera at `eye` looking at `target`; `up` gives the image's up direction
  /// (image v grows opposite to it). Throws if eye == target or up is parallel to the view.
  static PinholeCamera lookAt(const Intrinsics& intrinsics, const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                              const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ()) {
    KINEGRAD_CHECK(eye.allFinite() && target.allFinite() && up.allFinite(), ValueError,
                   "PinholeCamera::lookAt: eye, target and up must be finite");
    const Eigen::Vector3d forward = target - eye;
    KINEGRAD_CHECK(forward.norm() > 1e-12, ValueError, "PinholeCamera::lookAt: eye and target coincide");
    const Eigen::Vector3d z = forward.normalized();
    const Eigen::Vector3d right = z.cross(up);
    KINEGRAD_CHECK(right.norm() > 1e-9 * up.norm() && up.norm() > 0, ValueError,
                   "PinholeCamera::lookAt: up vector is zero or parallel to the viewing direction");
    const Eigen::Vector3d x = right.normalized();
    const Eigen::Vector3d y = z.cross(x);  // points "down" in the image
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = y;
    R.col(2) = z;
    return PinholeCamera(intrinsics, RigidTransform<double>(R, eye));
  }

  const Intrinsics& intrinsics() const { return K_; }
  const RigidTransform<double>& world_T_camera() const { return world_T_camera_; }
  const RigidTransform<double>& cameraTWorld() const { return camera_T_world_; }
  int width() const { return K_.width; }
  int height() const { return K_.height; }

  /// Projects a world point. Optionally writes J_uvd_p = ∂(u, v, depth)/∂p_world (3×3);
  /// the Jacobian is NaN when the point is not in front.
  template <class S>
  Projection<S> project(const Vector3<S>& p_world, Matrix3<S>* J_uvd_p = nullptr) const {
    const Vector3<S> p = camera_T_world_.R.template cast<S>() * p_world + camera_T_world_.t.template cast<S>();
    Projection<S> out;
    // (0 · inf in the rotation makes a point at infinity NaN here; its pixel is undefined.)
    out.in_front = value(p.z()) > kMinDepth && std::isfinite(value(p.z())) && std::isfinite(value(p.x())) &&
                   std::isfinite(value(p.y()));
    if (!out.in_front) {
      const S nan(std::numeric_limits<double>::quiet_NaN());
      out.uvd << nan, nan, p.z();
      if (J_uvd_p) J_uvd_p->setConstant(nan);
      return out;
    }
    const S inv_z = S(1) / p.z();
    const S x = p.x() * inv_z, y = p.y() * inv_z;
    out.uvd << S(K_.fx) * x + S(K_.cx), S(K_.fy) * y + S(K_.cy), p.z();
    if (J_uvd_p) {
      // ∂(u, v, d)/∂p_cam = [fx/z, 0, −fx·x/z; 0, fy/z, −fy·y/z; 0, 0, 1], then · camera_R_world.
      Matrix3<S> J_cam;
      J_cam << S(K_.fx) * inv_z, S(0), -S(K_.fx) * x * inv_z,  //
          S(0), S(K_.fy) * inv_z, -S(K_.fy) * y * inv_z,       //
          S(0), S(0), S(1);
      *J_uvd_p = J_cam * camera_T_world_.R.template cast<S>();
    }
    return out;
  }

  /// Projects and throws ValueError when the point is not in front of the camera.
  template <class S>
  Vector3<S> projectOrThrow(const Vector3<S>& p_world, Matrix3<S>* J_uvd_p = nullptr) const {
    const Projection<S> pr = project(p_world, J_uvd_p);
    KINEGRAD_CHECK(std::isfinite(value(p_world.x())) && std::isfinite(value(p_world.y())) &&
                       std::isfinite(value(p_world.z())),
                   ValueError, "PinholeCamera::project: point (", value(p_world.x()), ", ", value(p_world.y()), ", ",
                   value(p_world.z()), ") is not finite");
    KINEGRAD_CHECK(pr.in_front, ValueError, "PinholeCamera::project: point (", value(p_world.x()), ", ",
                   value(p_world.y()), ", ", value(p_world.z()), ") is at or behind the camera (depth ",
                   value(pr.uvd.z()), ")");
    return pr.uvd;
  }

  /// project and projectOrThrow of any Eigen 3-vector expression (camera.project(p + offset),
  /// a column of a 3×K matrix, a Map): it is evaluated once into a Vector3 of its scalar.
  template <class Derived, std::enable_if_t<detail::IsPointExpression<Derived>::value, int> = 0>
  Projection<typename Derived::Scalar> project(const Eigen::MatrixBase<Derived>& p_world,
                                               Matrix3<typename Derived::Scalar>* J_uvd_p = nullptr) const {
    using S = typename Derived::Scalar;
    checkPointShape(p_world.rows(), p_world.cols(), "PinholeCamera::project");
    return project(Vector3<S>(p_world), J_uvd_p);
  }
  template <class Derived, std::enable_if_t<detail::IsPointExpression<Derived>::value, int> = 0>
  Vector3<typename Derived::Scalar> projectOrThrow(const Eigen::MatrixBase<Derived>& p_world,
                                                   Matrix3<typename Derived::Scalar>* J_uvd_p = nullptr) const {
    using S = typename Derived::Scalar;
    checkPointShape(p_world.rows(), p_world.cols(), "PinholeCamera::projectOrThrow");
    return projectOrThrow(Vector3<S>(p_world), J_uvd_p);
  }

  /// True when (u, v) lies inside the image (pixel centres 0..width-1 with half-pixel borders).
  bool inImage(double u, double v) const {
    return u >= -0.5 && v >= -0.5 && u < K_.width - 0.5 && v < K_.height - 0.5;
  }

  /// The world point at pixel (u, v) and depth d (inverse of project).
  Eigen::Vector3d unproject(double u, double v, double depth) const {
    const Eigen::Vector3d p((u - K_.cx) / K_.fx * depth, (v - K_.cy) / K_.fy * depth, depth);
    return world_T_camera_ * p;
  }
  /// unproject of (u, v, depth) as one vector, e.g. the uvd that project returned.
  template <class Derived>
  Eigen::Vector3d unproject(const Eigen::MatrixBase<Derived>& uvd) const {
    checkPointShape(uvd.rows(), uvd.cols(), "PinholeCamera::unproject");
    return unproject(double(value(uvd(0))), double(value(uvd(1))), double(value(uvd(2))));
  }

 private:
  static void checkPointShape(Eigen::Index rows, Eigen::Index cols, const char* fn) {
    KINEGRAD_CHECK(rows == 3 && cols == 1, SizeError, fn, ": expected a 3x1 vector, got ", rows, "x", cols);
  }

  Intrinsics K_;
  RigidTransform<double> world_T_camera_;
  RigidTransform<double> camera_T_world_;
};

}  // namespace kinegrad
