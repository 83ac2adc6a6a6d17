// Shared by test_kinematics.cpp and test_kinematics_dual.cpp: small hand-built robots, seeded
// random trees and configurations within the joint limits.
#pragma once

#include <cmath>
#include <random>
#include <string>

#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "support/random.hpp"

namespace kgtest {
namespace kin {

using kinegrad::JointType;
using kinegrad::Model;
using kinegrad::ModelBuilder;
using kinegrad::RigidTransform;

inline RigidTransform<double> xyzRpy(double x, double y, double z, double r, double p, double yaw) {
  return RigidTransform<double>::fromXyzRpy(Eigen::Vector3d(x, y, z), Eigen::Vector3d(r, p, yaw));
}

/// The 2-link planar arm (lengths l1, l2) with a fixed tool link at the tip.
inline Model<double> planarArm(double l1 = 1.0, double l2 = 0.5) {
  ModelBuilder<double> b("planar");
  b.addLink("base").addLink("upper").addLink("fore").addLink("tool");
  b.addJoint("shoulder", JointType::Revolute, "base", "upper", RigidTransform<double>(), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("elbow", JointType::Revolute, "upper", "fore", xyzRpy(l1, 0, 0, 0, 0, 0), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("tool_mount", JointType::Fixed, "fore", "tool", xyzRpy(l2, 0, 0, 0, 0, 0));
  return b.build();
}

inline Eigen::Vector3d randomUnitishAxis(std::mt19937& rng) {
  const int kind = std::uniform_int_distribution<int>(0, 4)(rng);
  if (kind < 3) return Eigen::Vector3d::Unit(kind);
  Eigen::Vector3d a = kgtest::uniformVector(rng, 3, -2.0, 2.0);
  if (a.norm() < 0.1) a.x() += 1.0;
  return a;  // oblique and non-unit: the builder normalises it
}

/// A random tree of `n` joints: random parents, joint types, origins (general
/// and 90°-multiple rpy), axes (coordinate and oblique), mimic joints and
/// extra frames. Deterministic for a given rng state.
inline Model<double> randomTree(std::mt19937& rng, int n) {
  ModelBuilder<double> b("random_tree");
  b.addLink("l0");
  std::vector<std::string> moving;
  for (int i = 1; i <= n; ++i) {
    const std::string link = "l" + std::to_string(i);
    b.addLink(link);
    kinegrad::JointSpec<double> s;
    s.name = "j" + std::to_string(i);
    s.parent = "l" + std::to_string(std::uniform_int_distribution<int>(0, i - 1)(rng));
    s.child = link;
    const int t = std::uniform_int_distribution<int>(0, 9)(rng);
    s.type = t < 5 ? JointType::Revolute : t < 7 ? JointType::Prismatic : t < 8 ? JointType::Continuous : JointType::Fixed;
    const Eigen::Vector3d xyz = kgtest::uniformVector(rng, 3, -0.4, 0.4);
    Eigen::Vector3d rpy = kgtest::uniformVector(rng, 3, -3.0, 3.0);
    if (std::uniform_int_distribution<int>(0, 1)(rng))
      for (int k = 0; k < 3; ++k) rpy[k] = kinegrad::kPi / 2 * std::uniform_int_distribution<int>(-2, 2)(rng);
    s.parent_T_joint = RigidTransform<double>::fromXyzRpy(xyz, rpy);
    s.axis = randomUnitishAxis(rng);
    s.has_position_limits = true;
    s.lower = -2.5;
    s.upper = 2.5;
    if (s.type != JointType::Fixed && !moving.empty() && std::uniform_int_distribution<int>(0, 4)(rng) == 0) {
      s.mimic_of = moving[std::uniform_int_distribution<size_t>(0, moving.size() - 1)(rng)];
      s.multiplier = kgtest::uniform(rng, -2.0, 2.0);
      s.offset = kgtest::uniform(rng, -0.5, 0.5);
    }
    if (s.type != JointType::Fixed) moving.push_back(s.name);
    b.addJoint(s);
  }
  Model<double> m = b.build();
  for (int f = 0; f < 3; ++f) {
    const int link = std::uniform_int_distribution<int>(0, m.numLinks() - 1)(rng);
    m = kinegrad::withFrame(m, "frame" + std::to_string(f), link,
                            RigidTransform<double>::fromXyzRpy(kgtest::uniformVector(rng, 3, -0.3, 0.3),
                                                               kgtest::uniformVector(rng, 3, -3.0, 3.0)));
  }
  return m;
}

inline Eigen::VectorXd randomConfiguration(std::mt19937& rng, const Model<double>& m) {
  Eigen::VectorXd q(m.nq());
  for (int i = 0; i < m.nq(); ++i) {
    const double lo = std::isfinite(m.lowerLimits()[i]) ? m.lowerLimits()[i] : -4.0;
    const double hi = std::isfinite(m.upperLimits()[i]) ? m.upperLimits()[i] : 4.0;
    q[i] = kgtest::uniform(rng, lo, hi);
  }
  return q;
}

}  // namespace kin
}  // namespace kgtest
