#pragma once
// The robot's self-rendering: the depth image of the robot alone (its visuals; no object,
// no table) at joint angles q, as a camera sees it. What the robot knows of its own look,
// with no model of the world: perception::selfCheck uses it to tell keypoints on the
// robot's links from keypoints on the held object (perception does not see scene/, so it
// takes this as a function, perception::SelfRenderer).

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>

#include "kinegrad/data/image.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

/// A function (q, depth) that renders `robot`'s visuals alone at q with `camera` into
/// `depth` (far_plane where no visual is seen). Boxes, cylinders and spheres are drawn;
/// meshes are not (the renderer never opens mesh files), so a robot described by meshes
/// alone renders as empty. `ee_link` is any link of the robot (the scene needs one). The
/// function owns its copies and buffers: call it from one thread at a time. Throws as
/// Scene's constructor does (a geometry that does not match the robot, an unknown link),
/// and ValueError for a non-positive far plane.
inline std::function<void(const Eigen::VectorXd&, DepthImage&)> selfRenderer(const Model<double>& robot,
                                                                          const GeometryModel& geometry,
                                                                          const std::string& ee_link,
                                                                          const PinholeCamera& camera,
                                                                          double far_plane) {
  struct State {
    Scene scene;
    Data<double> data;
    RenderOptions options;
    RenderResult out;
    RenderWorkspace ws;
    State(const Model<double>& r, const GeometryModel& g, const std::string& ee, const PinholeCamera& c)
        : scene(r, g, ee, c), data(scene.robot) {}
  };
  auto st = std::make_shared<State>(robot, geometry, ee_link, camera);
  st->scene.has_object = false;
  st->scene.table.enabled = false;
  st->scene.far_plane = far_plane;
  st->scene.validate();
  st->options.draw_object = false;
  st->options.draw_table = false;
  return [st](const Eigen::VectorXd& q, DepthImage& depth) {
    forwardKinematics(st->scene.robot, st->data, q);
    render(st->scene, st->data, st->options, st->out, st->ws);
    depth = st->out.depth;
  };
}

}  // namespace scene
}  // namespace kinegrad
