// Real-world-style URDFs (tests/support/urdf/real/: UR10-, Panda-, TIAGo-, Kinova+Robotiq-like
// descriptions with meshes, materials, transmissions, gazebo/ros2_control blocks, mimic joints,
// odd number spellings, tabs/newlines inside attribute values, missing origins/axes, joints in
// non-depth-first file order) checked against independent references:
//  - the configuration order, link order and mimic relations recomputed here from the XML
//    (TinyXML) following docs/kinematics.md: depth-first pre-order, siblings in file order;
//  - FK of every link and its world-aligned Jacobian against Orocos KDL (kdl_parser), with the
//    mimic joint values and column folding computed here from the XML, not from kinegrad;
//  - the `kinegrad` CLI (info --json, fk, jacobian for every link) against the library, exactly;
//  - the CLI's argument handling (number spellings, counts, files that are not URDFs).

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_URDF)

#include <sys/stat.h>
#include <sys/wait.h>
#include <tinyxml.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "support/eigen_matchers.hpp"
#include "support/random.hpp"

#if defined(KINEGRAD_TEST_HAVE_KDL)
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

#if defined(KINEGRAD_TEST_HAVE_IO)
#include <nlohmann/json.hpp>
#endif

namespace {

using kinegrad::Model;

const std::vector<std::string>& realRobots() {
  static const std::vector<std::string> names{"ur10_like.urdf", "panda_like.urdf", "tiago_like.urdf",
                                              "kinova_robotiq.urdf", "baxter_like.urdf"};
  return names;
}

std::string realPath(const std::string& name) {
  return std::string(KINEGRAD_SOURCE_DIR) + "/tests/support/urdf/real/" + name;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The kinematic tree as the URDF describes it, read here with TinyXML (independent of kinegrad).
struct RefJoint {
  std::string name, type, parent, child, mimic;
  double multiplier = 1.0, offset = 0.0;
};
struct RefRobot {
  std::string name, root;
  std::map<std::string, RefJoint> joints;
  std::vector<std::string> links_dfs, joints_dfs, coordinates;
  std::map<std::string, int> coordinate_of;

  bool moving(const std::string& j) const { return joints.at(j).type != "fixed"; }
  /// The independent joint a joint follows and d(value)/d(q_master), composing mimic chains.
  std::pair<std::string, double> master(const std::string& j) const {
    const RefJoint& r = joints.at(j);
    if (r.mimic.empty()) return {j, 1.0};
    const auto m = master(r.mimic);
    return {m.first, r.multiplier * m.second};
  }
  double value(const std::string& j, const Eigen::VectorXd& q) const {
    const RefJoint& r = joints.at(j);
    if (!moving(j)) return 0.0;
    if (r.mimic.empty()) return q[coordinate_of.at(j)];
    return r.multiplier * value(r.mimic, q) + r.offset;
  }
};

RefRobot referenceTree(const std::string& xml) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  REQUIRE(!doc.Error());
  const TiXmlElement* robot = doc.RootElement();
  RefRobot out;
  out.name = robot->Attribute("name");
  std::vector<std::string> links;
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    links.push_back(l->Attribute("name"));
  std::map<std::string, std::vector<std::string>> children;  // link -> joints, file order
  std::map<std::string, bool> has_parent;
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    RefJoint r;
    r.name = j->Attribute("name");
    r.type = j->Attribute("type");
    r.parent = j->FirstChildElement("parent")->Attribute("link");
    r.child = j->FirstChildElement("child")->Attribute("link");
    if (const TiXmlElement* m = j->FirstChildElement("mimic")) {
      r.mimic = m->Attribute("joint");
      if (m->Attribute("multiplier")) r.multiplier = std::stod(m->Attribute("multiplier"));
      if (m->Attribute("offset")) r.offset = std::stod(m->Attribute("offset"));
    }
    children[r.parent].push_back(r.name);
    has_parent[r.child] = true;
    out.joints[r.name] = r;
  }
  for (const auto& l : links)
    if (!has_parent.count(l)) out.root = l;
  std::function<void(const std::string&)> visit = [&](const std::string& link) {
    out.links_dfs.push_back(link);
    for (const auto& jn : children[link]) {
      out.joints_dfs.push_back(jn);
      visit(out.joints.at(jn).child);
    }
  };
  visit(out.root);
  for (const auto& jn : out.joints_dfs) {
    if (out.moving(jn) && out.joints.at(jn).mimic.empty()) {
      out.coordinate_of[jn] = static_cast<int>(out.coordinates.size());
      out.coordinates.push_back(jn);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("real-world URDFs load with the documented link, joint and configuration order", "[urdf][real]") {
  for (const std::string& file : realRobots()) {
    INFO("robot " << file);
    const std::string path = realPath(file);
    const RefRobot ref = referenceTree(slurp(path));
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
      const RefJoint& r = ref.joints.at(jt.name);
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
  const Model<double> kin = kinegrad::loadUrdf(realPath("kinova_robotiq.urdf"));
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
  const Model<double> ur = kinegrad::loadUrdf(realPath("ur10_like.urdf"));
  const auto& elbow = ur.joint(ur.jointIndex("elbow_joint"));  // xyz="-0.612<TAB>0<TAB>0"
  CHECK(elbow.parent_T_joint.t == Eigen::Vector3d(-0.612, 0, 0));
  const auto& wrist1 = ur.joint(ur.jointIndex("wrist_1_joint"));  // a newline inside xyz
  CHECK(wrist1.parent_T_joint.t == Eigen::Vector3d(-0.5723, 0, 0.163941));
  // pi/2 to 16 digits is snapped to an exact permutation; to 12 digits (1e-13 off) it is not,
  // so FK stays within 1e-12 of references that never snap (KDL, below).
  const Model<double> baxter = kinegrad::loadUrdf(realPath("baxter_like.urdf"));
  CHECK(baxter.joint(baxter.jointIndex("left_w0")).origin_rotation_kind == kinegrad::RotationKind::SignedPermutation);
  CHECK(baxter.joint(baxter.jointIndex("left_s1")).origin_rotation_kind == kinegrad::RotationKind::General);
  CHECK(baxter.link(0).name == "base");  // declared last
  const kinegrad::UrdfModel tiago_urdf = kinegrad::loadUrdfWithGeometry(realPath("tiago_like.urdf"));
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
    const std::string path = realPath(file);
    const std::string xml = slurp(path);
    const RefRobot ref = referenceTree(xml);
    KDL::Tree tree;
    REQUIRE(kdl_parser::treeFromString(forKdl(xml), tree));
    const Model<double> m = kinegrad::loadUrdf(path);
    REQUIRE(static_cast<int>(tree.getNrOfSegments()) == m.numLinks() - 1);
    kinegrad::Data<double> d(m);
    for (int trial = 0; trial < 6; ++trial) {
      const Eigen::VectorXd q =
          trial == 0 ? Eigen::VectorXd::Zero(m.nq()) : kgtest::uniformVector(rng, m.nq(), -2.5, 2.5);
      kinegrad::forwardKinematics(m, d, q);
      for (int l = 1; l < m.numLinks(); ++l) {
        INFO("link " << m.link(l).name << ", q = " << q.transpose());
        KDL::Chain chain;
        REQUIRE(tree.getChain(ref.root, m.link(l).name, chain));
        KDL::JntArray qk(chain.getNrOfJoints());
        Eigen::MatrixXd fold = Eigen::MatrixXd::Zero(chain.getNrOfJoints(), m.nq());  // KDL column -> q
        for (unsigned s = 0, c = 0; s < chain.getNrOfSegments(); ++s) {
          const KDL::Joint& kj = chain.getSegment(s).getJoint();
          if (kj.getType() == KDL::Joint::None) continue;
          qk(c) = ref.value(kj.getName(), q);
          const auto master = ref.master(kj.getName());
          fold(c, ref.coordinate_of.at(master.first)) += master.second;
          ++c;
        }
        KDL::Frame F;
        REQUIRE(KDL::ChainFkSolverPos_recursive(chain).JntToCart(qk, F) >= 0);
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = F.M(r, c);
        CHECK_THAT(d.world_T_link[l].t, kgtest::isApprox(Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z()), 1e-12));
        CHECK_THAT(d.world_T_link[l].R, kgtest::isApprox(R, 1e-12));
        KDL::Jacobian Jk(chain.getNrOfJoints());
        REQUIRE(KDL::ChainJntToJacSolver(chain).JntToJac(qk, Jk) >= 0);
        const Eigen::MatrixXd expected = Jk.data * fold;
        CHECK_THAT(kinegrad::linkJacobian(m, d, l), kgtest::isApprox(expected, 1e-12));
        CHECK_THAT(kinegrad::linkPlacement(m, q, l).t, kgtest::isApprox(d.world_T_link[l].t, 1e-15));
      }
    }
  }
}
#endif  // KINEGRAD_TEST_HAVE_KDL

#if defined(KINEGRAD_TEST_HAVE_IO)
namespace {

struct CliRun {
  int code = -1;
  std::string out, err;
};

std::string cliBinary() { return std::string(KINEGRAD_BINARY_DIR) + "/tools/kinegrad"; }

CliRun runKinegrad(const std::string& args) {
  static int counter = 0;
  const std::string base = std::string(KINEGRAD_BINARY_DIR) + "/test_cli_real_" + std::to_string(++counter);
  const std::string cmd = cliBinary() + " " + args + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

/// `sep`-separated values with round-trip precision.
std::string joined(const Eigen::VectorXd& q, const std::string& sep) {
  std::string s;
  char buf[64];
  for (int i = 0; i < q.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", q[i]);
    s += (i ? sep : "") + std::string(buf);
  }
  return s;
}

}  // namespace

TEST_CASE("kinegrad info/fk/jacobian on real-world URDFs match the library exactly", "[urdf][real][cli]") {
  if (!std::ifstream(cliBinary()).good()) {
    WARN("kinegrad binary not found at " << cliBinary() << ": skipping CLI tests");
    return;
  }
  KGTEST_SEEDED_RNG(rng);
  int variant = 0;
  for (const std::string& file : realRobots()) {
    INFO("robot " << file);
    const std::string path = realPath(file);
    const RefRobot ref = referenceTree(slurp(path));
    const Model<double> m = kinegrad::loadUrdf(path);

    const CliRun info = runKinegrad("info " + path + " --json");
    REQUIRE(info.code == 0);
    CHECK(info.err.empty());
    const auto ji = nlohmann::json::parse(info.out);
    CHECK(ji["name"] == ref.name);
    CHECK(ji["root"] == ref.root);
    CHECK(ji["nq"] == m.nq());
    REQUIRE(ji["joints"].size() == ref.coordinates.size());
    for (size_t i = 0; i < ref.coordinates.size(); ++i) {
      const auto& e = ji["joints"][i];
      CHECK(e["name"] == ref.coordinates[i]);
      CHECK(e["type"] == ref.joints.at(ref.coordinates[i]).type);
      if (e["type"] == "continuous") {
        CHECK(e["lower"].is_null());
        CHECK(e["upper"].is_null());
      } else {
        CHECK(e["lower"].get<double>() == m.lowerLimits()[static_cast<int>(i)]);
        CHECK(e["upper"].get<double>() == m.upperLimits()[static_cast<int>(i)]);
      }
    }
    REQUIRE(ji["links"].size() == ref.links_dfs.size());
    for (size_t l = 0; l < ref.links_dfs.size(); ++l) CHECK(ji["links"][l] == ref.links_dfs[l]);
    REQUIRE(ji["all_joints"].size() == ref.joints_dfs.size());
    size_t mimics = 0;
    for (size_t j = 0; j < ref.joints_dfs.size(); ++j) {
      const auto& e = ji["all_joints"][j];
      const RefJoint& r = ref.joints.at(ref.joints_dfs[j]);
      CHECK(e["name"] == r.name);
      CHECK(e["parent"] == r.parent);
      CHECK(e["child"] == r.child);
      CHECK(ji["tree"][r.child]["parent"] == r.parent);
      CHECK(ji["tree"][r.child]["parent_joint"] == r.name);
      if (r.mimic.empty()) {
        CHECK(e["mimic"].is_null());
        if (r.type == "fixed") CHECK(e["coordinate"].is_null());
        else CHECK(e["coordinate"] == ref.coordinate_of.at(r.name));
      } else {
        ++mimics;
        const auto master = ref.master(r.name);
        CHECK(e["mimic"]["joint"] == master.first);
        CHECK(e["mimic"]["multiplier"].get<double>() == master.second);
        CHECK(e["coordinate"] == ref.coordinate_of.at(master.first));
      }
    }
    CHECK(ji["mimic"].size() == mimics);
    CHECK(ji["tree"][ref.root]["parent"].is_null());

    kinegrad::Data<double> d(m);
    const Eigen::VectorXd q = kgtest::uniformVector(rng, m.nq(), -2.0, 2.0);
    kinegrad::forwardKinematics(m, d, q);
    // Alternate spellings of --q: "--q=a,b", "--q 'a, b'" (spaces after commas).
    const std::string q_arg = (variant++ % 2 == 0) ? "--q=" + joined(q, ",") : "--q '" + joined(q, ", ") + "'";
    const CliRun fk = runKinegrad("fk " + path + " " + q_arg);
    REQUIRE(fk.code == 0);
    CHECK(fk.err.empty());
    const auto jf = nlohmann::json::parse(fk.out);
    REQUIRE(jf["links"].size() == static_cast<size_t>(m.numLinks()));
    size_t l = 0;
    for (auto it = jf["links"].begin(); it != jf["links"].end(); ++it, ++l) {
      INFO("link " << it.key());
      const int li = m.findLink(it.key());
      REQUIRE(li >= 0);
      for (int r = 0; r < 3; ++r) {
        CHECK((*it)["position"][r].get<double>() == d.world_T_link[li].t[r]);  // round-trip precision
        for (int c = 0; c < 3; ++c) CHECK((*it)["rotation"][r][c].get<double>() == d.world_T_link[li].R(r, c));
      }
    }
    // nlohmann::json (unordered) reorders keys; the printed order must be model order.
    size_t pos = 0;
    for (const auto& name : ref.links_dfs) {
      const size_t at = fk.out.find("\"" + name + "\": {", pos);
      CHECK(at != std::string::npos);
      if (at != std::string::npos) pos = at;
    }
    for (int li = 0; li < m.numLinks(); ++li) {
      INFO("jacobian of link " << m.link(li).name);
      const CliRun jac = runKinegrad("jacobian " + path + " --frame " + m.link(li).name + " --q " + joined(q, ","));
      REQUIRE(jac.code == 0);
      const auto jj = nlohmann::json::parse(jac.out);
      CHECK(jj["frame"] == m.link(li).name);
      const kinegrad::Matrix6X<double> J = kinegrad::linkJacobian(m, d, li);
      REQUIRE(jj["jacobian"].size() == 6);
      for (int r = 0; r < 6; ++r) {
        REQUIRE(jj["jacobian"][r].size() == static_cast<size_t>(m.nq()));
        for (int c = 0; c < m.nq(); ++c) CHECK(jj["jacobian"][r][c].get<double>() == J(r, c));
      }
    }
  }
}

TEST_CASE("kinegrad argument handling: number spellings, counts, files that are not URDFs", "[urdf][real][cli]") {
  if (!std::ifstream(cliBinary()).good()) {
    WARN("kinegrad binary not found at " << cliBinary() << ": skipping CLI tests");
    return;
  }
  const std::string panda = realPath("panda_like.urdf");
  const Model<double> m = kinegrad::loadUrdf(panda);
  REQUIRE(m.nq() == 8);
  // Number spellings and separators: all the same configuration.
  Eigen::VectorXd q(8);
  q << -0.5, 1e-3, 0.5, -2.5, 0.0, 0.25, -1.25e-1, 0.02;
  kinegrad::Data<double> d(m);
  kinegrad::forwardKinematics(m, d, q);
  const std::string hand = std::to_string(m.findLink("panda_hand"));
  for (const std::string& q_arg :
       {std::string("--q -0.5,1e-3,+.5,-2.5,-0,0.25,-1.25E-1,2e-2"), std::string("--q=-.5,1E-3,0.5,-2.50,0,+0.25,-0.125,0.02"),
        std::string("--q ' -0.5 , 0.001,\t0.5, -2.5, 0, 0.25, -0.125, 0.02 '"),
        std::string("--q '-0.5 0.001 0.5 -2.5 0 0.25 -0.125 0.02'"),
        std::string("--q -0.5 0.001 0.5 -2.5 0 0.25 -0.125 0.02")}) {
    INFO("kinegrad fk ... " << q_arg);
    const CliRun r = runKinegrad("fk " + panda + " " + q_arg);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    const auto j = nlohmann::json::parse(r.out);
    const auto& e = j["links"]["panda_hand"];
    for (int k = 0; k < 3; ++k) CHECK(e["position"][k].get<double>() == d.world_T_link[std::stoi(hand)].t[k]);
  }
  {
    const CliRun r = runKinegrad("jacobian " + panda + " --q -0.5,1e-3,0.5,-2.5,0,0.25,-0.125,0.02 --frame panda_leftfinger");
    REQUIRE(r.code == 0);
    const auto jj = nlohmann::json::parse(r.out);
    const kinegrad::Matrix6X<double> J = kinegrad::linkJacobian(m, d, m.findLink("panda_leftfinger"));
    for (int row = 0; row < 6; ++row)
      for (int c = 0; c < 8; ++c) CHECK(jj["jacobian"][row][c].get<double>() == J(row, c));
  }

  const std::string dir = std::string(KINEGRAD_BINARY_DIR);
  const std::string empty = dir + "/test_cli_real_empty.urdf";
  { std::ofstream(empty).flush(); }
  struct Case {
    std::string args;
    int code;
    std::string word;
  };
  const std::vector<Case> cases{
      {"fk " + panda + " --q 1,2,3", 2, "expected 8"},
      {"fk " + panda + " --q 1,2,3,4,5,6,7,8,9", 2, "expected 8"},
      {"fk " + panda + " --q 1,2,3,4,5,6,7,", 2, "''"},
      {"fk " + panda + " --q 1,2,3,4,5,6,7,inf", 2, "not a finite number"},
      {"fk " + panda + " --q 1,2,3,4,5,6,7,1e999", 2, "not a finite number"},
      {"fk " + panda + " --q 1,2,3,4,5,6,7,0x1", 2, "'0x1'"},
      {"fk " + panda + " --q", 2, "--q needs a value"},
      {"jacobian " + panda + " --frame no_such_link --q 0,0,0,0,0,0,0,0", 2, "no link named 'no_such_link'"},
      {"jacobian " + panda + " --frame panda_hand --q 0,0", 2, "expected 8"},
      {"fk " + dir + "/no_such_robot.urdf --q 0", 1, "no_such_robot.urdf"},
      {"info " + dir, 1, "directory"},
      {"fk " + dir + " --q 0", 1, "directory"},
      {"info " + empty, 1, "empty"},
      {"info " + empty + " --json", 1, "test_cli_real_empty.urdf"},
      {"", 2, "kinegrad"},
  };
  for (const Case& c : cases) {
    INFO("kinegrad " << c.args);
    const CliRun r = runKinegrad(c.args);
    CHECK(r.code == c.code);
    CHECK(r.out.empty());
    INFO("stderr: " << r.err);
    CHECK(r.err.find(c.word) != std::string::npos);
    REQUIRE(!r.err.empty());
    CHECK(r.err.find('\n') == r.err.size() - 1);
  }
  for (const std::string& sub : {std::string("info"), std::string("fk"), std::string("jacobian")}) {
    for (const std::string& extra : {std::string(""), std::string(" " + panda), std::string(" -h")}) {
      INFO("kinegrad " << sub << " --help" << extra);
      const CliRun r = runKinegrad(sub + " --help" + extra);
      CHECK(r.code == 0);
      CHECK(r.err.empty());
      CHECK(r.out.find("usage: kinegrad " + sub) != std::string::npos);
    }
  }
  std::remove(empty.c_str());
}
#endif  // KINEGRAD_TEST_HAVE_IO

#endif  // KINEGRAD_TEST_HAVE_URDF
