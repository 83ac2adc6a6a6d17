#pragma once
// The project's default scene: the KUKA iiwa14 standing on a table (its base at
// the world origin, the table top at z = 0), holding a T-shaped object on its
// flange, seen by a camera about 2 m away that frames the arm's workspace.
// Eigen only: the iiwa14 is built in code (robots/iiwa14.hpp).
//
//   auto scene = kinegrad::scene::defaultIiwaScene();        // 64×64, for training
//   auto big = kinegrad::scene::defaultIiwaScene(256);       // for pictures
//   scene.object.keypointsInEe();                             // φ̄, the ground-truth virtual links

#include <Eigen/Core>
#include <cmath>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/object.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

/// Where the default camera looks from and at (world frame, metres) and its horizontal field of view.
struct DefaultCameraPlacement {
  Eigen::Vector3d eye = Eigen::Vector3d(1.70, 0.90, 1.30);
  Eigen::Vector3d target = Eigen::Vector3d(0.05, 0.0, 0.50);
  double horizontal_fov = 50.0 * kPi / 180.0;
};

/// The default camera for a square image of `image_size` pixels.
inline PinholeCamera defaultCamera(int image_size = 64, const DefaultCameraPlacement& placement = {}) {
  return PinholeCamera::lookAt(Intrinsics::fromFieldOfView(placement.horizontal_fov, image_size, image_size),
                               placement.eye, placement.target, Eigen::Vector3d::UnitZ());
}

/// The iiwa14 on a table holding `object` (default: the T-shape) at its flange link iiwa_link_ee.
inline Scene defaultIiwaScene(int image_size = 64, GraspedObject object = makeTObject()) {
  Scene s(robots::iiwa14(), robots::iiwa14Geometry(), "iiwa_link_ee", defaultCamera(image_size), std::move(object));
  s.table.height = 0.0;
  return s;
}

/// A typical configuration of the default scene: arm leaning towards the camera, the T held up and visible.
inline Eigen::VectorXd defaultIiwaConfiguration() {
  Eigen::VectorXd q(7);
  q << 0.3, 1.2, 0.0, 0.6, 0.0, -0.5, 0.6;
  return q;
}

}  // namespace scene
}  // namespace kinegrad
