// URDF loading (kinegrad::loadUrdf) and the built-in iiwa14. (The `kinegrad` CLI: test_cli.cpp.)

#include <catch2/catch.hpp>

#include "support/skip.hpp"

#if defined(KINEGRAD_TEST_HAVE_URDF)

#include <string>
#include <vector>

#include "kinegrad/io/builtin_robots.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "support/eigen_matchers.hpp"
#include "support/files.hpp"

namespace {

using kinegrad::JointType;
using kinegrad::Model;

/// A small valid robot with a placeholder for one extra joint / replacement text.
std::string robotWith(const std::string& joints, const std::string& extra_links = "") {
  return "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>" + extra_links + joints + "</robot>";
}

const char* kGoodJoint =
    "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>"
    "<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/>"
    "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t i = s.find(from);
  REQUIRE(i != std::string::npos);
  return s.replace(i, from.size(), to);
}

}  // namespace

TEST_CASE("URDF fixtures load with file-order joints, mimic, limits and visuals", "[urdf]") {
  SECTION("planar arm: visuals and materials") {
    const kinegrad::UrdfModel u = kinegrad::loadUrdfWithGeometry(kgtest::urdfFixture("planar2.urdf"));
    const Model<double>& m = u.model;
    CHECK(m.name() == "planar2");
    REQUIRE(m.nq() == 2);
    CHECK(m.numLinks() == 4);
    CHECK(m.coordinateName(0) == "shoulder");
    CHECK(m.coordinateName(1) == "elbow");
    CHECK(m.lowerLimits()[1] == -2.5);
    CHECK(m.upperLimits()[0] == 3.14);
    struct {
      std::vector<kinegrad::Visual> visuals;
    } base{u.geometry.visualsOf(m.linkIndex("base"))};
    REQUIRE(base.visuals.size() == 1);
    CHECK(base.visuals[0].shape == kinegrad::Visual::Shape::Box);
    CHECK_THAT(base.visuals[0].size, kgtest::isApprox(Eigen::Vector3d(0.2, 0.2, 0.1), 0));
    CHECK_THAT(base.visuals[0].rgba, kgtest::isApprox(Eigen::Vector4d(1, 0, 0, 1), 0));  // robot-level material
    CHECK(base.visuals[0].material_name == "red");
    const auto upper = u.geometry.visualsOf(m.linkIndex("upper")).at(0);
    CHECK(upper.shape == kinegrad::Visual::Shape::Cylinder);
    CHECK_THAT(upper.size, kgtest::isApprox(Eigen::Vector3d(0.05, 1.0, 0), 0));
    CHECK_THAT(upper.rgba, kgtest::isApprox(Eigen::Vector4d(0, 0, 1, 1), 0));  // inline material
    CHECK_THAT(upper.link_T_visual.t, kgtest::isApprox(Eigen::Vector3d(0.5, 0, 0), 1e-15));
    CHECK_THAT(upper.link_T_visual.R.col(2), kgtest::isApprox(Eigen::Vector3d(1, 0, 0), 1e-15));
    const auto fore = u.geometry.visualsOf(m.linkIndex("fore")).at(0);
    CHECK(fore.shape == kinegrad::Visual::Shape::Sphere);
    CHECK(fore.size.x() == 0.04);
    // A package:// mesh is recorded, never opened.
    const auto tool = u.geometry.visualsOf(m.linkIndex("tool")).at(0);
    CHECK(tool.shape == kinegrad::Visual::Shape::Mesh);
    CHECK(tool.mesh_filename == "package://nonexistent_pkg/meshes/tool.stl");
    CHECK_THAT(tool.size, kgtest::isApprox(Eigen::Vector3d::Constant(0.001), 1e-18));
    REQUIRE(u.warnings.size() == 1);  // said, not printed
    CHECK(u.warnings[0].find("package://nonexistent_pkg/meshes/tool.stl") != std::string::npos);
  }
  SECTION("tree with a mimic gripper: sibling order is the file order, not alphabetical") {
    const Model<double> m = kinegrad::loadUrdf(kgtest::urdfFixture("tree_gripper.urdf"));
    REQUIRE(m.nq() == 8);
    const std::vector<std::string> expected{"waist", "z_left_shoulder", "left_elbow", "left_wrist_roll",
                                            "a_right_shoulder", "right_elbow", "finger_a_joint", "neck"};
    for (int i = 0; i < m.nq(); ++i) CHECK(m.coordinateName(i) == expected[i]);
    const auto& fb = m.joint(m.jointIndex("finger_b_joint"));
    CHECK(fb.mimic_of == "finger_a_joint");
    CHECK(fb.multiplier == -1.0);
    CHECK(fb.q_index == m.coordinateIndex("finger_a_joint"));
    const auto& kn = m.joint(m.jointIndex("knuckle_joint"));
    CHECK(kn.multiplier == 10.0);
    CHECK(kn.offset == 0.1);
    const auto& wrist = m.joint(m.jointIndex("left_wrist_roll"));
    CHECK(wrist.type == JointType::Continuous);
    CHECK(!wrist.has_position_limits);
    CHECK(std::isinf(m.lowerLimits()[3]));
    CHECK(m.joint(m.jointIndex("right_palm")).q_index == -1);
    // Continuous joints are not clamped.
    kinegrad::Data<double> d(m);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(8);
    q[3] = 10.0;
    kinegrad::forwardKinematics(m, d, q);
    CHECK(d.joint_value[m.jointIndex("left_wrist_roll")] == 10.0);
  }
  SECTION("oblique axes are normalised; a mimic of a mimic composes to the master") {
    const Model<double> m = kinegrad::loadUrdf(kgtest::urdfFixture("oblique_prismatic.urdf"));
    REQUIRE(m.nq() == 3);
    CHECK_THAT(m.joint(0).axis, kgtest::isApprox(Eigen::Vector3d(1, 2, 2) / 3.0, 1e-15));
    CHECK_THAT(m.joint(1).axis, kgtest::isApprox(Eigen::Vector3d(0, -0.6, 0.8), 1e-15));
    CHECK(m.joint(1).type == JointType::Prismatic);
    const auto& j5 = m.joint(m.jointIndex("j5"));
    CHECK(j5.mimic_of == "j3");  // j5 = -2 (0.5 j3 + 0.2) + 0.1
    CHECK(j5.multiplier == Approx(-1.0));
    CHECK(j5.offset == Approx(-0.3));
    CHECK(j5.axis_kind == kinegrad::AxisKind::Z);
  }
}

TEST_CASE("the built-in iiwa14 matches data/robots/iiwa14.urdf and its public parameters", "[urdf]") {
  CHECK(kinegrad::robots::iiwa14Urdf() == kgtest::readFile(kgtest::sourcePath("data/robots/iiwa14.urdf")));
  const Model<double> m = kinegrad::robots::iiwa14();
  CHECK(m.name() == "iiwa14");
  REQUIRE(m.nq() == 7);
  CHECK(m.numLinks() == 9);
  CHECK(m.link(0).name == "iiwa_link_0");
  const int ee = m.linkIndex("iiwa_link_ee");
  const double deg = kinegrad::kPi / 180;
  const double limits[] = {170, 120, 170, 120, 170, 120, 175};
  for (int i = 0; i < 7; ++i) {
    CHECK(m.coordinateName(i) == "iiwa_joint_" + std::to_string(i + 1));
    CHECK(m.upperLimits()[i] == Approx(limits[i] * deg).epsilon(1e-15));
    CHECK(m.lowerLimits()[i] == -m.upperLimits()[i]);
  }
  kinegrad::Data<double> d(m);
  kinegrad::forwardKinematics(m, d, Eigen::VectorXd::Zero(7));
  const double heights[] = {0, 0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261, 1.306};
  for (int l = 0; l < 9; ++l) CHECK_THAT(d.world_T_link[l].t, kgtest::isApprox(Eigen::Vector3d(0, 0, heights[l]), 1e-14));
  CHECK(d.world_T_link[ee].R.isIdentity(1e-14));
  // Every link has a visual with its own colour.
  std::vector<Eigen::Vector4d> colours;
  const kinegrad::GeometryModel g = kinegrad::robots::iiwa14Geometry();
  for (int li = 0; li < m.numLinks(); ++li) {
    const std::vector<kinegrad::Visual> visuals = g.visualsOf(li);
    REQUIRE(!visuals.empty());
    for (const auto& c : colours) CHECK((c - visuals[0].rgba).norm() > 0.05);
    colours.push_back(visuals[0].rgba);
  }
}

TEST_CASE("bad URDF input raises FileError naming the file and the problem", "[urdf]") {
  struct Case {
    const char* what;
    std::string xml;
    std::vector<std::string> words;
  };
  const std::string good = robotWith(kGoodJoint);
  CHECK_NOTHROW(kinegrad::loadUrdfString(good));
  {
    // The URDF specification defaults absent lower/upper attributes to 0 (urdfdom agrees).
    const auto m = kinegrad::loadUrdfString(
        replaced(replaced(good, "revolute", "prismatic"), "lower=\"-1\" upper=\"1\" ", ""));
    REQUIRE(m.nq() == 1);
    CHECK(m.lowerLimits()[0] == 0.0);
    CHECK(m.upperLimits()[0] == 0.0);
  }
  const std::vector<Case> cases{
      {"empty", "", {"empty"}},
      {"blank", "  \n ", {"empty"}},
      {"not XML", "this is not xml { \"a\": 1 }", {"not XML", "has no element"}},
      {"truncated XML", "<robot name=\"r\"><link name=\"a\">", {"not valid XML"}},
      {"wrong root", "<model name=\"r\"/>", {"<model>", "expected <robot>"}},
      {"no robot name", "<robot><link name=\"a\"/></robot>", {"no name"}},
      {"no links", "<robot name=\"r\"></robot>", {"no <link>"}},
      {"unknown joint type", replaced(good, "revolute", "hinge"), {"unknown type 'hinge'"}},
      {"floating joint", replaced(good, "revolute", "floating"), {"'floating'", "not support"}},
      {"planar joint", replaced(good, "revolute", "planar"), {"'planar'", "not support"}},
      {"missing child link", replaced(good, "child link=\"b\"", "child link=\"nope\""), {"missing child link 'nope'"}},
      {"missing parent link", replaced(good, "parent link=\"a\"", "parent link=\"x\""), {"missing parent link 'x'"}},
      {"duplicate link", robotWith(kGoodJoint, "<link name=\"a\"/>"), {"duplicate link 'a'"}},
      {"duplicate joint", robotWith(std::string(kGoodJoint) + kGoodJoint), {"duplicate joint 'j'"}},
      {"two parents",
       robotWith(std::string(kGoodJoint) + replaced(replaced(kGoodJoint, "name=\"j\"", "name=\"k\""), "link=\"a\"",
                                                   "link=\"c\""),
                 "<link name=\"c\"/>"),
       {"two parents", "'b'"}},
      {"several roots", robotWith(kGoodJoint, "<link name=\"c\"/><link name=\"d\"/>"), {"3 root links", "'c'"}},
      {"cycle",
       robotWith(std::string(kGoodJoint) +
                 "<joint name=\"k\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint>"),
       {"cycle"}},
      {"NaN", replaced(good, "0 0 0.1", "0 nan 0.1"), {"not finite", "xyz"}},
      {"inf", replaced(good, "lower=\"-1\"", "lower=\"-inf\""), {"not finite", "lower"}},
      {"overflow", replaced(good, "0 0 0.1", "0 0 1e999"), {"out of the range"}},
      {"trailing garbage", replaced(good, "0 0 0.1", "0 0 0.1abc"), {"'0.1abc' is not a number"}},
      {"wrong count", replaced(good, "0 0 0.1", "0 0.1"), {"expected 3 numbers, got 2"}},
      {"xacro ${}", replaced(good, "0 0 0.1", "0 0 ${length}"), {"xacro", "${length}"}},
      {"xacro $()", replaced(good, "0 0 0.1", "$(arg x) 0 0"), {"xacro"}},
      {"xacro element",
       "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\"><xacro:macro name=\"m\"/><link name=\"a\"/></robot>",
       {"xacro:macro"}},
      {"zero axis", replaced(good, "axis xyz=\"0 0 1\"", "axis xyz=\"0 0 0\""), {"zero axis"}},
      {"mimic of a missing joint", replaced(good, "</joint>", "<mimic joint=\"ghost\"/></joint>"), {"missing joint 'ghost'"}},
      {"mimic cycle",
       robotWith(replaced(kGoodJoint, "</joint>", "<mimic joint=\"k\"/></joint>") +
                     "<joint name=\"k\" type=\"continuous\"><parent link=\"b\"/><child link=\"c\"/>"
                     "<mimic joint=\"j\"/></joint>",
                 "<link name=\"c\"/>"),
       {"cycle"}},
      {"revolute without limit",
       replaced(good, "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>", ""), {"no position limits"}},
      {"lower > upper", replaced(good, "lower=\"-1\"", "lower=\"2\""), {"lower limit 2 > upper limit 1"}},
      {"unknown geometry", robotWith(kGoodJoint, "<link name=\"c\"><visual><geometry><cone/></geometry></visual></link>"),
       {"unknown geometry <cone>"}},
  };
  for (const Case& c : cases) {
    INFO("case: " << c.what);
    try {
      kinegrad::loadUrdfString(c.xml, "case.urdf");
      FAIL("no exception");
    } catch (const kinegrad::FileError& e) {
      const std::string msg = e.what();
      INFO("message: " << msg);
      CHECK(msg.rfind("case.urdf", 0) == 0);
      for (const auto& w : c.words) CHECK(msg.find(w) != std::string::npos);
      CHECK(msg.find('\n') == std::string::npos);
    }
  }
  CHECK_THROWS_WITH(kinegrad::loadUrdf("/nonexistent/robot.urdf"),
                    Catch::StartsWith("/nonexistent/robot.urdf") && Catch::Contains("cannot open"));
  CHECK_THROWS_AS(kinegrad::loadUrdf("/nonexistent/robot.urdf"), kinegrad::Error);
}

#else

TEST_CASE("URDF fixtures load with file-order joints, mimic, limits and visuals", "[urdf]") {
  KGTEST_SKIP("urdfdom not found at configure time");
}

#endif  // KINEGRAD_TEST_HAVE_URDF
