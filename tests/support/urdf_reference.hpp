#pragma once
// The kinematic tree as a URDF describes it, read here with TinyXML,
// independently of kinegrad, following docs/kinematics.md: links and joints in
// depth-first pre-order from the root, siblings in file order; coordinates are
// the moving, non-mimic joints in that order; a mimic of a mimic composes to
// its independent master. Needs urdfdom's TinyXML (KINEGRAD_TEST_HAVE_URDF).

#include <tinyxml.h>

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

namespace kgtest {

struct ReferenceJoint {
  std::string name, type, parent, child, mimic;
  double multiplier = 1.0, offset = 0.0;
};

struct ReferenceRobot {
  std::string name, root;
  std::map<std::string, ReferenceJoint> joints;
  std::vector<std::string> links_dfs, joints_dfs, coordinates;
  std::map<std::string, int> coordinate_of;

  bool moving(const std::string& j) const { return joints.at(j).type != "fixed"; }
  /// The independent joint a joint follows and d(value)/d(q_master), composing mimic chains.
  std::pair<std::string, double> master(const std::string& j) const {
    const ReferenceJoint& r = joints.at(j);
    if (r.mimic.empty()) return {j, 1.0};
    const auto m = master(r.mimic);
    return {m.first, r.multiplier * m.second};
  }
  /// The value of joint j at configuration q.
  double value(const std::string& j, const Eigen::VectorXd& q) const {
    const ReferenceJoint& r = joints.at(j);
    if (!moving(j)) return 0.0;
    if (r.mimic.empty()) return q[coordinate_of.at(j)];
    return r.multiplier * value(r.mimic, q) + r.offset;
  }
};

inline ReferenceRobot referenceRobot(const std::string& xml) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  REQUIRE(!doc.Error());
  const TiXmlElement* robot = doc.RootElement();
  ReferenceRobot out;
  out.name = robot->Attribute("name");
  std::vector<std::string> links;
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    links.push_back(l->Attribute("name"));
  std::map<std::string, std::vector<std::string>> children;  // link -> joints, file order
  std::map<std::string, bool> has_parent;
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    ReferenceJoint r;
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

}  // namespace kgtest
