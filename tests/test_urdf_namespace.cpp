// Issue 14: `using namespace kinegrad;` and then the URDF loader must compile
// (no namespace of ours may be called `urdf`: urdfdom's global ::urdf would
// become ambiguous), and the built-in iiwa14 built in code must equal the one
// loaded from its URDF text.

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_URDF)

#include <string>

#include "kinegrad/io/builtin_robots.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/robots/iiwa14.hpp"

using namespace kinegrad;

TEST_CASE("using namespace kinegrad, then the URDF loader and urdfdom's own ::urdf both resolve", "[urdf]") {
  const Model<double> m = loadUrdfString(robots::iiwa14Urdf(), "iiwa14.urdf");
  CHECK(m.nq() == 7);
  const UrdfModel u = loadUrdfStringWithGeometry(robots::iiwa14Urdf());
  CHECK(u.geometry.numVisuals() == 12);
  CHECK(u.warnings.empty());
  // urdfdom's namespace is still usable unqualified-at-global-scope.
  const urdf::ModelInterfaceSharedPtr raw = urdf::parseURDF(robots::iiwa14Urdf());
  REQUIRE(raw != nullptr);
  CHECK(raw->getName() == "iiwa14");
  CHECK_THROWS_AS(loadUrdf("/nonexistent/robot.urdf"), IoError);
}

TEST_CASE("the iiwa14 built in code equals the one loaded from its URDF to 1e-15", "[urdf]") {
  const UrdfModel u = loadUrdfStringWithGeometry(robots::iiwa14Urdf(), "<builtin iiwa14>");
  const Model<double> code = robots::iiwa14();
  const Model<double>& file = u.model;
  CHECK(code.name() == file.name());
  REQUIRE(code.numLinks() == file.numLinks());
  REQUIRE(code.numJoints() == file.numJoints());
  REQUIRE(code.nq() == file.nq());
  CHECK(code.numFrames() == file.numFrames());
  for (int l = 0; l < code.numLinks(); ++l) {
    CHECK(code.link(l).name == file.link(l).name);
    CHECK(code.link(l).parent_joint == file.link(l).parent_joint);
    CHECK(code.link(l).child_joints == file.link(l).child_joints);
  }
  for (int j = 0; j < code.numJoints(); ++j) {
    const Joint<double>& a = code.joint(j);
    const Joint<double>& b = file.joint(j);
    INFO("joint " << a.name);
    CHECK(a.name == b.name);
    CHECK(a.type == b.type);
    CHECK(a.parent_link == b.parent_link);
    CHECK(a.child_link == b.child_link);
    CHECK((a.parent_T_joint.R - b.parent_T_joint.R).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK((a.parent_T_joint.t - b.parent_T_joint.t).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK((a.axis - b.axis).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK(a.axis_kind == b.axis_kind);
    CHECK(a.origin_rotation_kind == b.origin_rotation_kind);
    CHECK(a.q_index == b.q_index);
    CHECK(a.has_position_limits == b.has_position_limits);
    CHECK(a.lower == b.lower);
    CHECK(a.upper == b.upper);
    CHECK(a.velocity_limit == b.velocity_limit);
    CHECK(a.effort_limit == b.effort_limit);
  }
  const GeometryModel gc = robots::iiwa14Geometry();
  const GeometryModel& gf = u.geometry;
  REQUIRE(gc.numVisuals() == gf.numVisuals());
  for (int i = 0; i < gc.numVisuals(); ++i) {
    const Visual& a = gc.visuals[static_cast<size_t>(i)];
    const Visual& b = gf.visuals[static_cast<size_t>(i)];
    INFO("visual " << i);
    CHECK(a.parent_link == b.parent_link);
    CHECK(a.shape == b.shape);
    CHECK((a.link_T_visual.R - b.link_T_visual.R).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK((a.link_T_visual.t - b.link_T_visual.t).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK(a.size == b.size);
    CHECK(a.rgba == b.rgba);
    CHECK(a.material_name == b.material_name);
    CHECK(a.mesh_filename == b.mesh_filename);
  }
}

#endif  // KINEGRAD_TEST_HAVE_URDF
