// The `kinegrad` command-line tool. Output formats are a stable contract,
// documented in docs/cli.md.
//
//   kinegrad info ROBOT.urdf [--json]
//   kinegrad fk ROBOT.urdf --q v1,v2,...
//   kinegrad jacobian ROBOT.urdf --frame LINK --q v1,v2,...
//   kinegrad render ...            (tools/cmd_render.cpp)
//   kinegrad place ...             (tools/cmd_place.cpp)
//
// Exit codes: 0 success, 1 a bad or unreadable robot file, 2 bad usage (unknown
// option, malformed number, wrong count, unknown link). Errors print one line
// on stderr and nothing on stdout.

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"

// `kinegrad render` and `kinegrad place`, in their own translation units (tools/cmd_render.cpp, cmd_place.cpp).
int kinegrad_cmd_render(int argc, char** argv);
int kinegrad_cmd_place(int argc, char** argv);
// `kinegrad train-keypoints` and `kinegrad keypoints` (tools/cmd_keypoints.cpp).
int kinegrad_cmd_train_keypoints(int argc, char** argv);
int kinegrad_cmd_keypoints(int argc, char** argv);

namespace {

using Json = nlohmann::ordered_json;

/// Bad usage (exit code 2), as opposed to a bad robot file (exit code 1).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char* kMainHelp =
    "usage: kinegrad <command> [options]\n"
    "\n"
    "commands:\n"
    "  info ROBOT.urdf [--json]                       robot name, links, joints, tree, limits, mimic joints\n"
    "  fk ROBOT.urdf --q v1,v2,...                    world pose of every link (JSON)\n"
    "  jacobian ROBOT.urdf --frame LINK --q v1,...    6xn Jacobian of a link frame (JSON)\n"
    "  render ...                                     render a synthetic scene (see kinegrad render --help)\n"
    "  train-keypoints DATASET_DIR --out DET.kgw ...  train the keypoint detector (see --help)\n"
    "  keypoints DET.kgw RGB.png DEPTH.png [--json]   detect keypoints in one RGB-D frame\n"
    "  place ROBOT --schema F --detector F --goal RGB DEPTH --q0 v1,...\n"
    "                                                 plan a placing motion to a goal image (see kinegrad place --help)\n"
    "\n"
    "ROBOT.urdf may be `iiwa14`, the built-in KUKA LBR iiwa 14, in every command.\n"
    "q lists the independent joints in configuration order (the order of `kinegrad info --json`).\n"
    "Run `kinegrad <command> --help` for details. Exit codes: 0 ok, 1 bad robot file, 2 bad usage.\n";

const char* kInfoHelp =
    "usage: kinegrad info ROBOT.urdf [--json]\n"
    "Prints the robot's name, links, joints (type, limits), kinematic tree and mimic relations.\n"
    "--json  machine-readable output; \"joints\" lists the independent joints in configuration order,\n"
    "        lower/upper are null for continuous joints (JSON has no infinity).\n";

const char* kFkHelp =
    "usage: kinegrad fk ROBOT.urdf --q v1,v2,...\n"
    "Prints {\"links\": {NAME: {\"position\": [x, y, z], \"rotation\": [[3x3 row-major]]}}} for every link,\n"
    "in the world frame (= the root link). q: one value per independent joint (radians or metres),\n"
    "in configuration order (see kinegrad info --json); omit --q only for robots without moving joints.\n";

const char* kJacobianHelp =
    "usage: kinegrad jacobian ROBOT.urdf --frame LINK --q v1,v2,...\n"
    "Prints {\"frame\": LINK, \"jacobian\": [6 rows of n]}: rows (vx, vy, vz, wx, wy, wz) in world axes,\n"
    "reference point at the link origin, one column per configuration coordinate (mimic joints folded in).\n";

/// A URDF file, or `iiwa14` for the built-in KUKA LBR iiwa 14 (as render and place take it).
kinegrad::Model<double> loadRobot(const std::string& robot) {
  return robot == "iiwa14" ? kinegrad::robots::iiwa14() : kinegrad::loadUrdf(robot);
}

/// A whole token that is a decimal number (optional sign), e.g. "-0.5", "1e-3", "+.5".
bool parseNumber(const std::string& token, double& v) {
  const char* first = token.c_str();
  if (*first == '+' && first[1] != '-') ++first;
  const char* last = token.c_str() + token.size();
  const auto res = std::from_chars(first, last, v);
  if (!token.empty() && res.ec == std::errc::result_out_of_range && res.ptr == last) {
    // Out of range: an overflow ("1e999") is rejected by the caller's finiteness check; an
    // underflow ("1e-330") is a valid number that rounds to zero or a subnormal, so take strtod's value.
    v = std::strtod(token.c_str(), nullptr);
    return std::isfinite(v) && std::fabs(v) < 1.0;
  }
  return !token.empty() && res.ec == std::errc() && res.ptr == last;
}

/// Values separated by commas and/or whitespace ("1,2,3", "1, 2, 3", "1 2 3").
std::vector<double> parseNumberList(const std::string& text, const std::string& option) {
  std::vector<double> out;
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return out;
  size_t start = 0;
  for (;;) {
    const size_t comma = text.find(',', start);
    const std::string field = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    std::istringstream words(field);
    std::string token;
    int count = 0;
    while (words >> token) {
      double v = 0;
      if (!parseNumber(token, v) || !std::isfinite(v))
        throw UsageError(option + ": '" + token + "' is not a finite number");
      out.push_back(v);
      ++count;
    }
    if (count == 0) throw UsageError(option + ": '' is not a finite number (empty value between commas)");
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

struct Args {
  std::string robot;
  std::string q_text;
  bool have_q = false;
  std::string frame;
  bool have_frame = false;
  bool json = false;
  bool help = false;
};

/// Parses `ROBOT.urdf` plus the options a subcommand accepts (--q, --frame, --json).
Args parseArgs(int argc, char** argv, bool accept_q, bool accept_frame, bool accept_json) {
  Args a;
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i];
    auto value = [&](const std::string& name, std::string& out) {
      if (arg == name) {
        if (i + 1 >= argc) throw UsageError(name + " needs a value");
        out = argv[++i];
        return true;
      }
      if (arg.rfind(name + "=", 0) == 0) {
        out = arg.substr(name.size() + 1);
        return true;
      }
      return false;
    };
    if (arg == "--help" || arg == "-h") {
      a.help = true;
    } else if (accept_json && arg == "--json") {
      a.json = true;
    } else if (accept_q && value("--q", a.q_text)) {
      a.have_q = true;
      // `--q 0.1 -0.2 0.3`: following arguments that are numbers belong to --q.
      double v = 0;
      while (arg == "--q" && i + 1 < argc && parseNumber(argv[i + 1], v)) a.q_text += std::string(" ") + argv[++i];
    } else if (accept_frame && value("--frame", a.frame)) {
      a.have_frame = true;
    } else if (!arg.empty() && arg[0] == '-' && arg.size() > 1) {
      throw UsageError("unknown option '" + arg + "'");
    } else if (a.robot.empty()) {
      a.robot = arg;
    } else {
      throw UsageError("unexpected argument '" + arg + "'");
    }
  }
  if (!a.help && a.robot.empty()) throw UsageError("missing ROBOT.urdf argument");
  return a;
}

Eigen::VectorXd configuration(const kinegrad::Model<double>& model, const Args& a) {
  if (!a.have_q) {
    if (model.nq() == 0) return Eigen::VectorXd();
    throw UsageError("--q is required: robot '" + model.name() + "' has " + std::to_string(model.nq()) +
                     " coordinates (see kinegrad info --json)");
  }
  const std::vector<double> v = parseNumberList(a.q_text, "--q");
  if (static_cast<int>(v.size()) != model.nq())
    throw UsageError("--q: expected " + std::to_string(model.nq()) + " values for robot '" + model.name() +
                     "', got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Json limitValue(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

Json infoJson(const kinegrad::Model<double>& m) {
  Json j;
  j["name"] = m.name();
  j["root"] = m.link(0).name;
  j["nq"] = m.nq();
  Json coords = Json::array();
  for (int i = 0; i < m.nq(); ++i) {
    const auto& jt = m.joint(m.coordinateJoint(i));
    coords.push_back({{"name", jt.name},
                      {"type", kinegrad::toString(jt.type)},
                      {"lower", limitValue(m.lowerLimits()[i])},
                      {"upper", limitValue(m.upperLimits()[i])},
                      {"velocity", limitValue(jt.velocity_limit)},
                      {"effort", limitValue(jt.effort_limit)}});
  }
  j["joints"] = coords;
  Json links = Json::array();
  for (const auto& l : m.links()) links.push_back(l.name);
  j["links"] = links;
  Json all = Json::array();
  Json mimic = Json::array();
  for (const auto& jt : m.joints()) {
    Json e = {{"name", jt.name},
              {"type", kinegrad::toString(jt.type)},
              {"parent", m.link(jt.parent_link).name},
              {"child", m.link(jt.child_link).name},
              {"coordinate", jt.q_index >= 0 ? Json(jt.q_index) : Json(nullptr)},
              {"axis", {jt.axis.x(), jt.axis.y(), jt.axis.z()}},
              {"lower", jt.has_position_limits ? Json(jt.lower) : Json(nullptr)},
              {"upper", jt.has_position_limits ? Json(jt.upper) : Json(nullptr)},
              {"mimic", nullptr}};
    if (jt.isMimic()) {
      e["mimic"] = {{"joint", jt.mimic_of}, {"multiplier", jt.multiplier}, {"offset", jt.offset}};
      mimic.push_back({{"joint", jt.name}, {"master", jt.mimic_of}, {"multiplier", jt.multiplier},
                       {"offset", jt.offset}});
    }
    all.push_back(e);
  }
  j["all_joints"] = all;
  Json tree = Json::object();
  for (const auto& l : m.links()) {
    Json children = Json::array();
    for (int cj : l.child_joints) children.push_back(m.link(m.joint(cj).child_link).name);
    tree[l.name] = {{"parent", l.parent_joint >= 0 ? Json(m.link(m.joint(l.parent_joint).parent_link).name) : Json(nullptr)},
                    {"parent_joint", l.parent_joint >= 0 ? Json(m.joint(l.parent_joint).name) : Json(nullptr)},
                    {"children", children}};
  }
  j["tree"] = tree;
  j["mimic"] = mimic;
  return j;
}

std::string formatLimit(double x) {
  if (!std::isfinite(x)) return x > 0 ? "inf" : "-inf";
  // The shortest of %.15g..%.17g that reads back as the same double.
  char buf[64];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

// The link tree, one line per link below the root, drawn with ├─ (a child with later siblings),
// └─ (the last child) and │ (an ancestor's later siblings continue below). Iterative, so a
// 100 000-link chain cannot overflow the stack; past kMaxTreeIndent levels the indentation stops
// growing and the line says its depth instead, so the output stays linear in the number of links.
constexpr int kMaxTreeIndent = 40;

void printTree(const kinegrad::Model<double>& m, int root, std::string& out) {
  struct Level {
    int link;
    size_t next_child;
  };
  std::vector<Level> stack{{root, 0}};
  std::vector<bool> more_below;  // per drawn level: does that ancestor have later siblings?
  while (!stack.empty()) {
    Level& top = stack.back();
    const auto& children = m.link(top.link).child_joints;
    if (top.next_child >= children.size()) {
      stack.pop_back();
      if (!more_below.empty()) more_below.pop_back();
      continue;
    }
    const auto& jt = m.joint(children[top.next_child]);
    const bool last = ++top.next_child == children.size();
    const size_t depth = more_below.size();  // of the new line, 0-based
    std::string line;
    for (size_t d = 0; d < depth && d < static_cast<size_t>(kMaxTreeIndent); ++d) line += more_below[d] ? "│  " : "   ";
    line += last ? "└─ " : "├─ ";
    if (depth >= static_cast<size_t>(kMaxTreeIndent)) line += "[depth " + std::to_string(depth + 1) + "] ";
    out += line + m.link(jt.child_link).name + "  (" + jt.name + ", " + kinegrad::toString(jt.type) + ")\n";
    more_below.push_back(!last);
    stack.push_back({jt.child_link, 0});
  }
}

std::string infoText(const kinegrad::Model<double>& m) {
  std::string out = "robot: " + m.name() + "\n";
  out += "links: " + std::to_string(m.numLinks()) + ", joints: " + std::to_string(m.numJoints()) +
         ", coordinates (nq): " + std::to_string(m.nq()) + "\n\ncoordinates (configuration order):\n";
  for (int i = 0; i < m.nq(); ++i) {
    const auto& jt = m.joint(m.coordinateJoint(i));
    out += "  " + std::to_string(i) + "  " + jt.name + "  " + kinegrad::toString(jt.type) + "  [" +
           formatLimit(m.lowerLimits()[i]) + ", " + formatLimit(m.upperLimits()[i]) + "]\n";
  }
  std::string mimic;
  for (const auto& jt : m.joints())
    if (jt.isMimic())
      mimic += "  " + jt.name + " = " + formatLimit(jt.multiplier) + " * " + jt.mimic_of + " + " +
               formatLimit(jt.offset) + "\n";
  if (!mimic.empty()) out += "\nmimic joints:\n" + mimic;
  out += "\ntree:\n" + m.link(0).name + "\n";
  printTree(m, 0, out);
  return out;
}

Json rotationJson(const Eigen::Matrix3d& R) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({R(r, 0), R(r, 1), R(r, 2)});
  return rows;
}

int cmdInfo(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, false, false, true);
  if (a.help) {
    std::cout << kInfoHelp;
    return 0;
  }
  const kinegrad::Model<double> m = loadRobot(a.robot);
  if (a.json) {
    std::cout << infoJson(m).dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
  } else {
    std::cout << infoText(m);
  }
  return 0;
}

// Finite q can still give a non-finite pose: a mimic joint multiplies its leader (10 x 1e308 = inf),
// and two prismatic joints along one axis add up past the range of double. JSON has no inf or NaN,
// so such a pose is bad usage, named, not "null" in the output with exit 0.
void requireFinitePoses(const kinegrad::Model<double>& m, const kinegrad::Data<double>& d) {
  for (int i = 0; i < m.numLinks(); ++i) {
    const auto& T = d.world_T_link[i];
    if (!T.t.allFinite() || !T.R.allFinite())
      throw UsageError("--q: the pose of link '" + m.link(i).name +
                       "' is not finite (a joint value, or a mimic joint's multiple of it, is too large)");
  }
}

int cmdFk(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, true, false, false);
  if (a.help) {
    std::cout << kFkHelp;
    return 0;
  }
  const kinegrad::Model<double> m = loadRobot(a.robot);
  const Eigen::VectorXd q = configuration(m, a);
  kinegrad::Data<double> d(m);
  kinegrad::forwardKinematics(m, d, q);
  requireFinitePoses(m, d);
  Json links = Json::object();
  for (int i = 0; i < m.numLinks(); ++i) {
    const auto& T = d.world_T_link[i];
    links[m.link(i).name] = {{"position", {T.t.x(), T.t.y(), T.t.z()}}, {"rotation", rotationJson(T.R)}};
  }
  std::cout << Json{{"links", links}}.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
  return 0;
}

int cmdJacobian(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, true, true, false);
  if (a.help) {
    std::cout << kJacobianHelp;
    return 0;
  }
  if (!a.have_frame) throw UsageError("--frame LINK is required");
  const kinegrad::Model<double> m = loadRobot(a.robot);
  const int link = m.findLink(a.frame);
  if (link < 0) {
    std::vector<std::string> names;
    for (int i = 0; i < m.numLinks(); ++i) names.push_back(m.link(i).name);
    throw UsageError("--frame: robot '" + m.name() + "' has no link named '" + a.frame + "'" +
                     kinegrad::detail::didYouMean(a.frame, names));
  }
  const Eigen::VectorXd q = configuration(m, a);
  kinegrad::Data<double> d(m);
  kinegrad::forwardKinematics(m, d, q);
  requireFinitePoses(m, d);
  const kinegrad::Matrix6X<double> J = kinegrad::linkJacobian(m, d, link, kinegrad::ReferenceFrame::WorldAligned);
  if (!J.allFinite()) throw UsageError("--q: the Jacobian of '" + a.frame + "' is not finite (a joint value is too large)");
  Json rows = Json::array();
  for (int r = 0; r < 6; ++r) {
    Json row = Json::array();
    for (int c = 0; c < J.cols(); ++c) row.push_back(J(r, c));
    rows.push_back(row);
  }
  std::cout << Json{{"frame", a.frame}, {"jacobian", rows}}.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
  return 0;
}

std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

}  // namespace

// Runs the command; a result that could not be written to stdout (a full disk, a closed pipe,
// /dev/full) is a failure, not exit 0 with the output lost.
int runCommand(int argc, char** argv, const std::string& command);

int main(int argc, char** argv) {
  const std::string command = argc > 1 ? argv[1] : "";
  const std::string prefix = command.empty() ? std::string("kinegrad") : "kinegrad " + command;
  const int code = runCommand(argc, argv, command);
  std::cout.flush();
  if (!std::cout.good() || std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::cerr << prefix << ": error: cannot write the output to stdout (disk full or pipe closed?)\n";
    return code == 0 ? 1 : code;
  }
  return code;
}

int runCommand(int argc, char** argv, const std::string& command) {
  const std::string prefix = command.empty() ? std::string("kinegrad") : "kinegrad " + command;
  try {
    if (command.empty()) throw UsageError("missing command (try kinegrad --help)");
    if (command == "--help" || command == "-h" || command == "help") {
      std::cout << kMainHelp;
      return 0;
    }
    if (command == "info") return cmdInfo(argc, argv);
    if (command == "fk") return cmdFk(argc, argv);
    if (command == "jacobian") return cmdJacobian(argc, argv);
    if (command == "render") return kinegrad_cmd_render(argc - 1, argv + 1);
    if (command == "place") return kinegrad_cmd_place(argc - 1, argv + 1);
    if (command == "train-keypoints") return kinegrad_cmd_train_keypoints(argc - 1, argv + 1);
    if (command == "keypoints") return kinegrad_cmd_keypoints(argc - 1, argv + 1);
    throw UsageError("unknown command '" + command + "' (try kinegrad --help)");
  } catch (const UsageError& e) {
    std::cerr << prefix << ": error: " << oneLine(e.what()) << "\n";
    return 2;
  } catch (const kinegrad::Error& e) {
    std::cerr << prefix << ": error: " << oneLine(e.what()) << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << prefix << ": error: " << oneLine(e.what()) << "\n";
    return 1;
  }
}
