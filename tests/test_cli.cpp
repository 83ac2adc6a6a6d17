// The `kinegrad` command-line tool (docs/cli.md), run as a process: every command
// (info, info --json, fk, jacobian, render) against the library and against
// hand-computed values, on the fixtures and the real-world-style URDFs; argument
// handling; and the error contract (exit 1 for a bad file, 2 for bad usage, one
// stderr line, nothing on stdout, no output file written). The binary's path
// comes from CMake; without the CLI target these tests are reported as skipped.

#include <catch2/catch.hpp>

#include "support/skip.hpp"

#if defined(KINEGRAD_TEST_CLI) && defined(KINEGRAD_TEST_HAVE_URDF) && defined(KINEGRAD_TEST_HAVE_IO)

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/io/image.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "support/cli.hpp"
#include "support/files.hpp"
#include "support/random.hpp"
#include "support/urdf_reference.hpp"

namespace {

using kgtest::CliResult;
using kgtest::ReferenceJoint;
using kgtest::ReferenceRobot;
using kinegrad::Model;

/// A robot file that parses as XML but names an unknown joint type.
const char* kHingeRobot =
    "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>"
    "<joint name=\"j\" type=\"hinge\"><parent link=\"a\"/><child link=\"b\"/>"
    "<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/>"
    "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint></robot>";

/// A command line that must fail: its exit code and a word of its one-line message.
struct ErrorCase {
  std::string args;
  int code;
  std::string word;
};

/// Exit code `code`, nothing on stdout, exactly one line on stderr containing `word`.
void checkCliError(const CliResult& r, int code, const std::string& word) {
  CHECK(r.code == code);
  CHECK(r.out.empty());
  INFO("stderr: " << r.err);
  CHECK(r.err.find(word) != std::string::npos);
  REQUIRE(!r.err.empty());
  CHECK(r.err.find('\n') == r.err.size() - 1);
}

/// The output of `kinegrad jacobian --frame <frame>`: every entry of J exactly (round-trip precision).
void checkJacobianJson(const CliResult& r, const std::string& frame, const Eigen::MatrixXd& J) {
  REQUIRE(r.code == 0);
  const auto jj = nlohmann::json::parse(r.out);
  CHECK(jj["frame"] == frame);
  REQUIRE(jj["jacobian"].size() == 6);
  for (int row = 0; row < 6; ++row) {
    REQUIRE(jj["jacobian"][row].size() == static_cast<size_t>(J.cols()));
    for (int c = 0; c < J.cols(); ++c) CHECK(jj["jacobian"][row][c].get<double>() == J(row, c));
  }
}

/// One link of `kinegrad fk`: position and row-major rotation exactly (round-trip precision).
void checkPoseJson(const nlohmann::json& e, const kinegrad::RigidTransform<double>& world_T_link) {
  for (int r = 0; r < 3; ++r) {
    CHECK(e["position"][r].get<double>() == world_T_link.t[r]);
    for (int c = 0; c < 3; ++c) CHECK(e["rotation"][r][c].get<double>() == world_T_link.R(r, c));
  }
}

}  // namespace

TEST_CASE("kinegrad info/fk/jacobian print the documented JSON", "[cli]") {
  for (const std::string& path : kgtest::fixtureRobots()) {
    INFO("robot " << path);
    const Model<double> m = kinegrad::loadUrdf(path);
    const CliResult info = kgtest::runCli("info " + path + " --json");
    REQUIRE(info.code == 0);
    CHECK(info.err.empty());
    const auto ji = nlohmann::json::parse(info.out);
    CHECK(ji["name"] == m.name());
    REQUIRE(ji["joints"].size() == static_cast<size_t>(m.nq()));
    for (int i = 0; i < m.nq(); ++i) {
      CHECK(ji["joints"][i]["name"] == m.coordinateName(i));
      if (std::isfinite(m.lowerLimits()[i])) {
        CHECK(ji["joints"][i]["lower"].get<double>() == m.lowerLimits()[i]);
        CHECK(ji["joints"][i]["upper"].get<double>() == m.upperLimits()[i]);
      } else {
        CHECK(ji["joints"][i]["lower"].is_null());
        CHECK(ji["joints"][i]["type"] == "continuous");
      }
    }
    REQUIRE(ji["links"].size() == static_cast<size_t>(m.numLinks()));
    CHECK(ji["tree"][m.link(0).name]["parent"].is_null());
    const CliResult text = kgtest::runCli("info " + path);
    CHECK(text.code == 0);
    CHECK(text.out.find(m.name()) != std::string::npos);

    Eigen::VectorXd q(m.nq());
    for (int i = 0; i < m.nq(); ++i) q[i] = 0.1 * (i + 1) - 0.25 + 1.0 / 3.0;
    kinegrad::Data<double> d(m);
    kinegrad::forwardKinematics(m, d, q);
    const CliResult fk = kgtest::runCli("fk " + path + " " + "--q " + kgtest::joined(q));
    REQUIRE(fk.code == 0);
    const auto jf = nlohmann::json::parse(fk.out);
    REQUIRE(jf["links"].size() == static_cast<size_t>(m.numLinks()));
    for (int l = 0; l < m.numLinks(); ++l) {
      checkPoseJson(jf["links"][m.link(l).name], d.world_T_link[l]);
    }
    const int last = m.numLinks() - 1;
    checkJacobianJson(kgtest::runCli("jacobian " + path + " --frame " + m.link(last).name + " --q " + kgtest::joined(q)),
                      m.link(last).name, kinegrad::linkJacobian(m, d, last));
  }
}

TEST_CASE("kinegrad reports bad input on one stderr line with exit code 1 or 2", "[cli]") {
  const std::string iiwa = kgtest::sourcePath("data/robots/iiwa14.urdf");
  const std::string bad = kgtest::scratchPath("test_cli_bad.urdf");
  std::ofstream(bad) << kHingeRobot;
  const std::vector<ErrorCase> cases{
      {"fk " + iiwa + " --q 1,2", 2, "expected 7"},
      {"fk " + iiwa + " --q 0,0,0,0,0,0,nan", 2, "not a finite number"},
      {"fk " + iiwa + " --q 0,0,0,x,0,0,0", 2, "'x'"},
      {"fk " + iiwa, 2, "--q is required"},
      {"fk /nonexistent.urdf --q 1", 1, "/nonexistent.urdf"},
      {"info " + bad, 1, "hinge"},
      {"info " + bad + " --json", 1, "test_cli_bad.urdf"},
      {"jacobian " + iiwa + " --frame nope --q 0,0,0,0,0,0,0", 2, "no link named 'nope'"},
      {"jacobian " + iiwa + " --q 0,0,0,0,0,0,0", 2, "--frame"},
      {"info " + iiwa + " --bogus", 2, "unknown option"},
      {"info", 2, "missing ROBOT.urdf"},
      {"frobnicate", 2, "unknown command"},
  };
  for (const ErrorCase& c : cases) {
    INFO("kinegrad " << c.args);
    checkCliError(kgtest::runCli(c.args), c.code, c.word);
  }
  for (const std::string& sub : std::vector<std::string>{"info", "fk", "jacobian"}) {
    const CliResult r = kgtest::runCli(sub + " --help");
    CHECK(r.code == 0);
    CHECK(r.out.find("usage: kinegrad " + sub) != std::string::npos);
  }
  CHECK(kgtest::runCli("--help").code == 0);
  std::remove(bad.c_str());
}
TEST_CASE("kinegrad info/fk/jacobian on real-world URDFs match the library exactly", "[cli][real]") {
  KGTEST_SEEDED_RNG(rng);
  int variant = 0;
  for (const std::string& file : kgtest::realRobots()) {
    INFO("robot " << file);
    const std::string path = kgtest::realRobotPath(file);
    const ReferenceRobot ref = kgtest::referenceRobot(kgtest::readFile(path));
    const Model<double> m = kinegrad::loadUrdf(path);

    const CliResult info = kgtest::runCli("info " + path + " --json");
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
      const ReferenceJoint& r = ref.joints.at(ref.joints_dfs[j]);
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
    const std::string q_arg = (variant++ % 2 == 0) ? "--q=" + kgtest::joined(q, ",") : "--q '" + kgtest::joined(q, ", ") + "'";
    const CliResult fk = kgtest::runCli("fk " + path + " " + q_arg);
    REQUIRE(fk.code == 0);
    CHECK(fk.err.empty());
    const auto jf = nlohmann::json::parse(fk.out);
    REQUIRE(jf["links"].size() == static_cast<size_t>(m.numLinks()));
    size_t l = 0;
    for (auto it = jf["links"].begin(); it != jf["links"].end(); ++it, ++l) {
      INFO("link " << it.key());
      const int li = m.findLink(it.key());
      REQUIRE(li >= 0);
      checkPoseJson(*it, d.world_T_link[li]);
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
      checkJacobianJson(kgtest::runCli("jacobian " + path + " --frame " + m.link(li).name + " --q " + kgtest::joined(q)),
                        m.link(li).name, kinegrad::linkJacobian(m, d, li));
    }
  }
}

TEST_CASE("kinegrad argument handling: number spellings, counts, files that are not URDFs", "[cli][real]") {
  const std::string panda = kgtest::realRobotPath("panda_like.urdf");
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
    const CliResult r = kgtest::runCli("fk " + panda + " " + q_arg);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    const auto j = nlohmann::json::parse(r.out);
    const auto& e = j["links"]["panda_hand"];
    for (int k = 0; k < 3; ++k) CHECK(e["position"][k].get<double>() == d.world_T_link[std::stoi(hand)].t[k]);
  }
  {
    checkJacobianJson(
        kgtest::runCli("jacobian " + panda + " --q -0.5,1e-3,0.5,-2.5,0,0.25,-0.125,0.02 --frame panda_leftfinger"),
        "panda_leftfinger", kinegrad::linkJacobian(m, d, m.findLink("panda_leftfinger")));
  }

  {
    // An underflowing value is a number that rounds to zero, not "not a finite number".
    const CliResult r = kgtest::runCli("fk " + panda + " --q 1e-330,0,0,0,0,0,0,0");
    REQUIRE(r.code == 0);
    const CliResult zero = kgtest::runCli("fk " + panda + " --q 0,0,0,0,0,0,0,0");
    CHECK(r.out == zero.out);
  }
  // A finite q whose pose is not finite (a mimic joint 10 x 1e308; two slides along x adding up
  // past the range of double) is bad usage naming the link, never "null" in the JSON with exit 0.
  const std::string overflow = kgtest::scratchPath("test_cli_overflow.urdf");
  {
    std::ofstream f(overflow);
    f << "<robot name=\"o\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><link name=\"m\"/>"
         "<joint name=\"s1\" type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"1 0 0\"/>"
         "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>"
         "<joint name=\"s2\" type=\"prismatic\"><parent link=\"b\"/><child link=\"c\"/><axis xyz=\"1 0 0\"/>"
         "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>"
         "<joint name=\"r\" type=\"revolute\"><parent link=\"a\"/><child link=\"m\"/><axis xyz=\"0 0 1\"/>"
         "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/><mimic joint=\"s1\" multiplier=\"10\"/>"
         "</joint></robot>";
  }
  const std::string dir = std::string(KINEGRAD_BINARY_DIR);
  const std::string empty = kgtest::scratchPath("test_cli_real_empty.urdf");
  { std::ofstream(empty).flush(); }
  const std::vector<ErrorCase> cases{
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
      {"jacobian " + panda + " --frame panda_hnd --q 0,0,0,0,0,0,0,0", 2, "did you mean 'panda_hand'"},
      {"fk " + overflow + " --q 1e308,0", 2, "link 'm' is not finite"},
      {"fk " + overflow + " --q 1e308,1e308", 2, "link 'c' is not finite"},
      {"jacobian " + overflow + " --frame m --q 1e308,0", 2, "is not finite"},
  };
  for (const ErrorCase& c : cases) {
    INFO("kinegrad " << c.args);
    checkCliError(kgtest::runCli(c.args), c.code, c.word);
  }
  std::remove(overflow.c_str());
  for (const std::string& sub : {std::string("info"), std::string("fk"), std::string("jacobian")}) {
    for (const std::string& extra : {std::string(""), std::string(" " + panda), std::string(" -h")}) {
      INFO("kinegrad " << sub << " --help" << extra);
      const CliResult r = kgtest::runCli(sub + " --help" + extra);
      CHECK(r.code == 0);
      CHECK(r.err.empty());
      CHECK(r.out.find("usage: kinegrad " + sub) != std::string::npos);
    }
  }
  std::remove(empty.c_str());
}
TEST_CASE("kinegrad info prints the name, every coordinate and every link", "[cli]") {
  for (const std::string& path : kgtest::fixtureRobots()) {
    INFO("robot " << path);
    const Model<double> m = kinegrad::loadUrdf(path);
    const CliResult r = kgtest::runCli("info " + path);
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    CHECK(r.out.find(m.name()) != std::string::npos);
    for (int i = 0; i < m.nq(); ++i) CHECK(r.out.find(m.coordinateName(i)) != std::string::npos);
    for (int l = 0; l < m.numLinks(); ++l) CHECK(r.out.find(m.link(l).name) != std::string::npos);
  }
}

namespace {

/// A 0.2 m cube on a prismatic lift (z = 0.5 + q) above a 0.1 m cube at the origin, so that a
/// camera on the x axis sees flat faces at depths computed by hand.
const char* kCubeRobot =
    "<robot name=\"cubes\">"
    "<link name=\"base\"><visual><geometry><box size=\"0.1 0.1 0.1\"/></geometry></visual></link>"
    "<joint name=\"lift\" type=\"prismatic\"><parent link=\"base\"/><child link=\"tool\"/>"
    "<origin xyz=\"0 0 0.5\"/><axis xyz=\"0 0 1\"/><limit lower=\"-0.2\" upper=\"0.2\" effort=\"1\" velocity=\"1\"/>"
    "</joint>"
    "<link name=\"tool\"><visual><geometry><box size=\"0.2 0.2 0.2\"/></geometry></visual></link>"
    "</robot>";

/// Scratch output names for one render call; removed on destruction.
struct RenderFiles {
  std::string rgb, depth_png, depth_pfm, labels;
  explicit RenderFiles(const std::string& tag)
      : rgb(kgtest::scratchPath("test_cli_" + tag + ".png")),
        depth_png(kgtest::scratchPath("test_cli_" + tag + "_depth.png")),
        depth_pfm(kgtest::scratchPath("test_cli_" + tag + "_depth.pfm")),
        labels(kgtest::scratchPath("test_cli_" + tag + "_labels.png")) {
    removeAll();
  }
  ~RenderFiles() { removeAll(); }
  void removeAll() const {
    for (const std::string* p : {&rgb, &depth_png, &depth_pfm, &labels}) std::remove(p->c_str());
  }
  bool anyExists() const {
    return kgtest::fileExists(rgb) || kgtest::fileExists(depth_png) || kgtest::fileExists(depth_pfm) ||
           kgtest::fileExists(labels);
  }
};

}  // namespace

TEST_CASE("kinegrad render writes RGB, depth and labels with the hand-computed depths", "[cli][render]") {
  const std::string robot = kgtest::scratchPath("test_cli_cubes.urdf");
  std::ofstream(robot) << kCubeRobot;
  // Camera at (2, 0, 0.6) looking along −x at the lifted cube's centre (0, 0, 0.6), q = 0.1.
  // Its near face x = 0.1 is a plane 1.9 m in front of the camera; the base cube's face
  // x = 0.05 is 1.95 m away, 0.55–0.65 m below the optical axis.
  const int W = 64, H = 48;
  const std::string view = " --q 0.1 --width 64 --height 48 --eye 2,0,0.6 --target 0,0,0.6 --fov 50"
                           " --object none --no-table --supersample 1";
  const RenderFiles f("render");
  const CliResult r = kgtest::runCli("render " + robot + view + " --out " + f.rgb + " --depth-out " + f.depth_png +
                                     " --labels-out " + f.labels);
  INFO("stderr: " << r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["robot"] == "cubes");
  CHECK(j["ee_link"] == "tool");  // the last link when there is no iiwa_link_ee
  CHECK(j["width"] == W);
  CHECK(j["height"] == H);
  CHECK(j["object"] == "none");
  // The end effector (the tool origin) projects to the principal point ((W − 1)/2, (H − 1)/2) at depth 2.
  REQUIRE(j["ee_uvd"].size() == 3);
  CHECK_THAT(j["ee_uvd"][0].get<double>(), Catch::Matchers::WithinAbs(0.5 * (W - 1), 1e-9));
  CHECK_THAT(j["ee_uvd"][1].get<double>(), Catch::Matchers::WithinAbs(0.5 * (H - 1), 1e-9));
  CHECK_THAT(j["ee_uvd"][2].get<double>(), Catch::Matchers::WithinAbs(2.0, 1e-12));
  const int ee_x = static_cast<int>(std::lround(j["ee_uvd"][0].get<double>()));
  const int ee_y = static_cast<int>(std::lround(j["ee_uvd"][1].get<double>()));
  // fx = (W/2) / tan(25°) = 68.6 px: the base face spans rows 23.5 + (0.55 … 0.65) · fx / 1.95 = 42.9 … 46.4.
  const int base_y = 45;

  REQUIRE(kgtest::fileExists(f.rgb));
  const auto rgb = kinegrad::io::readPng(f.rgb);
  CHECK(rgb.width == W);
  CHECK(rgb.height == H);
  CHECK(rgb.channels == 3);
  bool differs = false;  // the tool is not drawn in the background colour
  for (int c = 0; c < 3; ++c) differs = differs || rgb(ee_x, ee_y, c) != rgb(0, ee_y, c);
  CHECK(differs);

  REQUIRE(kgtest::fileExists(f.depth_png));
  const auto depth_mm = kinegrad::io::readDepthPng16(f.depth_png);
  REQUIRE(depth_mm.width == W);
  REQUIRE(depth_mm.height == H);
  CHECK(depth_mm(ee_x, ee_y) == Approx(1.9).margin(1e-6));  // 1900 mm
  CHECK(depth_mm(ee_x - 2, ee_y + 2) == Approx(1.9).margin(1e-6));  // a plane facing the camera: constant depth
  CHECK(depth_mm(ee_x, base_y) == Approx(1.95).margin(1e-6));

  REQUIRE(kgtest::fileExists(f.labels));
  const auto labels = kinegrad::io::readPng16(f.labels);
  REQUIRE(labels.width == W);
  REQUIRE(labels.height == H);
  CHECK(labels(ee_x, ee_y) == 16 + 1);  // 16 + link index of "tool"
  CHECK(labels(ee_x, base_y) == 16 + 0);
  CHECK(labels(0, 0) == 0);  // background (no table)

  // The same view with float depth (.pfm): metres to float precision.
  const RenderFiles g("render_pfm");
  const CliResult p = kgtest::runCli("render " + robot + view + " --out " + g.rgb + " --depth-out " + g.depth_pfm);
  REQUIRE(p.code == 0);
  REQUIRE(kgtest::fileExists(g.depth_pfm));
  const auto depth_m = kinegrad::io::readDepthPfm(g.depth_pfm);
  REQUIRE(depth_m.width == W);
  REQUIRE(depth_m.height == H);
  CHECK(depth_m(ee_x, ee_y) == Approx(1.9).margin(1e-6));
  CHECK(depth_m(ee_x, base_y) == Approx(1.95).margin(1e-6));
  CHECK_FALSE(kgtest::fileExists(g.labels));  // not asked for
  std::remove(robot.c_str());
}

TEST_CASE("kinegrad render of the built-in iiwa14 shows the object in the image", "[cli][render]") {
  const RenderFiles f("render_iiwa");
  const CliResult r = kgtest::runCli("render iiwa14 --size 40 --out " + f.rgb);
  INFO("stderr: " << r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["robot"] == "iiwa14");
  CHECK(j["ee_link"] == "iiwa_link_ee");
  CHECK(j["keypoints_in_image"] == true);
  CHECK(j["keypoints_uvd"].size() == j["keypoints_world"].size());
  const auto rgb = kinegrad::io::readPng(f.rgb);
  CHECK(rgb.width == 40);
  CHECK(rgb.height == 40);
  CHECK_FALSE(kgtest::fileExists(f.depth_png));
  const CliResult help = kgtest::runCli("render --help");
  CHECK(help.code == 0);
  CHECK(help.out.find("usage: kinegrad render") != std::string::npos);
}

TEST_CASE("kinegrad render: bad usage exits 2, bad files exit 1, one stderr line, no file written", "[cli][render]") {
  const RenderFiles f("render_bad");
  const std::string bad = kgtest::scratchPath("test_cli_render_hinge.urdf");
  std::ofstream(bad) << kHingeRobot;
  const std::string out = " --out " + f.rgb + " --depth-out " + f.depth_png + " --labels-out " + f.labels;
  const std::vector<ErrorCase> cases{
      {"render", 2, "missing ROBOT.urdf"},
      {"render iiwa14", 2, "missing --out"},
      {"render iiwa14" + out + " --size 0", 2, "--size"},
      {"render iiwa14" + out + " --size abc", 2, "'abc'"},
      {"render iiwa14" + out + " --width 1.5", 2, "--width"},
      {"render iiwa14" + out + " --fov 200", 2, "--fov"},
      {"render iiwa14" + out + " --eye 1,2", 2, "expected 3 values"},
      {"render iiwa14" + out + " --q 1,2", 2, "expected 7 values, got 2"},
      {"render iiwa14" + out + " --q 0,0,0,nan,0,0,0", 2, "not a finite number"},
      {"render iiwa14" + out + " --ee no_such_link", 2, "no_such_link"},
      {"render iiwa14" + out + " --object banana", 2, "banana"},
      {"render iiwa14" + out + " --rgb-noise -1", 2, "non-negative"},
      {"render iiwa14 --out " + f.rgb + " --depth-out " + f.depth_png + ".jpg", 2, "--depth-out"},
      {"render iiwa14" + out + " --bogus", 2, "unknown option"},
      {"render iiwa14" + out + " --size", 2, "--size needs a value"},
      {"render /nonexistent/robot.urdf" + out, 1, "/nonexistent/robot.urdf"},
      {"render " + bad + out, 1, "hinge"},
      {"render iiwa14 --size 8 --out /nonexistent_dir/frame.png", 1, "/nonexistent_dir/frame.png"},
      // The RGB file could be written, the depth or labels file not: nothing is left behind.
      {"render iiwa14 --size 8 --out " + f.rgb + " --depth-out /nonexistent_dir/depth.png", 1, "/nonexistent_dir/depth.png"},
      {"render iiwa14 --size 8 --out " + f.rgb + " --depth-out " + f.depth_pfm + " --labels-out /nonexistent_dir/l.png", 1,
       "/nonexistent_dir/l.png"},
      {"render iiwa14" + out + " --q 10,0,0,0,0,0,0", 2, "outside the limits"},
      {"render iiwa14 --out " + f.rgb + " --depth-out " + f.rgb, 2, "name the same file"},
      {"render iiwa14 --out " + f.rgb + ".jpg", 2, "expected a .png file name"},
      {"render iiwa14 --out " + f.rgb + " --labels-out " + f.labels + ".tif", 2, "--labels-out"},
  };
  for (const ErrorCase& c : cases) {
    INFO("kinegrad " << c.args);
    checkCliError(kgtest::runCli(c.args), c.code, c.word);
    CHECK_FALSE(f.anyExists());
    f.removeAll();
  }
  // Files already there survive a render that fails on one of its outputs: nothing is renamed into
  // place until every output is written.
  {
    kgtest::writeFile(f.rgb, "earlier rgb");
    kgtest::writeFile(f.depth_png, "earlier depth");
    checkCliError(kgtest::runCli("render iiwa14 --size 8 --out " + f.rgb + " --depth-out " + f.depth_png +
                                 " --labels-out /nonexistent_dir/l.png"),
                  1, "/nonexistent_dir/l.png");
    CHECK(kgtest::readFile(f.rgb) == "earlier rgb");
    CHECK(kgtest::readFile(f.depth_png) == "earlier depth");
    f.removeAll();
  }
  std::remove(bad.c_str());
}

TEST_CASE("kinegrad: the built-in iiwa14 everywhere, devices refused, a lost stdout is a failure", "[cli]") {
  const CliResult info = kgtest::runCli("info iiwa14 --json");
  REQUIRE(info.code == 0);
  CHECK(nlohmann::json::parse(info.out)["joints"].size() == 7);
  CHECK(kgtest::runCli("fk iiwa14 --q 0,0,0,0,0,0,0").code == 0);
  CHECK(kgtest::runCli("jacobian iiwa14 --frame iiwa_link_ee --q 0,0,0,0,0,0,0").code == 0);
  // A device would be read without end (/dev/zero) or never return (a FIFO): refused by name.
  if (kgtest::fileExists("/dev/zero")) checkCliError(kgtest::runCli("info /dev/zero"), 1, "not a regular file");
  // Output that cannot be written is exit 1 with a message, not exit 0 with the result lost.
  if (kgtest::fileExists("/dev/full")) {
    const std::string err = kgtest::scratchPath("test_cli_full.err");
    const int status = std::system(("'" + kgtest::cliPath() + "' info iiwa14 --json >/dev/full 2>'" + err + "'").c_str());
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);
    CHECK(kgtest::readFile(err).find("cannot write the output to stdout") != std::string::npos);
    std::remove(err.c_str());
  }
}

#else

TEST_CASE("kinegrad CLI", "[cli]") {
  KGTEST_SKIP("the kinegrad CLI is not built (needs urdfdom and nlohmann-json, KINEGRAD_BUILD_TOOLS=ON)");
}

#endif
