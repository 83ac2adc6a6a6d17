#pragma once
// Scene: a robot seen by a pinhole camera, holding an object, above a table,
// in front of a background. Plain data; the renderer and the data-collection
// protocol only read it.

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/scene/object.hpp"

namespace kinegrad {
namespace scene {

/// The table: the rectangle |x − cx| ≤ hx, |y − cy| ≤ hy of the plane z = height (world).
struct Table {
  bool enabled = true;
  double height = 0.0;
  Eigen::Vector2d centre = Eigen::Vector2d(0.3, 0.0);
  Eigen::Vector2d half_extents = Eigen::Vector2d(1.5, 1.5);
  Eigen::Vector3d rgb = Eigen::Vector3d(0.78, 0.66, 0.50);
  /// Side of a checker pattern (metres; the second colour is 0.85 · rgb); 0 for a plain table.
  double checker_size = 0.25;
};

/// Lambert shading: colour · (ambient + diffuse · max(0, n · light)), light fixed in the world.
struct Lighting {
  Eigen::Vector3d direction_to_light = Eigen::Vector3d(0.45, 0.25, 1.0).normalized();
  double ambient = 0.35;
  double diffuse = 0.65;
};

/// Background: a vertical gradient from `top` (first image row) to `bottom` (last row).
struct Background {
  Eigen::Vector3d top = Eigen::Vector3d(0.62, 0.70, 0.80);
  Eigen::Vector3d bottom = Eigen::Vector3d(0.40, 0.45, 0.52);
};

struct Scene {
  Model<double> robot;
  /// What the robot looks like (its visuals, on robot's links); drawn by the renderer.
  GeometryModel geometry;
  /// Link the object is attached to (and whose origin is "the end-effector").
  int ee_link = -1;
  bool has_object = true;
  GraspedObject object;
  Table table;
  PinholeCamera camera;
  Lighting light;
  Background background;
  /// Depth of background pixels (metres); hits beyond it are not drawn.
  double far_plane = 10.0;

  Scene(Model<double> robot_model, GeometryModel robot_geometry, const std::string& ee_link_name,
        const PinholeCamera& cam, GraspedObject grasped = makeTObject())
      : robot(std::move(robot_model)), geometry(std::move(robot_geometry)), ee_link(robot.linkIndex(ee_link_name)),
        object(std::move(grasped)), camera(cam) {
    validate();
  }

  /// Throws (ValueError / LookupError) for an inconsistent scene.
  void validate() const {
    KINEGRAD_CHECK(ee_link >= 0 && ee_link < robot.numLinks(), LookupError, "Scene: ee_link index ", ee_link,
                   " out of range [0, ", robot.numLinks(), ")");
    KINEGRAD_CHECK(std::isfinite(far_plane) && far_plane > 0, ValueError, "Scene: far_plane must be positive, got ",
                   far_plane);
    KINEGRAD_CHECK(std::isfinite(table.height), ValueError, "Scene: table height is not finite");
    geometry.checkMatches(robot, "Scene");
    if (has_object) object.validate();
  }
  const std::string& eeLinkName() const { return robot.link(ee_link).name; }
};

/// The same camera for another image size, keeping the field of view and the
/// principal point's relative position (pixel centres at integers).
inline PinholeCamera withImageSize(const PinholeCamera& cam, int width, int height) {
  const Intrinsics& k = cam.intrinsics();
  KINEGRAD_CHECK(width > 0 && height > 0, ValueError, "withImageSize: size must be positive, got ", width, "x", height);
  const double sx = double(width) / k.width, sy = double(height) / k.height;
  Intrinsics n;
  n.width = width;
  n.height = height;
  n.fx = k.fx * sx;
  n.fy = k.fy * sy;
  n.cx = (k.cx + 0.5) * sx - 0.5;
  n.cy = (k.cy + 0.5) * sy - 0.5;
  return PinholeCamera(n, cam.world_T_camera());
}

}  // namespace scene
}  // namespace kinegrad
