#pragma once
// The iiwa14 test scene shared by the schema and control tests and their
// benchmark: a 640 × 480 camera looking at the arm, three virtual points on
// iiwa_link_ee and a typical configuration near which samples are drawn.
// Eigen and kinegrad only (no Catch2), so benchmarks can include it too.

#include <random>
#include <string>

#include <Eigen/Core>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kgtest {

/// 55° horizontal field of view, 640 × 480, from (2, 0.4, 1.2) towards (0, 0, 0.6).
inline kinegrad::PinholeCamera iiwaCamera() {
  return kinegrad::PinholeCamera::lookAt(kinegrad::Intrinsics::fromFieldOfView(55.0 * kinegrad::kPi / 180.0, 640, 480),
                                         Eigen::Vector3d(2.0, 0.4, 1.2), Eigen::Vector3d(0.0, 0.0, 0.6));
}

/// The true virtual points φ̄ (one per column, in iiwa_link_ee's frame, metres).
inline Eigen::Matrix3Xd iiwaVirtualPoints() {
  Eigen::Matrix3Xd phi(3, 3);
  phi.col(0) << 0.10, 0.00, 0.05;
  phi.col(1) << -0.05, 0.08, 0.10;
  phi.col(2) << 0.00, -0.06, 0.15;
  return phi;
}

/// iiwaVirtualPoints() on iiwa_link_ee.
inline kinegrad::schema::VirtualLinks iiwaVirtualLinks() {
  kinegrad::schema::VirtualLinks l;
  l.parent_link = "iiwa_link_ee";
  l.phi = iiwaVirtualPoints();
  return l;
}

/// A typical pose of the arm, well inside the joint limits and in view of iiwaCamera().
inline Eigen::VectorXd iiwaTypicalConfiguration() {
  Eigen::VectorXd q(7);
  q << 0.35, 0.7, 0.0, -1.2, 0.0, 0.9, 0.0;
  return q;
}

/// q0 + a uniform draw in [−radius, radius] per coordinate.
inline Eigen::VectorXd randomNear(const Eigen::VectorXd& q0, double radius, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-radius, radius);
  Eigen::VectorXd q = q0;
  for (Eigen::Index i = 0; i < q.size(); ++i) q[i] += u(rng);
  return q;
}

}  // namespace kgtest
