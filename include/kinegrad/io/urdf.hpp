#pragma once
// URDF loading (target kinegrad::urdf): the only kinegrad header that includes
// urdfdom. Loads a robot description into an immutable Model<double> and, on
// request, its GeometryModel (the visuals, for the renderer).
//
//   kinegrad::Model<double> m = kinegrad::loadUrdf("robot.urdf");
//   kinegrad::Model<double> m = kinegrad::loadUrdfString(xml, "my robot");
//   kinegrad::UrdfModel u = kinegrad::loadUrdfWithGeometry("robot.urdf");  // u.model, u.geometry, u.warnings
//
// The loader lives directly in namespace kinegrad (no namespace of ours is
// called `urdf`), so `using namespace kinegrad;` never makes urdfdom's global
// `::urdf` ambiguous.
//
// Every problem raises kinegrad::FileError whose message starts with the file
// name (or the context string) and names the element at fault. Because urdfdom
// accepts or mangles several kinds of bad input (lenient numbers, joints kept
// in a name-sorted map, errors printed to console_bridge and a null result),
// the XML is first validated here with TinyXML (which urdfdom itself links):
//  - empty or non-XML text, a root element other than <robot>;
//  - unexpanded xacro (`${...}`, `$(...)`, `xacro:` elements): run xacro first;
//  - numbers: every numeric attribute must be a finite, in-range decimal number
//    with the expected count (no "1.0abc", NaN, inf or 1e999);
//  - links: names present and unique; joints: names unique, a known type,
//    parent/child present and existing, at most one parent per link, one root;
//  - revolute and prismatic joints need a <limit> (absent lower/upper are 0, as in the spec);
//    a moving joint needs a non-zero axis (it is normalised);
//  - `floating` and `planar` joints are rejected: kinegrad models only
//    revolute, continuous, prismatic and fixed joints;
//  - mimic joints must name an existing joint; every link must be reachable from
//    the root (a cycle cut off from the root is refused here, before urdfdom);
//  - hostile input: the raw text is scanned first (no NUL byte, elements nested at
//    most kMaxNestingDepth deep, since TinyXML recurses), TinyXML gets a NUL-padded
//    copy, every number is at most kMaxMagnitude (1e12) in magnitude (the effort and
//    velocity limits: any finite value; an underflow such as 1e-400 reads as 0), and no check
//    recurses on the input's depth.
// urdfdom then parses a lightly normalised copy, where it is stricter than the
// spec: whitespace in numeric attributes collapsed to single spaces, `<axis/>`
// without xyz given the default "1 0 0", verbatim repeats of a robot-level
// <material> dropped.
// Joints keep their file order (siblings are ordered as in the file). Meshes are
// never opened: a mesh visual only records its file name and scale, and the
// result's `warnings` say so (nothing is printed).
// urdfdom's console output is captured (and reported if it still fails), never printed.

#include <urdf_parser/urdf_parser.h>
#include <tinyxml.h>
#include <console_bridge/console.h>

#include <Eigen/Geometry>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "kinegrad/detail/read_file.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"

namespace kinegrad {

/// A loaded URDF: the kinematic model, its visuals and what the loader noticed.
struct UrdfModel {
  Model<double> model;
  GeometryModel geometry;
  /// Non-fatal remarks (e.g. mesh visuals kept by file name only); never printed.
  std::vector<std::string> warnings;
};

namespace detail {
namespace urdf_loader {

/// Collects console_bridge messages while urdfdom runs (instead of printing them).
class CapturingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

// console_bridge's output handler is process-global: serialise urdfdom calls.
inline std::mutex& urdfdomMutex() {
  static std::mutex m;
  return m;
}

/// Every number a URDF carries (lengths, angles, limits, masses, inertias, colours) must be at most
/// this in magnitude: squares and products of such numbers stay far from overflow in FK, Jacobians
/// and axis normalisation.
constexpr double kMaxMagnitude = 1e12;

/// The deepest element nesting accepted (a URDF needs about 6: robot/link/visual/geometry/mesh).
/// Checked on the raw bytes before TinyXML parses, because TinyXML parses, prints and frees
/// recursively.
constexpr int kMaxNestingDepth = 100;

/// Scans the raw text for element nesting deeper than kMaxNestingDepth, NUL bytes and an
/// unterminated document, without recursion (linear in the size). Returns an empty string when the
/// text is acceptable, else the reason. This is a conservative pre-check, not an XML parser:
/// comments, CDATA, processing instructions and <!DOCTYPE ...> are skipped; quoted attribute values
/// may contain '>'.
inline std::string prescanXml(const std::string& xml) {
  const size_t n = xml.size();
  if (xml.find('\0') != std::string::npos) return "the text contains a NUL byte";
  int depth = 0;
  size_t line = 1;
  for (size_t i = 0; i < n; ++i) {
    if (xml[i] == '\n') ++line;
    if (xml[i] != '<') continue;
    auto skipTo = [&](const char* end) {
      const size_t k = xml.find(end, i);
      if (k == std::string::npos) return false;
      for (size_t m = i; m < k; ++m) line += xml[m] == '\n';
      i = k + std::strlen(end) - 1;
      return true;
    };
    if (xml.compare(i, 4, "<!--") == 0) {
      if (!skipTo("-->")) return "unterminated comment";
    } else if (xml.compare(i, 9, "<![CDATA[") == 0) {
      if (!skipTo("]]>")) return "unterminated CDATA section";
    } else if (xml.compare(i, 2, "<?") == 0) {
      if (!skipTo("?>")) return "unterminated processing instruction";
    } else if (xml.compare(i, 2, "<!") == 0) {
      if (!skipTo(">")) return "unterminated declaration";
    } else if (xml.compare(i, 2, "</") == 0) {
      if (!skipTo(">")) return "unterminated end tag";
      --depth;
    } else {
      // A start tag: find its '>' outside quotes; "/>" closes it at once.
      char quote = 0;
      size_t k = i + 1;
      for (; k < n; ++k) {
        const char ch = xml[k];
        if (ch == '\n') ++line;
        if (quote) {
          if (ch == quote) quote = 0;
        } else if (ch == '"' || ch == '\'') {
          quote = ch;
        } else if (ch == '>') {
          break;
        }
      }
      if (k >= n) return "unterminated start tag";
      const bool empty_element = xml[k - 1] == '/';
      i = k;
      if (!empty_element && ++depth > kMaxNestingDepth)
        return "elements nested more than " + std::to_string(kMaxNestingDepth) + " deep (line " +
               std::to_string(line) + ")";
    }
  }
  return "";
}

class Validator {
 public:
  explicit Validator(std::string context) : context_(std::move(context)) {}

  template <class... Args>
  [[noreturn]] void fail(const Args&... args) const {
    KINEGRAD_THROW(FileError, context_, ": ", args...);
  }
  template <class... Args>
  [[noreturn]] void failAt(const TiXmlNode* node, const Args&... args) const {
    KINEGRAD_THROW(FileError, context_, ":", node->Row(), ": ", args...);
  }

  /// Parses `count` whitespace-separated finite numbers (count < 0: any count ≥ 1).
  std::vector<double> numbers(const TiXmlElement* e, const char* attribute, int count) const {
    const char* text = e->Attribute(attribute);
    std::vector<double> out;
    if (!text) return out;
    const std::string s(text);
    size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
      if (i >= s.size()) break;
      size_t j = i;
      while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      std::string token = s.substr(i, j - i);
      const char* first = token.c_str();
      if (*first == '+') ++first;
      const char* last = token.c_str() + token.size();
      double v = 0.0;
      auto res = std::from_chars(first, last, v);
      if (res.ec == std::errc::result_out_of_range && res.ptr == last) {
        // An underflow ("1e-400") is a valid number that rounds to zero or a subnormal: take it.
        // An overflow ("1e999") is out of the range of double.
        const double rounded = std::strtod(first, nullptr);
        if (!std::isfinite(rounded) || std::abs(rounded) >= 1.0)
          failAt(e, "<", e->Value(), "> attribute ", attribute, "=\"", s, "\": number '", token,
                 "' is out of the range of double");
        v = rounded;
        res.ec = std::errc();
      }
      if (res.ec != std::errc() || res.ptr != last || first == last)
        failAt(e, "<", e->Value(), "> attribute ", attribute, "=\"", s, "\": '", token, "' is not a number");
      if (!std::isfinite(v))
        failAt(e, "<", e->Value(), "> attribute ", attribute, "=\"", s, "\": '", token, "' is not finite");
      // Effort and velocity limits take no part in kinematics (they are only compared against):
      // any finite value is accepted, as robot files write 1e15 or 1e30 for "unlimited".
      const bool uncapped = std::strcmp(e->Value(), "limit") == 0 &&
                            (std::strcmp(attribute, "effort") == 0 || std::strcmp(attribute, "velocity") == 0);
      if (!uncapped && std::abs(v) > kMaxMagnitude)
        failAt(e, "<", e->Value(), "> attribute ", attribute, "=\"", s, "\": '", token,
               "' is too large (kinegrad accepts URDF numbers up to 1e12 in magnitude; the effort and velocity "
               "limits any finite value)");
      out.push_back(v);
      i = j;
    }
    if (count >= 0 && static_cast<int>(out.size()) != count)
      failAt(e, "<", e->Value(), "> attribute ", attribute, "=\"", s, "\": expected ", count, " numbers, got ",
             out.size());
    if (count < 0 && out.empty()) failAt(e, "<", e->Value(), "> attribute ", attribute, " is empty");
    return out;
  }

  void checkNumbers(const TiXmlElement* e, std::initializer_list<std::pair<const char*, int>> attributes) const {
    if (!e) return;
    for (const auto& a : attributes) numbers(e, a.first, a.second);
  }

  void checkOrigin(const TiXmlElement* parent) const {
    for (const TiXmlElement* o = parent->FirstChildElement("origin"); o; o = o->NextSiblingElement("origin"))
      checkNumbers(o, {{"xyz", 3}, {"rpy", 3}});
  }

  /// No `${...}`, `$(...)` or xacro: elements anywhere. Iterative (the depth is the input's).
  void checkNoXacro(const TiXmlElement* root) const {
    auto hasExpression = [](const char* text) {
      const std::string v = text ? text : "";
      return v.find("${") != std::string::npos || v.find("$(") != std::string::npos;
    };
    const TiXmlNode* node = root;
    while (node) {
      if (const TiXmlElement* e = node->ToElement()) {
        const std::string tag = e->Value();
        if (tag.rfind("xacro:", 0) == 0)
          failAt(e, "unexpanded xacro element <", tag, ">: run xacro on the file first");
        for (const TiXmlAttribute* a = e->FirstAttribute(); a; a = a->Next())
          if (hasExpression(a->Value()))
            failAt(e, "unexpanded xacro expression in <", tag, "> attribute ", a->Name(), "=\"", a->Value(),
                   "\": run xacro on the file first");
      } else if (node->ToText() && hasExpression(node->Value())) {
        failAt(node, "unexpanded xacro expression in the text of <", node->Parent()->Value(),
               ">: run xacro on the file first");
      }
      // Pre-order walk: first child, else the next sibling of the nearest ancestor that has one.
      if (node->ToElement() && node->FirstChild()) {
        node = node->FirstChild();
        continue;
      }
      while (node && node != root && !node->NextSibling()) node = node->Parent();
      node = (node && node != root) ? node->NextSibling() : nullptr;
    }
  }

  void checkGeometry(const TiXmlElement* owner, const std::string& link) const {
    const TiXmlElement* g = owner->FirstChildElement("geometry");
    if (!g) failAt(owner, "link '", link, "': <", owner->Value(), "> has no <geometry>");
    const TiXmlElement* shape = g->FirstChildElement();
    if (!shape) failAt(g, "link '", link, "': empty <geometry>");
    const std::string kind = shape->Value();
    if (kind == "box") {
      if (!shape->Attribute("size")) failAt(shape, "link '", link, "': <box> has no size");
      checkNumbers(shape, {{"size", 3}});
    } else if (kind == "cylinder") {
      if (!shape->Attribute("radius") || !shape->Attribute("length"))
        failAt(shape, "link '", link, "': <cylinder> needs radius and length");
      checkNumbers(shape, {{"radius", 1}, {"length", 1}});
    } else if (kind == "sphere") {
      if (!shape->Attribute("radius")) failAt(shape, "link '", link, "': <sphere> has no radius");
      checkNumbers(shape, {{"radius", 1}});
    } else if (kind == "mesh") {
      if (!shape->Attribute("filename")) failAt(shape, "link '", link, "': <mesh> has no filename");
      checkNumbers(shape, {{"scale", 3}});
    } else {
      failAt(shape, "link '", link, "': unknown geometry <", kind, "> (expected box, cylinder, sphere or mesh)");
    }
  }

  void checkMaterial(const TiXmlElement* m) const {
    for (const TiXmlElement* c = m->FirstChildElement("color"); c; c = c->NextSiblingElement("color"))
      checkNumbers(c, {{"rgba", 4}});
  }

  /// The link and joint names of a validated document, in file order.
  struct Names {
    std::vector<std::string> links, joints;
  };

  /// Validates the whole document; returns the link and joint names in file order.
  Names validate(const TiXmlElement* robot) const {
    if (std::string(robot->Value()) != "robot")
      failAt(robot, "the root element is <", robot->Value(), ">, expected <robot>");
    checkNoXacro(robot);
    if (!robot->Attribute("name") || std::string(robot->Attribute("name")).empty())
      failAt(robot, "<robot> has no name attribute");

    for (const TiXmlElement* m = robot->FirstChildElement("material"); m; m = m->NextSiblingElement("material")) {
      if (!m->Attribute("name")) failAt(m, "a <material> has no name");
      checkMaterial(m);
    }

    std::unordered_set<std::string> links;
    std::vector<std::string> link_order;
    for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
      const char* n = l->Attribute("name");
      if (!n || !*n) failAt(l, "a <link> has no name");
      if (!links.insert(n).second) failAt(l, "duplicate link '", n, "'");
      link_order.push_back(n);
      for (const TiXmlElement* in = l->FirstChildElement("inertial"); in; in = in->NextSiblingElement("inertial")) {
        checkOrigin(in);
        checkNumbers(in->FirstChildElement("mass"), {{"value", 1}});
        checkNumbers(in->FirstChildElement("inertia"),
                     {{"ixx", 1}, {"ixy", 1}, {"ixz", 1}, {"iyy", 1}, {"iyz", 1}, {"izz", 1}});
      }
      for (const char* kind : {"visual", "collision"}) {
        for (const TiXmlElement* v = l->FirstChildElement(kind); v; v = v->NextSiblingElement(kind)) {
          checkOrigin(v);
          checkGeometry(v, n);
          if (const TiXmlElement* m = v->FirstChildElement("material")) checkMaterial(m);
        }
      }
    }
    if (links.empty()) failAt(robot, "robot '", robot->Attribute("name"), "' has no <link>");

    std::vector<std::string> joint_order;
    std::unordered_set<std::string> joints;
    std::unordered_map<std::string, std::string> parent_joint_of;  // child link -> joint
    std::unordered_map<std::string, std::vector<std::string>> children_of;  // parent link -> child links
    std::map<std::string, std::pair<std::string, const TiXmlElement*>> mimics;
    for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
      const char* n = j->Attribute("name");
      if (!n || !*n) failAt(j, "a <joint> has no name");
      const std::string name(n);
      if (!joints.insert(name).second) failAt(j, "duplicate joint '", name, "'");
      joint_order.push_back(name);
      const char* t = j->Attribute("type");
      if (!t) failAt(j, "joint '", name, "' has no type");
      const std::string type(t);
      if (type == "floating" || type == "planar")
        failAt(j, "joint '", name, "' has type '", type,
               "', which kinegrad does not support (supported: revolute, continuous, prismatic, fixed)");
      if (type != "revolute" && type != "continuous" && type != "prismatic" && type != "fixed")
        failAt(j, "joint '", name, "' has unknown type '", type,
               "' (expected revolute, continuous, prismatic or fixed)");
      const TiXmlElement* p = j->FirstChildElement("parent");
      const TiXmlElement* c = j->FirstChildElement("child");
      if (!p || !p->Attribute("link")) failAt(j, "joint '", name, "' has no <parent link=\"...\">");
      if (!c || !c->Attribute("link")) failAt(j, "joint '", name, "' has no <child link=\"...\">");
      const std::string parent = p->Attribute("link"), child = c->Attribute("link");
      if (!links.count(parent)) failAt(p, "joint '", name, "' names a missing parent link '", parent, "'");
      if (!links.count(child)) failAt(c, "joint '", name, "' names a missing child link '", child, "'");
      if (parent == child) failAt(j, "joint '", name, "' connects link '", parent, "' to itself");
      auto prev = parent_joint_of.find(child);
      if (prev != parent_joint_of.end())
        failAt(j, "link '", child, "' has two parents (joints '", prev->second, "' and '", name, "')");
      parent_joint_of[child] = name;
      children_of[parent].push_back(child);
      checkOrigin(j);
      const bool moving = type != "fixed";
      for (const TiXmlElement* a = j->FirstChildElement("axis"); a; a = a->NextSiblingElement("axis")) {
        const std::vector<double> xyz = numbers(a, "xyz", 3);
        if (moving && !xyz.empty() && std::hypot(xyz[0], xyz[1], xyz[2]) <= 1e-12)
          failAt(a, "joint '", name, "' has a zero axis (its length is at most 1e-12; the axis is normalised, so "
                 "any longer one is accepted)");
      }
      const TiXmlElement* limit = j->FirstChildElement("limit");
      if (limit) {
        checkNumbers(limit, {{"lower", 1}, {"upper", 1}, {"effort", 1}, {"velocity", 1}});
        if (!limit->Attribute("effort") || !limit->Attribute("velocity"))
          failAt(limit, "joint '", name, "': <limit> needs effort and velocity attributes");
      }
      if (type == "revolute" || type == "prismatic") {
        if (!limit) failAt(j, type, " joint '", name, "' has no position limits (<limit lower=\"..\" upper=\"..\">)");
        // As in the URDF specification (and urdfdom), an absent lower/upper attribute is 0.
        const double lo = limit->Attribute("lower") ? numbers(limit, "lower", 1)[0] : 0.0;
        const double hi = limit->Attribute("upper") ? numbers(limit, "upper", 1)[0] : 0.0;
        if (lo > hi) failAt(limit, "joint '", name, "' has lower limit ", lo, " > upper limit ", hi);
      }
      checkNumbers(j->FirstChildElement("dynamics"), {{"damping", 1}, {"friction", 1}});
      checkNumbers(j->FirstChildElement("calibration"), {{"rising", 1}, {"falling", 1}, {"reference_position", 1}});
      checkNumbers(j->FirstChildElement("safety_controller"),
                   {{"soft_lower_limit", 1}, {"soft_upper_limit", 1}, {"k_position", 1}, {"k_velocity", 1}});
      if (const TiXmlElement* m = j->FirstChildElement("mimic")) {
        if (!m->Attribute("joint")) failAt(m, "mimic joint '", name, "': <mimic> has no joint attribute");
        checkNumbers(m, {{"multiplier", 1}, {"offset", 1}});
        if (!moving) failAt(m, "fixed joint '", name, "' cannot mimic another joint");
        mimics[name] = {m->Attribute("joint"), m};
      }
    }
    for (const auto& mm : mimics)
      if (!joints.count(mm.second.first))
        failAt(mm.second.second, "mimic joint '", mm.first, "' refers to missing joint '", mm.second.first, "'");

    std::vector<std::string> roots;
    for (const auto& l : link_order)
      if (!parent_joint_of.count(l)) roots.push_back(l);
    if (roots.empty()) fail("robot '", robot->Attribute("name"), "': the joints form a cycle: every link has a parent");
    if (roots.size() > 1) {
      std::string names;
      for (size_t i = 0; i < roots.size() && i < 5; ++i) names += (i ? ", '" : "'") + roots[i] + "'";
      if (roots.size() > 5) names += ", ...";
      fail("robot '", robot->Attribute("name"), "' has ", roots.size(), " root links (", names,
           "); a URDF must form one tree");
    }
    // One root and one parent per link can still hide a cycle of links cut off from the root
    // (a -> b -> a): every link must be reachable from the root.
    std::unordered_set<std::string> reached{roots[0]};
    std::vector<std::string> todo{roots[0]};
    while (!todo.empty()) {
      const std::string l = std::move(todo.back());
      todo.pop_back();
      auto it = children_of.find(l);
      if (it == children_of.end()) continue;
      for (const std::string& c : it->second)
        if (reached.insert(c).second) todo.push_back(c);
    }
    if (reached.size() != links.size()) {
      std::string names;
      size_t shown = 0;
      for (const auto& l : link_order)
        if (!reached.count(l) && shown < 5) names += (shown++ ? ", '" : "'") + l + "'";
      if (links.size() - reached.size() > 5) names += ", ...";
      fail("robot '", robot->Attribute("name"), "': ", links.size() - reached.size(),
           " link(s) are not connected to the root link '", roots[0], "' (", names,
           "): their joints form a cycle");
    }
    return Names{std::move(link_order), std::move(joint_order)};
  }

 private:
  std::string context_;
};

/// urdfdom splits number lists on ' ' only and rejects a single number with
/// trailing blanks; XML allows any whitespace (tabs, newlines) in attribute
/// values. After validation, rewrite the numeric attributes urdfdom parses with
/// single spaces and no leading/trailing blanks.
inline void normaliseNumberWhitespace(TiXmlElement* root) {
  static const std::unordered_set<std::string> numeric{
      "xyz", "rpy", "size", "scale", "rgba", "radius", "length", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
      "lower", "upper", "effort", "velocity", "multiplier", "offset", "damping", "friction", "rising", "falling",
      "reference_position", "soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"};
  std::vector<TiXmlElement*> todo{root};  // iterative: the depth is the input's
  while (!todo.empty()) {
    TiXmlElement* e = todo.back();
    todo.pop_back();
    for (TiXmlAttribute* a = e->FirstAttribute(); a; a = a->Next()) {
      if (!numeric.count(a->Name())) continue;
      std::string out;
      bool pending_space = false;
      for (char ch : std::string(a->Value())) {
        if (std::isspace(static_cast<unsigned char>(ch))) {
          pending_space = !out.empty();
        } else {
          if (pending_space) out += ' ';
          pending_space = false;
          out += ch;
        }
      }
      a->SetValue(out);
    }
    for (TiXmlElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) todo.push_back(c);
  }
}

inline Eigen::Vector3d toEigen(const ::urdf::Vector3& v) { return Eigen::Vector3d(v.x, v.y, v.z); }

inline RigidTransform<double> toTransform(const ::urdf::Pose& p) {
  const Eigen::Quaterniond q(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  return RigidTransform<double>(q.normalized().toRotationMatrix(), toEigen(p.position));
}

inline std::vector<Visual> convertVisuals(const ::urdf::Link& link, const ::urdf::ModelInterface& model) {
  std::vector<Visual> out;
  for (const auto& v : link.visual_array) {
    if (!v || !v->geometry) continue;
    Visual vis;
    vis.link_T_visual = toTransform(v->origin);
    switch (v->geometry->type) {
      case ::urdf::Geometry::BOX: {
        const auto& b = static_cast<const ::urdf::Box&>(*v->geometry);
        vis.shape = Visual::Shape::Box;
        vis.size = toEigen(b.dim);
        break;
      }
      case ::urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const ::urdf::Cylinder&>(*v->geometry);
        vis.shape = Visual::Shape::Cylinder;
        vis.size = Eigen::Vector3d(c.radius, c.length, 0.0);
        break;
      }
      case ::urdf::Geometry::SPHERE: {
        const auto& s = static_cast<const ::urdf::Sphere&>(*v->geometry);
        vis.shape = Visual::Shape::Sphere;
        vis.size = Eigen::Vector3d(s.radius, 0.0, 0.0);
        break;
      }
      case ::urdf::Geometry::MESH: {
        const auto& m = static_cast<const ::urdf::Mesh&>(*v->geometry);
        vis.shape = Visual::Shape::Mesh;
        vis.size = toEigen(m.scale);
        vis.mesh_filename = m.filename;
        break;
      }
    }
    vis.material_name = v->material_name;
    // urdfdom points a visual that names a robot-level material at that material;
    // look it up again in case a version does not.
    ::urdf::MaterialSharedPtr mat = v->material;
    if (!mat && !v->material_name.empty()) mat = model.getMaterial(v->material_name);
    if (mat) vis.rgba = Eigen::Vector4d(mat->color.r, mat->color.g, mat->color.b, mat->color.a);
    out.push_back(std::move(vis));
  }
  return out;
}

inline JointType convertType(int type) {
  switch (type) {
    case ::urdf::Joint::REVOLUTE: return JointType::Revolute;
    case ::urdf::Joint::CONTINUOUS: return JointType::Continuous;
    case ::urdf::Joint::PRISMATIC: return JointType::Prismatic;
    default: return JointType::Fixed;
  }
}

inline UrdfModel loadValidated(const std::string& xml, const std::string& context) {
  {
    bool blank = true;
    for (char ch : xml) blank = blank && std::isspace(static_cast<unsigned char>(ch));
    KINEGRAD_CHECK(!blank, FileError, context, ": the URDF text is empty");
  }
  {
    const std::string problem = prescanXml(xml);
    KINEGRAD_CHECK(problem.empty(), FileError, context, ": not a usable URDF document: ", problem);
  }
  // TinyXML may step up to 3 bytes past a truncated UTF-8 sequence at the very end before it
  // sees a NUL: give it a padded copy (the text itself has no NUL, prescanXml checked).
  const std::string padded = xml + std::string(8, '\0');
  // Text with no '<' at all is not XML; TinyXML would call it "document empty".
  KINEGRAD_CHECK(xml.find('<') != std::string::npos, FileError, context,
                 ": not XML: the text has no element (a URDF starts with <robot ...>)");
  TiXmlDocument doc;
  doc.Parse(padded.c_str());
  KINEGRAD_CHECK(!doc.Error(), FileError, context, ": not valid XML: ", doc.ErrorDesc(), " (line ", doc.ErrorRow(),
                 ", column ", doc.ErrorCol(), ")");
  const TiXmlElement* root = doc.RootElement();
  KINEGRAD_CHECK(root != nullptr, FileError, context, ": not valid XML: no root element");
  Validator validator(context);
  const Validator::Names names = validator.validate(root);
  normaliseNumberWhitespace(doc.RootElement());
  // An <axis/> without xyz means the default axis (1 0 0); urdfdom would leave it zero.
  for (TiXmlElement* j = doc.RootElement()->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint"))
    for (TiXmlElement* a = j->FirstChildElement("axis"); a; a = a->NextSiblingElement("axis"))
      if (!a->Attribute("xyz")) a->SetAttribute("xyz", "1 0 0");
  // Files assembled by xacro often define the same robot-level material twice
  // (arm and gripper both define "black"); urdfdom rejects any repeated name. Drop
  // exact repeats; a name defined twice with different content is still an error.
  {
    std::map<std::string, std::string> materials;
    for (TiXmlElement* m = doc.RootElement()->FirstChildElement("material"); m;) {
      TiXmlElement* next = m->NextSiblingElement("material");
      TiXmlPrinter p;
      m->Accept(&p);
      const auto inserted = materials.emplace(m->Attribute("name"), p.CStr());
      if (!inserted.second && inserted.first->second == p.CStr()) doc.RootElement()->RemoveChild(m);
      m = next;
    }
  }
  std::string normalised_xml;
  {
    TiXmlPrinter printer;
    doc.Accept(&printer);
    normalised_xml = printer.CStr();
  }
  // Free this DOM before urdfdom builds its own: on a large file the two together double the
  // peak memory, and the allocator reuses these pages instead of faulting in new ones.
  doc.Clear();

  ::urdf::ModelInterfaceSharedPtr model;
  std::string urdfdom_messages;
  {
    std::lock_guard<std::mutex> lock(urdfdomMutex());
    CapturingOutputHandler handler;
    console_bridge::useOutputHandler(&handler);
    try {
      model = ::urdf::parseURDF(normalised_xml);
    } catch (const std::exception& e) {
      handler.messages += e.what();
      model.reset();
    }
    console_bridge::restorePreviousOutputHandler();
    urdfdom_messages = handler.messages;
  }
  KINEGRAD_CHECK(model != nullptr, FileError, context, ": urdfdom rejected the file: ",
                 urdfdom_messages.empty() ? std::string("(no reason given)") : urdfdom_messages);

  ModelBuilder<double> builder(model->getName(), context);
  std::vector<std::pair<std::string, std::vector<Visual>>> link_visuals;
  for (const std::string& name : names.links) {
    ::urdf::LinkConstSharedPtr link = model->getLink(name);
    KINEGRAD_CHECK(link != nullptr, FileError, context, ": urdfdom lost link '", name, "'");
    builder.addLink(name);
    link_visuals.emplace_back(name, convertVisuals(*link, *model));
  }
  for (const std::string& name : names.joints) {
    ::urdf::JointConstSharedPtr j = model->getJoint(name);
    KINEGRAD_CHECK(j != nullptr, FileError, context, ": urdfdom lost joint '", name, "'");
    JointSpec<double> s;
    s.name = name;
    s.type = convertType(j->type);
    s.parent = j->parent_link_name;
    s.child = j->child_link_name;
    s.parent_T_joint = toTransform(j->parent_to_joint_origin_transform);
    s.axis = toEigen(j->axis);
    if (j->limits) {
      s.velocity_limit = j->limits->velocity;
      s.effort_limit = j->limits->effort;
      if (s.type == JointType::Revolute || s.type == JointType::Prismatic) {
        s.has_position_limits = true;
        s.lower = j->limits->lower;
        s.upper = j->limits->upper;
      }
    }
    if (j->mimic) {
      s.mimic_of = j->mimic->joint_name;
      s.multiplier = j->mimic->multiplier;
      s.offset = j->mimic->offset;
    }
    builder.addJoint(s);
  }
  UrdfModel out{builder.build(), GeometryModel{}, {}};
  // Visuals in the Model's link order (the builder orders links depth-first); a hash map keeps
  // this linear in the number of links.
  std::unordered_map<std::string, const std::vector<Visual>*> visuals_of;
  for (const auto& lv : link_visuals) visuals_of.emplace(lv.first, &lv.second);
  for (int li = 0; li < out.model.numLinks(); ++li)
    for (const Visual& v : *visuals_of.at(out.model.link(li).name)) {
      if (v.shape == Visual::Shape::Mesh)
        out.warnings.push_back(context + ": link '" + out.model.link(li).name + "': mesh visual '" + v.mesh_filename +
                               "' is kept by file name only (meshes are never opened, the scene renderer skips them)");
      out.geometry.addVisual(li, v);
    }
  return out;
}

}  // namespace urdf_loader
}  // namespace detail

/// Loads a URDF document held in memory, with its visuals. `context` names it in
/// error messages. Throws FileError for any malformed, unsupported or inconsistent input.
inline UrdfModel loadUrdfStringWithGeometry(const std::string& xml, const std::string& context = "<string>") {
  return detail::urdf_loader::loadValidated(xml, context);
}

/// Loads a URDF file with its visuals. Throws IoError (message starting with the
/// path) when the file cannot be read, FileError when its content is invalid.
inline UrdfModel loadUrdfWithGeometry(const std::string& path) {
  return detail::urdf_loader::loadValidated(kinegrad::detail::readRegularFile(path), path);
}

/// Loads a URDF document held in memory into a Model (the visuals are dropped).
inline Model<double> loadUrdfString(const std::string& xml, const std::string& context = "<string>") {
  return loadUrdfStringWithGeometry(xml, context).model;
}

/// Loads a URDF file into a Model (the visuals are dropped).
inline Model<double> loadUrdf(const std::string& path) { return loadUrdfWithGeometry(path).model; }

}  // namespace kinegrad
