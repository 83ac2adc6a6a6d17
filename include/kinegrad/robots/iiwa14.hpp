#pragma once
// The KUKA LBR iiwa 14 R820, built in code (Eigen only, no URDF parser): its
// kinematic Model and its GeometryModel (primitive visuals, one distinct colour
// per link). It is the robot of data/robots/iiwa14.urdf (io/builtin_robots.hpp
// holds that text); a test checks that both give the same model and visuals to
// 1e-15.
//
// Links iiwa_link_0 (root, world frame) to iiwa_link_7 and the flange frame
// iiwa_link_ee; seven revolute joints iiwa_joint_1..7 about their local z axes
// (public kinematic parameters: joint offsets 0.1575, 0.2025, 0.2045, 0.2155,
// 0.1845, 0.2155, 0.081 m, media flange 0.045 m; limits ±170, 120, 170, 120,
// 170, 120, 175 degrees).

#include <Eigen/Core>
#include <string>

#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace robots {

/// The iiwa14's kinematic model (7 coordinates, end-effector link "iiwa_link_ee").
inline Model<double> iiwa14() {
  const double h = kPi / 2;
  struct J {
    double x, y, z, roll, pitch, yaw, limit, effort, velocity;
  };
  // Joint i connects iiwa_link_{i-1} to iiwa_link_i; position limits ±limit (rad),
  // written as in the URDF so both give bit-identical models.
  const double l170 = 2.9670597283903604, l120 = 2.0943951023931953, l175 = 3.0543261909900767;
  const J joints[7] = {{0, 0, 0.1575, 0, 0, 0, l170, 320, 1.4835298641951802},
                       {0, 0, 0.2025, h, 0, kPi, l120, 320, 1.4835298641951802},
                       {0, 0.2045, 0, h, 0, kPi, l170, 176, 1.7453292519943295},
                       {0, 0, 0.2155, h, 0, 0, l120, 176, 1.3089969389957472},
                       {0, 0.1845, 0, -h, kPi, 0, l170, 110, 2.2689280275926285},
                       {0, 0, 0.2155, h, 0, 0, l120, 40, 2.356194490192345},
                       {0, 0.081, 0, -h, kPi, 0, l175, 40, 2.356194490192345}};
  ModelBuilder<double> b("iiwa14", "<builtin iiwa14>");
  for (int i = 0; i <= 7; ++i) b.addLink("iiwa_link_" + std::to_string(i));
  b.addLink("iiwa_link_ee");
  for (int i = 0; i < 7; ++i) {
    const J& j = joints[i];
    JointSpec<double> s;
    s.name = "iiwa_joint_" + std::to_string(i + 1);
    s.type = JointType::Revolute;
    s.parent = "iiwa_link_" + std::to_string(i);
    s.child = "iiwa_link_" + std::to_string(i + 1);
    s.parent_T_joint =
        RigidTransform<double>::fromXyzRpy(Eigen::Vector3d(j.x, j.y, j.z), Eigen::Vector3d(j.roll, j.pitch, j.yaw));
    s.axis = Eigen::Vector3d::UnitZ();
    s.has_position_limits = true;
    s.lower = -j.limit;
    s.upper = j.limit;
    s.effort_limit = j.effort;
    s.velocity_limit = j.velocity;
    b.addJoint(s);
  }
  JointSpec<double> ee;
  ee.name = "iiwa_joint_ee";
  ee.type = JointType::Fixed;
  ee.parent = "iiwa_link_7";
  ee.child = "iiwa_link_ee";
  ee.parent_T_joint = RigidTransform<double>::fromTranslation(Eigen::Vector3d(0, 0, 0.045));
  b.addJoint(ee);
  return b.build();
}

/// The iiwa14's visuals, for the Model returned by iiwa14().
inline GeometryModel iiwa14Geometry() {
  const Model<double> model = iiwa14();
  const double h = kPi / 2;
  // Colours as a URDF parser stores them (urdfdom keeps rgba in float), so the
  // two iiwa14s render bit-identical images.
  auto rgba = [](float r, float g, float b) { return Eigen::Vector4f(r, g, b, 1.0f).cast<double>().eval(); };
  const Eigen::Vector4d black = rgba(0.15f, 0.15f, 0.15f), orange = rgba(1.0f, 0.42f, 0.04f),
                        grey = rgba(0.62f, 0.62f, 0.64f), red = rgba(0.85f, 0.12f, 0.10f),
                        green = rgba(0.15f, 0.70f, 0.25f), blue = rgba(0.12f, 0.35f, 0.85f),
                        yellow = rgba(0.95f, 0.85f, 0.15f), purple = rgba(0.55f, 0.25f, 0.75f),
                        cyan = rgba(0.10f, 0.80f, 0.85f);
  GeometryModel g;
  auto add = [&](const char* link, Visual::Shape shape, const Eigen::Vector3d& xyz, double roll,
                 const Eigen::Vector3d& size, const Eigen::Vector4d& rgba, const char* material) {
    Visual v;
    v.shape = shape;
    v.link_T_visual = RigidTransform<double>::fromXyzRpy(xyz, Eigen::Vector3d(roll, 0, 0));
    v.size = size;
    v.rgba = rgba;
    v.material_name = material;
    g.addVisual(model, link, v);
  };
  using S = Visual::Shape;
  using V = Eigen::Vector3d;
  add("iiwa_link_0", S::Cylinder, V(0, 0, 0.07875), 0, V(0.11, 0.1575, 0), black, "iiwa_base_black");
  add("iiwa_link_1", S::Cylinder, V(0, 0, 0.10125), 0, V(0.075, 0.2025, 0), orange, "iiwa_orange");
  add("iiwa_link_1", S::Sphere, V(0, 0, 0.2025), 0, V(0.08, 0, 0), orange, "iiwa_orange");
  add("iiwa_link_2", S::Cylinder, V(0, 0.10225, 0), h, V(0.07, 0.2045, 0), grey, "iiwa_grey");
  add("iiwa_link_3", S::Cylinder, V(0, 0, 0.10775), 0, V(0.07, 0.2155, 0), red, "iiwa_red");
  add("iiwa_link_3", S::Sphere, V(0, 0, 0.2155), 0, V(0.075, 0, 0), red, "iiwa_red");
  add("iiwa_link_4", S::Cylinder, V(0, 0.09225, 0), h, V(0.065, 0.1845, 0), green, "iiwa_green");
  add("iiwa_link_5", S::Cylinder, V(0, 0, 0.10775), 0, V(0.06, 0.2155, 0), blue, "iiwa_blue");
  add("iiwa_link_5", S::Sphere, V(0, 0, 0.2155), 0, V(0.065, 0, 0), blue, "iiwa_blue");
  add("iiwa_link_6", S::Box, V(0, 0.0405, 0), h, V(0.11, 0.11, 0.081), yellow, "iiwa_yellow");
  add("iiwa_link_7", S::Cylinder, V(0, 0, 0.0225), 0, V(0.045, 0.045, 0), purple, "iiwa_purple");
  add("iiwa_link_ee", S::Sphere, V(0, 0, 0), 0, V(0.02, 0, 0), cyan, "iiwa_cyan");
  return g;
}

}  // namespace robots
}  // namespace kinegrad
