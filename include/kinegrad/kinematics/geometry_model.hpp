#pragma once
// The geometry model: what a robot looks like, kept beside (not inside) the
// kinematic Model, as Pinocchio keeps its GeometryModel apart from Model.
// Kinematics never reads it; the scene renderer does. The URDF loader
// (io/urdf.hpp) and the built-in robots (robots/) fill one for their Model.
//
// Each Visual names its parent link by index into the kinematic Model's links
// (the Model's order, root first) and is placed by link_T_visual.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {

/// A visual primitive, in double.
struct Visual {
  enum class Shape { Box, Cylinder, Sphere, Mesh };
  int parent_link = -1;  // index into Model::links()
  Shape shape = Shape::Box;
  RigidTransform<double> link_T_visual;
  /// Box: full extents (x, y, z). Cylinder: (radius, length, 0), axis along z.
  /// Sphere: (radius, 0, 0). Mesh: the scale.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Vector4d rgba = Eigen::Vector4d(0.7, 0.7, 0.7, 1.0);
  std::string mesh_filename;  // Mesh only; never opened by kinegrad
  std::string material_name;
};

struct GeometryModel {
  /// Every visual of the robot, each with its parent link.
  std::vector<Visual> visuals;

  /// Adds `visual` on link `parent_link` and returns its index.
  int addVisual(int parent_link, Visual visual) {
    KINEGRAD_CHECK(parent_link >= 0, LookupError, "GeometryModel::addVisual: parent link index ", parent_link,
                   " is negative");
    visual.parent_link = parent_link;
    visuals.push_back(std::move(visual));
    return static_cast<int>(visuals.size()) - 1;
  }
  /// Adds `visual` on the link named `parent_link` of `model`.
  template <class S>
  int addVisual(const Model<S>& model, const std::string& parent_link, Visual visual) {
    return addVisual(model.linkIndex(parent_link), std::move(visual));
  }

  /// The visuals of link `link`, in the order they were added.
  std::vector<Visual> visualsOf(int link) const {
    std::vector<Visual> out;
    for (const Visual& v : visuals)
      if (v.parent_link == link) out.push_back(v);
    return out;
  }
  int numVisuals() const { return static_cast<int>(visuals.size()); }

  /// Throws LookupError unless every visual's parent link is a link of `model`.
  template <class S>
  void checkMatches(const Model<S>& model, const char* who) const {
    for (size_t i = 0; i < visuals.size(); ++i)
      KINEGRAD_CHECK(visuals[i].parent_link >= 0 && visuals[i].parent_link < model.numLinks(), LookupError, who,
                     ": visual ", i, " has parent link ", visuals[i].parent_link, ", model '", model.name(),
                     "' has links [0, ", model.numLinks(), ")");
  }
};

}  // namespace kinegrad
