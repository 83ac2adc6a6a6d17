#pragma once
// The object the arm holds: a rigid set of primitives (parts), its keypoints and
// centre line, and the grasp ee_T_object that attaches it to the end-effector.
//
// Frames: the object frame has its origin at the grasp point and +z pointing
// away from the hand (the default grasp puts it on the flange, ee_T_object = I).
// Keypoints are interior points close to the object's extremities, so that each
// one projects onto the object's silhouette whenever it is not occluded.
// `keypointsInEe()` are the paper's ground-truth virtual-link translations φ̄
// (the regression of schema/ recovers them); a re-grasp (new ee_T_object)
// changes them.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace scene {

/// One primitive of an object. Sizes as in Visual: Box full extents, Cylinder
/// (radius, length, 0) along z, Sphere (radius, 0, 0). Mesh is not allowed.
struct ObjectPart {
  std::string name;
  Visual::Shape shape = Visual::Shape::Box;
  RigidTransform<double> object_T_part;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Vector3d rgb = Eigen::Vector3d(0.8, 0.2, 0.6);
};

struct GraspedObject {
  std::string name;
  std::vector<ObjectPart> parts;
  /// Keypoints in the object frame (3–4 points near the extremities).
  std::vector<Eigen::Vector3d> keypoints_in_object;
  /// The centre line: the segment through the object joining its extremities.
  std::array<Eigen::Vector3d, 2> centre_line_in_object{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  /// The grasp: the object's pose in the end-effector frame.
  RigidTransform<double> ee_T_object;

  /// φ̄: the keypoints in the end-effector frame, ee_T_object · keypoints_in_object.
  std::vector<Eigen::Vector3d> keypointsInEe() const {
    std::vector<Eigen::Vector3d> out;
    out.reserve(keypoints_in_object.size());
    for (const auto& k : keypoints_in_object) out.push_back(ee_T_object * k);
    return out;
  }
  std::array<Eigen::Vector3d, 2> centreLineInEe() const {
    return {ee_T_object * centre_line_in_object[0], ee_T_object * centre_line_in_object[1]};
  }
  /// The same object held with another grasp.
  GraspedObject regrasped(const RigidTransform<double>& new_ee_T_object) const {
    GraspedObject o = *this;
    o.ee_T_object = new_ee_T_object;
    return o;
  }

  /// Throws ValueError for a part with a non-positive or non-finite size, a mesh
  /// part, a non-finite keypoint, or an object without parts or keypoints.
  void validate() const {
    KINEGRAD_CHECK(!parts.empty(), ValueError, "GraspedObject '", name, "': no parts");
    KINEGRAD_CHECK(!keypoints_in_object.empty(), ValueError, "GraspedObject '", name, "': no keypoints");
    for (size_t i = 0; i < parts.size(); ++i) {
      const ObjectPart& p = parts[i];
      KINEGRAD_CHECK(p.shape != Visual::Shape::Mesh, ValueError, "GraspedObject '", name, "': part ", i,
                     " is a mesh; objects are made of boxes, cylinders and spheres");
      const int n = p.shape == Visual::Shape::Box ? 3 : p.shape == Visual::Shape::Cylinder ? 2 : 1;
      for (int k = 0; k < n; ++k)
        KINEGRAD_CHECK(std::isfinite(p.size[k]) && p.size[k] > 0, ValueError, "GraspedObject '", name, "': part ", i,
                       " ('", p.name, "') size[", k, "] must be finite and positive, got ", p.size[k]);
    }
    for (size_t i = 0; i < keypoints_in_object.size(); ++i)
      KINEGRAD_CHECK(keypoints_in_object[i].allFinite(), ValueError, "GraspedObject '", name, "': keypoint ", i,
                     " is not finite");
    KINEGRAD_CHECK(ee_T_object.t.allFinite() && ee_T_object.R.allFinite(), ValueError, "GraspedObject '", name,
                   "': ee_T_object is not finite");
  }
};

/// A grasp that holds the object `offset` metres out along the flange axis (ee z),
/// turned by `roll` about it and tilted by `pitch` about the ee x axis.
inline RigidTransform<double> flangeGrasp(double offset = 0.0, double roll = 0.0, double pitch = 0.0) {
  const Eigen::Matrix3d R = rotationAboutAxis(Eigen::Vector3d(0, 0, 1), roll) * rotationAboutAxis(Eigen::Vector3d(1, 0, 0), pitch);
  return RigidTransform<double>(R, Eigen::Vector3d(0, 0, offset));
}

namespace detail {
inline ObjectPart makePart(std::string name, Visual::Shape shape, const Eigen::Vector3d& centre,
                           const Eigen::Vector3d& size, const Eigen::Vector3d& rgb,
                           const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  ObjectPart p;
  p.name = std::move(name);
  p.shape = shape;
  p.object_T_part = RigidTransform<double>(R, centre);
  p.size = size;
  p.rgb = rgb;
  return p;
}
}  // namespace detail

/// A box of full extents `size`, its long axis along object z, from z = 0 to size.z().
/// Keypoints: both ends on the axis and one top corner (so the roll is observable).
inline GraspedObject makeBoxObject(const Eigen::Vector3d& size = Eigen::Vector3d(0.05, 0.05, 0.25),
                                   const Eigen::Vector3d& rgb = Eigen::Vector3d(0.95, 0.25, 0.65)) {
  GraspedObject o;
  o.name = "box";
  o.parts.push_back(detail::makePart("box", Visual::Shape::Box, Eigen::Vector3d(0, 0, 0.5 * size.z()), size, rgb));
  const double m = 0.2 * size.head<2>().minCoeff();
  o.keypoints_in_object = {Eigen::Vector3d(0, 0, size.z() - m), Eigen::Vector3d(0, 0, m),
                           Eigen::Vector3d(0.5 * size.x() - m, 0.5 * size.y() - m, size.z() - m)};
  o.centre_line_in_object = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, size.z())};
  o.validate();
  return o;
}

/// A cylinder (radius, length) along object z from z = 0 to length.
inline GraspedObject makeCylinderObject(double radius = 0.03, double length = 0.25,
                                        const Eigen::Vector3d& rgb = Eigen::Vector3d(0.95, 0.25, 0.65)) {
  GraspedObject o;
  o.name = "cylinder";
  o.parts.push_back(detail::makePart("cylinder", Visual::Shape::Cylinder, Eigen::Vector3d(0, 0, 0.5 * length),
                                     Eigen::Vector3d(radius, length, 0), rgb));
  const double m = 0.3 * radius;
  o.keypoints_in_object = {Eigen::Vector3d(0, 0, length - m), Eigen::Vector3d(0, 0, m),
                           Eigen::Vector3d(radius - m, 0, length - m)};
  o.centre_line_in_object = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, length)};
  o.validate();
  return o;
}

/// A T-shape: a stem along object z (0 … stem_length) and a bar along object x on
/// top of it. Keypoints: the two bar ends and the lower end of the stem. Centre
/// line: the stem axis up to the top of the bar (the T's symmetry axis).
inline GraspedObject makeTObject(double stem_length = 0.22, double bar_length = 0.30, double thickness = 0.05) {
  GraspedObject o;
  o.name = "t_shape";
  const Eigen::Vector3d stem_rgb(0.95, 0.25, 0.65), bar_rgb(0.55, 0.95, 0.20);
  o.parts.push_back(detail::makePart("stem", Visual::Shape::Box, Eigen::Vector3d(0, 0, 0.5 * stem_length),
                                     Eigen::Vector3d(0.8 * thickness, 0.8 * thickness, stem_length), stem_rgb));
  const double bar_z = stem_length + 0.5 * thickness;
  o.parts.push_back(detail::makePart("bar", Visual::Shape::Box, Eigen::Vector3d(0, 0, bar_z),
                                     Eigen::Vector3d(bar_length, thickness, thickness), bar_rgb));
  const double m = 0.5 * thickness;
  o.keypoints_in_object = {Eigen::Vector3d(-(0.5 * bar_length - m), 0, bar_z),
                           Eigen::Vector3d(0.5 * bar_length - m, 0, bar_z), Eigen::Vector3d(0, 0, 2.0 * m)};
  o.centre_line_in_object = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, stem_length + thickness)};
  o.validate();
  return o;
}

/// A mug held by its base: a cylindrical body along object z and a C-shaped
/// handle (three boxes) on its +x side. Keypoints: the top centre, the rim point
/// opposite the handle and the middle of the handle. Centre line: the body axis.
inline GraspedObject makeMugObject(double radius = 0.06, double height = 0.16) {
  GraspedObject o;
  o.name = "mug";
  const Eigen::Vector3d body_rgb(0.95, 0.25, 0.65), handle_rgb(0.55, 0.95, 0.20);
  o.parts.push_back(detail::makePart("body", Visual::Shape::Cylinder, Eigen::Vector3d(0, 0, 0.5 * height),
                                     Eigen::Vector3d(radius, height, 0), body_rgb));
  const double reach = 0.7 * radius, bar = 0.35 * radius;
  const double z_lo = 0.25 * height, z_hi = 0.8 * height;
  o.parts.push_back(detail::makePart("handle_low", Visual::Shape::Box, Eigen::Vector3d(radius + 0.5 * reach - 0.005, 0, z_lo),
                                     Eigen::Vector3d(reach + 0.01, bar, bar), handle_rgb));
  o.parts.push_back(detail::makePart("handle_high", Visual::Shape::Box, Eigen::Vector3d(radius + 0.5 * reach - 0.005, 0, z_hi),
                                     Eigen::Vector3d(reach + 0.01, bar, bar), handle_rgb));
  o.parts.push_back(detail::makePart("handle_grip", Visual::Shape::Box, Eigen::Vector3d(radius + reach, 0, 0.5 * (z_lo + z_hi)),
                                     Eigen::Vector3d(bar, bar, z_hi - z_lo + bar), handle_rgb));
  o.keypoints_in_object = {Eigen::Vector3d(0, 0, height - 0.01), Eigen::Vector3d(-(radius - 0.01), 0, height - 0.01),
                           Eigen::Vector3d(radius + reach, 0, 0.5 * (z_lo + z_hi))};
  o.centre_line_in_object = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, height)};
  o.validate();
  return o;
}

/// "t", "mug", "box" or "cylinder" (LookupError otherwise).
inline GraspedObject makeObject(const std::string& kind) {
  if (kind == "t" || kind == "t_shape") return makeTObject();
  if (kind == "mug") return makeMugObject();
  if (kind == "box") return makeBoxObject();
  if (kind == "cylinder") return makeCylinderObject();
  KINEGRAD_THROW(LookupError, "makeObject: unknown object '", kind, "' (expected t, mug, box or cylinder)");
}

}  // namespace scene
}  // namespace kinegrad
