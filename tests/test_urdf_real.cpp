// Real-world-style URDFs (tests/support/urdf/real/: UR10-, Panda-, TIAGo-, Kinova+Robotiq-like
// descriptions with meshes, materials, transmissions, gazebo/ros2_control blocks, mimic joints,
// odd number spellings, tabs/newlines inside attribute values, missing origins/axes, joints in
// non-depth-first file order) checked against independent references:
//  - the configuration order, link order and mimic relations recomputed from the XML
//    (TinyXML, tests/support/urdf_reference.hpp) following docs/kinematics.md: depth-first
//    pre-order, siblings in file order;
//  - FK of every link and its world-aligned Jacobian against Orocos KDL (kdl_parser), with the
//    mimic joint values and column folding computed here from the XML, not from kinegrad;
// (The `kinegrad` CLI on these files is tested in test_cli.cpp.)

#include <catch2/catch.hpp>

#include "support/skip.hpp"

#if defined(KINEGRAD_TEST_HAVE_URDF)

#include <cctype>
#include <string>
#include <vector>

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "support/eigen_matchers.hpp"
#include "support/files.hpp"
#include "support/random.hpp"
#include "support/urdf_reference.hpp"

#if defined(KINEGRAD_TEST_HAVE_KDL)
#include <kdl_parser/kdl_parser.hpp>

#include "support/kdl_reference.hpp"
#endif

namespace {

using kgtest::ReferenceJoint;
using kgtest::ReferenceRobot;
using kgtest::realRobotPath;
using kgtest::realRobots;
using kinegrad::Model;

}  // namespace

TEST_CASE("real-world URDFs load with the documented link, joint and configuration order", "[urdf][real]") {
  for (const std::string& file : realRobots()) {
    INFO("robot " << file);
    const std::string path = realRobotPath(file);
    const ReferenceRobot ref = kgtest::referenceRobot(kgtest::readFile(path));
    const Model<double> m = kinegrad::loadUrdf(path);
    CHECK(m.name() == ref.name);
    REQUIRE(m.numLinks() == static_cast<int>(ref.links_dfs.size()));
    REQUIRE(m.numJoints() == static_cast<int>(ref.joints_dfs.size()));
    for (int l = 0; l < m.numLinks(); ++l) CHECK(m.link(l).name == ref.links_dfs[l]);
    for (int j = 0; j < m.numJoints(); ++j) CHECK(m.joint(j).name == ref.joints_dfs[j]);
    REQUIRE(m.nq() == static_cast<int>(ref.coordinates.size()));
    for (int i = 0; i < m.nq(); ++i) CHECK(m.coordinateName(i) == ref.coordinates[i]);
    for (const auto& jt : m.joints()) {
      INFO("joint " << jt.name);
      const ReferenceJoint& r = ref.joints.at(jt.name);
      CHECK(m.link(jt.parent_link).name == r.parent);
      CHECK(m.link(jt.child_link).name == r.child);
      CHECK(kinegrad::toString(jt.type) == r.type);
      CHECK(jt.isMimic() == !r.mimic.empty());
      if (jt.isMimic()) {
        const auto master = ref.master(jt.name);
        CHECK(jt.mimic_of == master.first);
        CHECK(jt.multiplier == master.second);
        CHECK(m.coordinateName(jt.q_index) == master.first);
      }
    }
  }
  // Spot checks of features the files exercise.
  const Model<double> kin = kinegrad::loadUrdf(realRobotPath("kinova_robotiq.urdf"));
  const auto& spin = kin.joint(kin.jointIndex("tool_spin_joint"));  // <axis/> without xyz
  CHECK_THAT(spin.axis, kgtest::isApprox(Eigen::Vector3d::UnitX(), 0.0));
  const auto& knuckle = kin.joint(kin.jointIndex("right_inner_finger_joint"));  // -1 · (q + 1e-3) + 0.5
  CHECK(knuckle.multiplier == -1.0);
  CHECK_THAT(knuckle.offset, Catch::Matchers::WithinAbs(0.499, 1e-15));
  const auto& coupler = kin.joint(kin.jointIndex("robotiq_coupler_joint"));  // origin left out
  CHECK(coupler.parent_T_joint.R == Eigen::Matrix3d::Identity());
  CHECK(coupler.parent_T_joint.t == Eigen::Vector3d::Zero());
  const auto& caster = kin.joint(kin.jointIndex("joint_1"));
  CHECK(caster.effort_limit == 39.0);  // continuous, <limit effort velocity> only
  CHECK(std::isinf(kin.upperLimits()[kin.coordinateIndex("joint_1")]));
  const Model<double> ur = kinegrad::loadUrdf(realRobotPath("ur10_like.urdf"));
  const auto& elbow = ur.joint(ur.jointIndex("elbow_joint"));  // xyz="-0.612<TAB>0<TAB>0"
  CHECK(elbow.parent_T_joint.t == Eigen::Vector3d(-0.612, 0, 0));
  const auto& wrist1 = ur.joint(ur.jointIndex("wrist_1_joint"));  // a newline inside xyz
  CHECK(wrist1.parent_T_joint.t == Eigen::Vector3d(-0.5723, 0, 0.163941));
  // pi/2 to 16 digits is snapped to an exact permutation; to 12 digits (1e-13 off) it is not,
  // so FK stays within 1e-12 of references that never snap (KDL, below).
  const Model<double> baxter = kinegrad::loadUrdf(realRobotPath("baxter_like.urdf"));
  CHECK(baxter.joint(baxter.jointIndex("left_w0")).origin_rotation_kind == kinegrad::RotationKind::SignedPermutation);
  CHECK(baxter.joint(baxter.jointIndex("left_s1")).origin_rotation_kind == kinegrad::RotationKind::General);
  CHECK(baxter.link(0).name == "base");  // declared last
  const kinegrad::UrdfModel tiago_urdf = kinegrad::loadUrdfWithGeometry(realRobotPath("tiago_like.urdf"));
  const Model<double>& tiago = tiago_urdf.model;
  const std::vector<kinegrad::Visual> tiago_base = tiago_urdf.geometry.visualsOf(tiago.findLink("base_link"));
  CHECK(tiago.joint(tiago.jointIndex("caster_front_right_2_joint")).axis == Eigen::Vector3d::UnitX());
  CHECK(tiago_base.size() == 1);
  CHECK(tiago_base[0].rgba == Eigen::Vector4d(1, 1, 1, 1));
  CHECK(tiago_base[0].mesh_filename ==
        "package://tiago_like_description/meshes/base/base.stl");
}

TEST_CASE("URDF text that urdfdom alone would reject but the URDF spec allows", "[urdf][real]") {
  const std::string head = "<?xml version=\"1.0\"?>\n<!-- comment -->\n<robot name=\"r\">";
  const std::string arm =
      "<link name=\"a\"><visual><geometry><box size=\"1\t1\n1\"/></geometry><material name=\"black\"/></visual></link>"
      "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>"
      "<origin xyz=\"\t0.1 0 \r\n 0.2 \" rpy=\" 0\t0.5\t0 \"/><axis xyz=\" 0 0 1\"/>"
      "<limit lower=\" -1.5 \" upper=\"1.5\n\" effort=\"\t10\" velocity=\" 2 \"/>"
      "<dynamics damping=\" 0.1 \"/></joint><link name=\"b\"/>";
  const std::string black = "<material name=\"black\"><color rgba=\"0 0 0 1\"/></material>";
  // Whitespace other than single spaces inside numeric attributes.
  const kinegrad::UrdfModel mu = kinegrad::loadUrdfStringWithGeometry(head + black + arm + "</robot>");
  const Model<double>& m = mu.model;
  REQUIRE(m.nq() == 1);
  CHECK(m.lowerLimits()[0] == -1.5);
  CHECK(m.upperLimits()[0] == 1.5);
  CHECK(m.joint(0).parent_T_joint.t == Eigen::Vector3d(0.1, 0, 0.2));
  CHECK(m.joint(0).velocity_limit == 2.0);
  CHECK(mu.geometry.visualsOf(0).at(0).size == Eigen::Vector3d(1, 1, 1));
  // The same robot-level material defined twice (as xacro-assembled files often do).
  const kinegrad::UrdfModel twice = kinegrad::loadUrdfStringWithGeometry(head + black + black + arm + "</robot>");
  CHECK(twice.geometry.visualsOf(0).at(0).rgba == Eigen::Vector4d(0, 0, 0, 1));
  // ...but two different definitions under one name stay an error.
  const std::string white = "<material name=\"black\"><color rgba=\"1 1 1 1\"/></material>";
  CHECK_THROWS_AS(kinegrad::loadUrdfString(head + black + white + arm + "</robot>"), kinegrad::FileError);
  // A directory is named as such.
  try {
    kinegrad::loadUrdf(std::string(KINEGRAD_SOURCE_DIR));
    FAIL("loading a directory did not throw");
  } catch (const kinegrad::FileError& e) {
    CHECK(std::string(e.what()).find("directory") != std::string::npos);
  }
}

#if defined(KINEGRAD_TEST_HAVE_KDL)
namespace {

/// The same document with the whitespace inside attribute values collapsed to single spaces
/// (urdfdom, which kdl_parser uses, splits numbers on ' ' only) and `<axis/>` spelled out as
/// the URDF default `<axis xyz="1 0 0"/>` (urdfdom would leave it zero).
std::string forKdl(const std::string& xml) {
  std::string out;
  bool in_value = false, pending = false;
  for (size_t i = 0; i < xml.size(); ++i) {
    const char ch = xml[i];
    if (!in_value) {
      out += ch;
      if (ch == '"' && i > 0 && xml[i - 1] == '=') {
        in_value = true;
        pending = false;
      }
      continue;
    }
    if (ch == '"') {
      in_value = false;
      out += ch;
    } else if (std::isspace(static_cast<unsigned char>(ch))) {
      pending = out.back() != '"';
    } else {
      if (pending) out += ' ';
      pending = false;
      out += ch;
    }
  }
  for (size_t p; (p = out.find("<axis/>")) != std::string::npos;) out.replace(p, 7, "<axis xyz=\"1 0 0\"/>");
  return out;
}

}  // namespace

TEST_CASE("real-world URDFs: FK and Jacobians of every link agree with Orocos KDL", "[urdf][real][kdl]") {
  KGTEST_SEEDED_RNG(rng);
  for (const std::string& file : realRobots()) {
    INFO("robot " << file);
    const std::string path = realRobotPath(file);
    const std::string xml = kgtest::readFile(path);
    const ReferenceRobot ref = kgtest::referenceRobot(xml);
    KDL::Tree tree;
    REQUIRE(kdl_parser::treeFromString(forKdl(xml), tree));
    const Model<double> m = kinegrad::loadUrdf(path);
    REQUIRE(static_cast<int>(tree.getNrOfSegments()) == m.numLinks() - 1);
    kinegrad::Data<double> d(m);
    Eigen::VectorXd q;
    // Joint values and column folding from the XML, not from kinegrad.
    auto value_of = [&](const std::string& joint) { return ref.value(joint, q); };
    auto column_of = [&](const std::string& joint) {
      const auto master = ref.master(joint);
      return std::make_pair(ref.coordinate_of.at(master.first), master.second);
    };
    for (int trial = 0; trial < 6; ++trial) {
      q = trial == 0 ? Eigen::VectorXd::Zero(m.nq()) : kgtest::uniformVector(rng, m.nq(), -2.5, 2.5);
      kinegrad::forwardKinematics(m, d, q);
      for (int l = 1; l < m.numLinks(); ++l) {
        INFO("link " << m.link(l).name << ", q = " << q.transpose());
        const kgtest::KdlLinkReference kdl =
            kgtest::kdlLinkReference(tree, ref.root, m.link(l).name, m.nq(), value_of, column_of);
        kgtest::checkLinkAgainstKdl(m, d, l, kdl, 1e-12);
        CHECK_THAT(kinegrad::linkPlacement(m, q, l).t, kgtest::isApprox(d.world_T_link[l].t, 1e-15));
      }
    }
  }
}
#else
TEST_CASE("real-world URDFs: FK and Jacobians of every link agree with Orocos KDL", "[urdf][real][kdl]") {
  KGTEST_SKIP("Orocos KDL or kdl_parser not found at configure time");
}
#endif  // KINEGRAD_TEST_HAVE_KDL


#else

TEST_CASE("real-world URDFs load with the documented link, joint and configuration order", "[urdf][real]") {
  KGTEST_SKIP("urdfdom not found at configure time");
}

#endif  // KINEGRAD_TEST_HAVE_URDF
