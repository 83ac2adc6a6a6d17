// Kinematics: Model/ModelBuilder/Data, forward kinematics, analytic Jacobians.
// The analytic Jacobians are checked against dual-number Jacobians through FK
// and against finite differences, on hand-built robots, the URDF fixtures
// (iiwa14, a tree with a mimic gripper, oblique/prismatic axes with a mimic
// chain) and seeded random trees, at ordinary and singular poses.

#include <catch2/catch.hpp>

#include <Eigen/SVD>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/spatial/sincos.hpp"
#include "support/eigen_matchers.hpp"
#include "support/random.hpp"

#if defined(KINEGRAD_TEST_HAVE_URDF)
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#endif

namespace {

using kinegrad::Data;
using kinegrad::JointType;
using kinegrad::Matrix3X;
using kinegrad::Matrix6X;
using kinegrad::Model;
using kinegrad::ModelBuilder;
using kinegrad::ReferenceFrame;
using kinegrad::RigidTransform;
using AD = kinegrad::Dual<double, Eigen::Dynamic>;

RigidTransform<double> xyzRpy(double x, double y, double z, double r, double p, double yaw) {
  return RigidTransform<double>::fromXyzRpy(Eigen::Vector3d(x, y, z), Eigen::Vector3d(r, p, yaw));
}

/// The 2-link planar arm (lengths l1, l2) with a fixed tool link at the tip.
Model<double> planarArm(double l1 = 1.0, double l2 = 0.5) {
  ModelBuilder<double> b("planar");
  b.addLink("base").addLink("upper").addLink("fore").addLink("tool");
  b.addJoint("shoulder", JointType::Revolute, "base", "upper", RigidTransform<double>(), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("elbow", JointType::Revolute, "upper", "fore", xyzRpy(l1, 0, 0, 0, 0, 0), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("tool_mount", JointType::Fixed, "fore", "tool", xyzRpy(l2, 0, 0, 0, 0, 0));
  return b.build();
}

Eigen::Vector3d randomUnitishAxis(std::mt19937& rng) {
  const int kind = std::uniform_int_distribution<int>(0, 4)(rng);
  if (kind < 3) return Eigen::Vector3d::Unit(kind);
  Eigen::Vector3d a = kgtest::uniformVector(rng, 3, -2.0, 2.0);
  if (a.norm() < 0.1) a.x() += 1.0;
  return a;  // oblique and non-unit: the builder normalises it
}

/// A random tree of `n` joints: random parents, joint types, origins (general
/// and 90°-multiple rpy), axes (coordinate and oblique), mimic joints and
/// extra frames. Deterministic for a given rng state.
Model<double> randomTree(std::mt19937& rng, int n) {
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

Eigen::VectorXd randomConfiguration(std::mt19937& rng, const Model<double>& m) {
  Eigen::VectorXd q(m.nq());
  for (int i = 0; i < m.nq(); ++i) {
    const double lo = std::isfinite(m.lowerLimits()[i]) ? m.lowerLimits()[i] : -4.0;
    const double hi = std::isfinite(m.upperLimits()[i]) ? m.upperLimits()[i] : 4.0;
    q[i] = kgtest::uniform(rng, lo, hi);
  }
  return q;
}

Eigen::Vector3d vee(const Eigen::Matrix3d& W) {
  return 0.5 * Eigen::Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1));
}

/// The world-aligned 6×nq Jacobian of a link (frame < 0) or extra frame from
/// dual numbers through forward kinematics: v = ∂p/∂q_i, [ω]x = (∂R/∂q_i) Rᵀ.
Matrix6X<double> dualJacobian(const Model<double>& m, const Eigen::VectorXd& q, int link, int frame) {
  const Model<AD> mad = m.cast<AD>();
  Data<AD> d(mad);
  const int n = m.nq();
  Eigen::Matrix<AD, Eigen::Dynamic, 1> qad(n);
  for (int i = 0; i < n; ++i) qad[i] = AD(q[i], i, n);
  kinegrad::forwardKinematics(mad, d, qad);
  const RigidTransform<AD>& T = frame >= 0 ? d.world_T_frame[frame] : d.world_T_link[link];
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = T.R(r, c).a;
  Matrix6X<double> J = Matrix6X<double>::Zero(6, n);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d dR;
    for (int r = 0; r < 3; ++r) {
      J(r, i) = T.t[r].v.size() ? T.t[r].v[i] : 0.0;
      for (int c = 0; c < 3; ++c) dR(r, c) = T.R(r, c).v.size() ? T.R(r, c).v[i] : 0.0;
    }
    J.block<3, 1>(3, i) = vee(dR * R.transpose());
  }
  return J;
}

/// The same from central differences of forwardKinematics in double.
Matrix6X<double> numericJacobian(const Model<double>& m, const Eigen::VectorXd& q, int link, int frame) {
  Data<double> d(m);
  auto pose = [&](const Eigen::VectorXd& x) {
    kinegrad::forwardKinematics(m, d, x);
    const RigidTransform<double>& T = frame >= 0 ? d.world_T_frame[frame] : d.world_T_link[link];
    Eigen::Matrix<double, 12, 1> out;
    out.head<3>() = T.t;
    out.tail<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(T.R.data());
    return out;
  };
  const Eigen::MatrixXd Jn = kinegrad::centralDifferenceJacobian(pose, q, 1e-3, 4);
  kinegrad::forwardKinematics(m, d, q);
  const Eigen::Matrix3d R = frame >= 0 ? d.world_T_frame[frame].R : d.world_T_link[link].R;
  Matrix6X<double> J(6, m.nq());
  for (int i = 0; i < m.nq(); ++i) {
    J.block<3, 1>(0, i) = Jn.block<3, 1>(0, i);
    const Eigen::Matrix3d dR = Eigen::Map<const Eigen::Matrix3d>(Jn.col(i).tail<9>().data());
    J.block<3, 1>(3, i) = vee(dR * R.transpose());
  }
  return J;
}

/// Checks every link and frame Jacobian of `m` at q: analytic (all three
/// reference frames) vs dual vs finite differences; point Jacobians too.
void checkAllJacobians(const Model<double>& m, const Eigen::VectorXd& q) {
  Data<double> d(m);
  kinegrad::forwardKinematics(m, d, q);
  const int total = m.numLinks() + m.numFrames();
  for (int k = 0; k < total; ++k) {
    const int link = k < m.numLinks() ? k : -1;
    const int frame = k < m.numLinks() ? -1 : k - m.numLinks();
    INFO("robot " << m.name() << ", " << (frame < 0 ? "link " + m.link(link).name : "frame " + m.frame(frame).name)
                  << ", q = " << q.transpose());
    const RigidTransform<double>& T = frame >= 0 ? d.world_T_frame[frame] : d.world_T_link[link];
    auto analytic = [&](ReferenceFrame rf) {
      return frame >= 0 ? kinegrad::frameJacobian(m, d, frame, rf) : kinegrad::linkJacobian(m, d, link, rf);
    };
    const Matrix6X<double> J = analytic(ReferenceFrame::WorldAligned);
    const Matrix6X<double> Jd = dualJacobian(m, q, link, frame);
    const Matrix6X<double> Jn = numericJacobian(m, q, link, frame);
    CHECK_THAT(J, kgtest::isApprox(Jd, 1e-12, 1e-12));
    CHECK_THAT(J, kgtest::isApprox(Jn, 1e-7, 1e-7));
    // Local: the same twist in frame axes. World: the spatial twist, v_O = v − ω × p.
    Matrix6X<double> J_local(6, m.nq()), J_world(6, m.nq());
    J_local << T.R.transpose() * J.topRows<3>(), T.R.transpose() * J.bottomRows<3>();
    for (int i = 0; i < m.nq(); ++i) {
      const Eigen::Vector3d w = J.block<3, 1>(3, i);
      J_world.block<3, 1>(0, i) = J.block<3, 1>(0, i) - w.cross(T.t);
      J_world.block<3, 1>(3, i) = w;
    }
    CHECK_THAT(analytic(ReferenceFrame::Local), kgtest::isApprox(J_local, 1e-12, 1e-12));
    CHECK_THAT(analytic(ReferenceFrame::World), kgtest::isApprox(J_world, 1e-12, 1e-12));
  }
  // A point on every link: pointPosition/pointJacobian vs the frame Jacobian shifted to the point.
  for (int l = 0; l < m.numLinks(); ++l) {
    const Eigen::Vector3d p_link(0.1, -0.2, 0.05);
    Matrix3X<double> Jp;
    const Eigen::Vector3d p = kinegrad::pointPosition(m, d, l, p_link, &Jp);
    CHECK_THAT(p, kgtest::isApprox(d.world_T_link[l] * p_link, 1e-14, 1e-14));
    const Matrix6X<double> J = kinegrad::linkJacobian(m, d, l);
    Matrix3X<double> expected(3, m.nq());
    for (int i = 0; i < m.nq(); ++i)
      expected.col(i) = J.block<3, 1>(0, i) + Eigen::Vector3d(J.block<3, 1>(3, i)).cross(p - d.world_T_link[l].t);
    CHECK_THAT(Jp, kgtest::isApprox(expected, 1e-12, 1e-12));
  }
}

}  // namespace

TEST_CASE("forward kinematics of the planar arm matches hand-computed poses", "[kinematics]") {
  const Model<double> m = planarArm(1.0, 0.5);
  REQUIRE(m.nq() == 2);
  Data<double> d(m);
  for (const auto& q2 : {Eigen::Vector2d(0, 0), Eigen::Vector2d(kinegrad::kPi / 2, 0), Eigen::Vector2d(0.3, -1.1),
                         Eigen::Vector2d(-2.0, 2.5)}) {
    kinegrad::forwardKinematics(m, d, q2);
    const double a = q2[0], b = q2[0] + q2[1];
    INFO("q = " << q2.transpose());
    const int tool = m.linkIndex("tool"), fore = m.linkIndex("fore");
    CHECK_THAT(d.world_T_link[fore].t, kgtest::isApprox(Eigen::Vector3d(std::cos(a), std::sin(a), 0), 1e-15));
    CHECK_THAT(d.world_T_link[tool].t,
               kgtest::isApprox(Eigen::Vector3d(std::cos(a) + 0.5 * std::cos(b), std::sin(a) + 0.5 * std::sin(b), 0),
                                1e-15));
    Eigen::Matrix3d Rz;
    Rz << std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b), 0, 0, 0, 1;
    CHECK_THAT(d.world_T_link[tool].R, kgtest::isApprox(Rz, 1e-15));
    // The analytic planar Jacobian of the tool point.
    const Matrix6X<double> J = kinegrad::linkJacobian(m, d, tool);
    Matrix6X<double> expected = Matrix6X<double>::Zero(6, 2);
    expected.col(0) << -std::sin(a) - 0.5 * std::sin(b), std::cos(a) + 0.5 * std::cos(b), 0, 0, 0, 1;
    expected.col(1) << -0.5 * std::sin(b), 0.5 * std::cos(b), 0, 0, 0, 1;
    CHECK_THAT(J, kgtest::isApprox(expected, 1e-15));
  }
}

TEST_CASE("forward kinematics of prismatic and rotated-origin chains", "[kinematics]") {
  ModelBuilder<double> b("slider");
  b.addLink("base").addLink("carriage").addLink("arm");
  b.addJoint("slide", JointType::Prismatic, "base", "carriage", xyzRpy(0, 0, 1, 0, 0, kinegrad::kPi / 2),
             Eigen::Vector3d(2, 0, 0), -1, 1);  // non-unit axis along x (normalised)
  b.addJoint("turn", JointType::Revolute, "carriage", "arm", xyzRpy(0.5, 0, 0, kinegrad::kPi / 2, 0, 0), Eigen::Vector3d::UnitZ(),
             -3, 3);
  const Model<double> m = b.build();
  Data<double> d(m);
  kinegrad::forwardKinematics(m, d, Eigen::Vector2d(0.25, 0.4));
  // Carriage: origin (0, 0, 1) rotated by yaw 90°, then slides 0.25 along its x = world y.
  CHECK_THAT(d.world_T_link[1].t, kgtest::isApprox(Eigen::Vector3d(0, 0.25, 1), 1e-15));
  // Arm origin: 0.5 along the carriage x (world y) from the carriage.
  CHECK_THAT(d.world_T_link[2].t, kgtest::isApprox(Eigen::Vector3d(0, 0.75, 1), 1e-15));
  // Arm axes: Rz(90°) · Rx(90°) · Rz(0.4).
  const Eigen::Matrix3d expected = kinegrad::rotationFromRpy(0.0, 0.0, kinegrad::kPi / 2) *
                                   kinegrad::rotationFromRpy(kinegrad::kPi / 2, 0.0, 0.0) *
                                   kinegrad::rotationFromRpy(0.0, 0.0, 0.4);
  CHECK_THAT(d.world_T_link[2].R, kgtest::isApprox(expected, 1e-15));
  CHECK_THAT(d.world_T_joint[1].t, kgtest::isApprox(d.world_T_link[2].t, 1e-15));
}

TEST_CASE("90-degree origins are snapped to exact signed permutations", "[kinematics]") {
  ModelBuilder<double> b("perm");
  b.addLink("a").addLink("b").addLink("c");
  b.addJoint("j1", JointType::Revolute, "a", "b", xyzRpy(0.1, 0.2, 0.3, kinegrad::kPi / 2, 0, kinegrad::kPi), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("j2", JointType::Revolute, "b", "c", xyzRpy(0, 0, 0.1, 0.3, 0, 0), Eigen::Vector3d::UnitZ(), -3, 3);
  const Model<double> m = b.build();
  CHECK(m.joint(0).origin_rotation_kind == kinegrad::RotationKind::SignedPermutation);
  CHECK(m.joint(1).origin_rotation_kind == kinegrad::RotationKind::General);
  const Eigen::Matrix3d R = m.joint(0).parent_T_joint.R;
  CHECK_THAT(R, kgtest::isApprox(kinegrad::rotationFromRpy(kinegrad::kPi / 2, 0.0, kinegrad::kPi), 1e-15));
  for (int i = 0; i < 9; ++i) CHECK((R.data()[i] == 0.0 || std::abs(R.data()[i]) == 1.0));
  // FK with the permutation shortcut equals the general composition.
  Data<double> d(m);
  const Eigen::Vector2d q(0.7, -0.3);
  kinegrad::forwardKinematics(m, d, q);
  const RigidTransform<double> expected =
      m.joint(0).parent_T_joint * RigidTransform<double>::fromRotation(kinegrad::rotationFromRpy(0.0, 0.0, q[0])) *
      m.joint(1).parent_T_joint * RigidTransform<double>::fromRotation(kinegrad::rotationFromRpy(0.0, 0.0, q[1]));
  CHECK_THAT(d.world_T_link[2].R, kgtest::isApprox(expected.R, 1e-15));
  CHECK_THAT(d.world_T_link[2].t, kgtest::isApprox(expected.t, 1e-15));
}

TEST_CASE("sinCos agrees with std::sin and std::cos", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  double worst = 0;
  for (int k = 0; k < 20000; ++k) {
    const double x = k < 10000 ? kgtest::uniform(rng, -7.0, 7.0) : kgtest::uniform(rng, -2e4, 2e4);
    double s, c;
    kinegrad::sinCos(x, s, c);
    worst = std::max({worst, std::abs(s - std::sin(x)), std::abs(c - std::cos(x))});
  }
  CHECK(worst < 4e-16);
  for (double x : {0.0, -0.0, kinegrad::kPi / 4, kinegrad::kPi / 2, kinegrad::kPi, -kinegrad::kPi, 1e6, -3e7}) {
    double s, c;
    kinegrad::sinCos(x, s, c);
    CHECK(std::abs(s - std::sin(x)) < 4e-16);
    CHECK(std::abs(c - std::cos(x)) < 4e-16);
  }
  double s, c;
  kinegrad::sinCos(std::numeric_limits<double>::quiet_NaN(), s, c);
  CHECK((std::isnan(s) && std::isnan(c)));
}

TEST_CASE("linkPlacement equals forwardKinematics on random trees", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 10; ++trial) {
    const Model<double> m = randomTree(rng, 12);
    Data<double> d(m);
    const Eigen::VectorXd q = randomConfiguration(rng, m);
    kinegrad::forwardKinematics(m, d, q);
    for (int l = 0; l < m.numLinks(); ++l) {
      const RigidTransform<double> T = kinegrad::linkPlacement(m, q, l);
      CHECK_THAT(T.R, kgtest::isApprox(d.world_T_link[l].R, 1e-13));
      CHECK_THAT(T.t, kgtest::isApprox(d.world_T_link[l].t, 1e-13));
    }
  }
}

TEST_CASE("analytic Jacobians agree with dual and finite-difference Jacobians on random trees", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 12; ++trial) {
    const Model<double> m = randomTree(rng, 3 + trial);
    checkAllJacobians(m, randomConfiguration(rng, m));
    checkAllJacobians(m, Eigen::VectorXd::Zero(m.nq()));  // zero angles: aligned, often singular
  }
}

TEST_CASE("point-set and frame-position Jacobians stack the point Jacobians", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  const Model<double> m = randomTree(rng, 8);
  Data<double> d(m);
  kinegrad::forwardKinematics(m, d, randomConfiguration(rng, m));
  const std::vector<int> links{m.numLinks() - 1, 0, m.numLinks() / 2, m.numLinks() - 1};
  const Eigen::MatrixXd pts = kgtest::uniformMatrix(rng, 3, 4, -0.5, 0.5);
  Matrix3X<double> world;
  Eigen::MatrixXd J;
  kinegrad::pointSetPositions(m, d, links, pts, world, &J);
  REQUIRE(J.rows() == 12);
  REQUIRE(J.cols() == m.nq());
  for (int k = 0; k < 4; ++k) {
    Matrix3X<double> Jk;
    const Eigen::Vector3d p = kinegrad::pointPosition(m, d, links[k], Eigen::Vector3d(pts.col(k)), &Jk);
    CHECK_THAT(world.col(k), kgtest::isApprox(p, 1e-15));
    CHECK_THAT(J.middleRows(3 * k, 3), kgtest::isApprox(Jk, 1e-15));
  }
  std::vector<int> frames{2, 0, 1};
  Eigen::MatrixXd Jf;
  kinegrad::framePositions(m, d, frames, world, &Jf);
  for (int k = 0; k < 3; ++k) {
    CHECK_THAT(world.col(k), kgtest::isApprox(d.world_T_frame[frames[k]].t, 1e-15));
    CHECK_THAT(Jf.middleRows(3 * k, 3), kgtest::isApprox(kinegrad::frameJacobian(m, d, frames[k]).topRows<3>(), 1e-15));
  }
  // Size and index errors.
  CHECK_THROWS_AS(kinegrad::pointSetPositions(m, d, links, Eigen::MatrixXd(3, 3), world, &J), kinegrad::SizeError);
  CHECK_THROWS_AS(kinegrad::pointSetPositions(m, d, std::vector<int>{m.numLinks()}, Eigen::MatrixXd(3, 1), world),
                  kinegrad::LookupError);
  CHECK_THROWS_AS(kinegrad::framePositions(m, d, std::vector<int>{7}, world), kinegrad::LookupError);
}

TEST_CASE("mimic joints fold into their master's column with the multiplier", "[kinematics]") {
  ModelBuilder<double> b("mimic");
  b.addLink("base").addLink("a").addLink("b").addLink("c");
  b.addJoint("master", JointType::Revolute, "base", "a", RigidTransform<double>(), Eigen::Vector3d::UnitZ(), -3, 3);
  kinegrad::JointSpec<double> s;
  s.name = "follower";
  s.type = JointType::Revolute;
  s.parent = "a";
  s.child = "b";
  s.parent_T_joint = xyzRpy(1, 0, 0, 0, 0, 0);
  s.axis = Eigen::Vector3d::UnitZ();
  s.has_position_limits = true;
  s.lower = -3;
  s.upper = 3;
  s.mimic_of = "master";
  s.multiplier = 2.0;
  s.offset = 0.5;
  b.addJoint(s);
  b.addJoint("tip", JointType::Fixed, "b", "c", xyzRpy(1, 0, 0, 0, 0, 0));
  const Model<double> m = b.build();
  REQUIRE(m.nq() == 1);
  CHECK(m.coordinateIndex("master") == 0);
  CHECK_THROWS_AS(m.coordinateIndex("follower"), kinegrad::LookupError);
  Data<double> d(m);
  const double q = 0.3;
  kinegrad::forwardKinematics(m, d, Eigen::VectorXd::Constant(1, q));
  CHECK(d.joint_value[1] == Approx(2 * q + 0.5));
  // Tip at (cos q + cos(3q + 0.5), sin q + sin(3q + 0.5)); its Jacobian column is d/dq.
  const double a = q, bb = 3 * q + 0.5;
  CHECK_THAT(d.world_T_link[3].t, kgtest::isApprox(Eigen::Vector3d(std::cos(a) + std::cos(bb), std::sin(a) + std::sin(bb), 0), 1e-15));
  const Matrix6X<double> J = kinegrad::linkJacobian(m, d, 3);
  Eigen::Matrix<double, 6, 1> expected;
  expected << -std::sin(a) - 3 * std::sin(bb), std::cos(a) + 3 * std::cos(bb), 0, 0, 0, 3;
  CHECK_THAT(J, kgtest::isApprox(expected, 1e-14));
}

TEMPLATE_TEST_CASE("every kinematics algorithm compiles and agrees for float, double and dual", "[kinematics]", float,
                   double, (kinegrad::Dual<double, 3>)) {
  using S = TestType;
  KGTEST_SEEDED_RNG(rng);
  const Model<double> md = randomTree(rng, 7);
  const Model<S> m = md.template cast<S>();
  Data<S> d(m);
  Data<double> dd(md);
  const Eigen::VectorXd q = randomConfiguration(rng, md);
  const Eigen::Matrix<S, Eigen::Dynamic, 1> qs = q.template cast<S>();
  kinegrad::forwardKinematics(m, d, qs);
  kinegrad::forwardKinematicsUnchecked(m, d, qs);
  kinegrad::forwardKinematics(md, dd, q);
  const double tol = std::is_same<S, float>::value ? 2e-5 : 1e-13;
  auto val = [](const auto& M) {
    Eigen::MatrixXd out(M.rows(), M.cols());
    for (Eigen::Index r = 0; r < M.rows(); ++r)
      for (Eigen::Index c = 0; c < M.cols(); ++c) out(r, c) = kinegrad::value(M(r, c));
    return out;
  };
  const int last = m.numLinks() - 1;
  CHECK_THAT(val(d.world_T_link[last].t), kgtest::isApprox(dd.world_T_link[last].t, tol));
  CHECK_THAT(val(kinegrad::linkPlacement(m, qs, last).R), kgtest::isApprox(dd.world_T_link[last].R, tol));
  for (auto rf : {ReferenceFrame::WorldAligned, ReferenceFrame::Local, ReferenceFrame::World}) {
    CHECK_THAT(val(kinegrad::linkJacobian(m, d, last, rf)), kgtest::isApprox(kinegrad::linkJacobian(md, dd, last, rf), tol));
    CHECK_THAT(val(kinegrad::frameJacobian(m, d, 0, rf)), kgtest::isApprox(kinegrad::frameJacobian(md, dd, 0, rf), tol));
  }
  Matrix3X<S> Jp, world;
  const kinegrad::Vector3<S> p_link(S(0.1), S(0.2), S(0.3));
  kinegrad::pointJacobian(m, d, last, p_link, Jp);
  Matrix3X<double> Jpd;
  kinegrad::pointJacobian(md, dd, last, Eigen::Vector3d(0.1, 0.2, 0.3), Jpd);
  CHECK_THAT(val(Jp), kgtest::isApprox(Jpd, tol));
  kinegrad::MatrixX<S> Jset;
  kinegrad::pointSetPositions(m, d, std::vector<int>{last, 0}, Eigen::Matrix<S, 3, 2>::Zero(), world, &Jset);
  kinegrad::framePositions(m, d, std::vector<int>{0, 1}, world, &Jset);
  kinegrad::updateFramePlacements(m, d);
  CHECK(Jset.rows() == 6);
}

TEST_CASE("virtual-link frame translations carry dual derivatives", "[kinematics]") {
  // d(world position of a frame)/d(its translation parameter) = world_R_parent_link,
  // the case differentiable-robot-model gets wrong for fixed-joint translations.
  using AD3 = kinegrad::Dual<double, 3>;
  KGTEST_SEEDED_RNG(rng);
  const Model<double> md = randomTree(rng, 6);
  Model<AD3> m = md.cast<AD3>();
  const int f = 1;
  const int parent = m.frame(f).parent_link;
  const Eigen::Vector3d t0 = kgtest::uniformVector(rng, 3, -0.3, 0.3);
  RigidTransform<AD3> link_T_frame = m.frame(f).link_T_frame;
  for (int k = 0; k < 3; ++k) link_T_frame.t[k] = AD3(t0[k], k);
  m = kinegrad::withFramePlacement(m, f, link_T_frame);
  Data<AD3> d(m);
  const Eigen::VectorXd q = randomConfiguration(rng, md);
  kinegrad::forwardKinematics(m, d, q.cast<AD3>().eval());
  Eigen::Matrix3d J_p_t, R_parent;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      J_p_t(r, c) = d.world_T_frame[f].t[r].v[c];
      R_parent(r, c) = d.world_T_link[parent].R(r, c).a;
    }
  CHECK_THAT(J_p_t, kgtest::isApprox(R_parent, 1e-14));
  // And the frame's q-Jacobian is unaffected by the dual parameter.
  Model<double> m2 = md;
  m2 = kinegrad::withFramePlacement(m2, f, RigidTransform<double>(md.frame(f).link_T_frame.R, t0));
  Data<double> d2(m2);
  kinegrad::forwardKinematics(m2, d2, q);
  for (int r = 0; r < 3; ++r) CHECK(d.world_T_frame[f].t[r].a == Approx(d2.world_T_frame[f].t[r]).margin(1e-14));
}

TEST_CASE("two threads with their own Data never interfere", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  const Model<double> m = randomTree(rng, 15);
  std::vector<Eigen::VectorXd> qs;
  for (int k = 0; k < 200; ++k) qs.push_back(randomConfiguration(rng, m));
  const int link = m.numLinks() - 1;
  auto run = [&](size_t begin, size_t step, std::vector<Matrix6X<double>>& out) {
    Data<double> d(m);
    for (size_t k = begin; k < qs.size(); k += step) {
      kinegrad::forwardKinematics(m, d, qs[k]);
      out[k] = kinegrad::linkJacobian(m, d, link);
      out[k].conservativeResize(6, m.nq() + 1);
      out[k].col(m.nq()) << d.world_T_link[link].t, d.world_T_frame[0].t;
    }
  };
  std::vector<Matrix6X<double>> serial(qs.size()), a(qs.size()), b(qs.size());
  run(0, 1, serial);
  std::thread t1([&] { run(0, 2, a); });
  std::thread t2([&] { run(1, 2, b); });
  t1.join();
  t2.join();
  for (size_t k = 0; k < qs.size(); ++k) CHECK(((k % 2 == 0 ? a[k] : b[k]) - serial[k]).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("bad inputs to kinematics algorithms throw kinegrad errors", "[kinematics]") {
  const Model<double> m = planarArm();
  Data<double> d(m);
  CHECK_THROWS_AS(kinegrad::forwardKinematics(m, d, Eigen::VectorXd::Zero(3)), kinegrad::SizeError);
  CHECK_THROWS_WITH(kinegrad::forwardKinematics(m, d, Eigen::VectorXd::Zero(3)),
                    Catch::Contains("expected 2") && Catch::Contains("got 3"));
  CHECK_THROWS_AS(kinegrad::forwardKinematics(m, d, Eigen::Vector2d(0, NAN)), kinegrad::ValueError);
  CHECK_THROWS_WITH(kinegrad::forwardKinematics(m, d, Eigen::Vector2d(INFINITY, 0)), Catch::Contains("shoulder"));
  CHECK_THROWS_AS(kinegrad::linkPlacement(m, Eigen::Vector2d(0, 0), 9), kinegrad::LookupError);
  std::mt19937 other_rng(1);
  const Model<double> other = randomTree(other_rng, 4);
  Data<double> wrong(other);
  CHECK_THROWS_AS(kinegrad::forwardKinematics(m, wrong, Eigen::Vector2d(0, 0)), kinegrad::SizeError);
  kinegrad::forwardKinematics(m, d, Eigen::Vector2d(0, 0));
  CHECK_THROWS_AS(kinegrad::linkJacobian(m, d, -1), kinegrad::LookupError);
  CHECK_THROWS_AS(kinegrad::linkJacobian(m, wrong, 1), kinegrad::SizeError);
  CHECK_THROWS_AS(kinegrad::frameJacobian(m, d, 0), kinegrad::LookupError);
  CHECK_THROWS_AS(kinegrad::pointPosition(m, d, 1, Eigen::VectorXd::Zero(2)), kinegrad::SizeError);
  CHECK(std::string(kinegrad::toString(ReferenceFrame::WorldAligned)) == "world-aligned");
}

TEST_CASE("ModelBuilder rejects invalid trees with named problems", "[kinematics]") {
  auto chain = [](const std::string& axis_case) {
    ModelBuilder<double> b("bad", "ctx");
    b.addLink("a").addLink("b");
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    if (axis_case == "zero") axis.setZero();
    b.addJoint("j", JointType::Revolute, "a", "b", RigidTransform<double>(), axis, -1, 1);
    return b.build();
  };
  CHECK_THROWS_WITH(chain("zero"), Catch::Contains("ctx") && Catch::Contains("zero axis"));
  CHECK_NOTHROW(chain("ok"));
  ModelBuilder<double> dup("dup");
  dup.addLink("a");
  CHECK_THROWS_AS(dup.addLink("a"), kinegrad::FileError);
  ModelBuilder<double> roots("roots");
  roots.addLink("a").addLink("b");
  CHECK_THROWS_WITH(roots.build(), Catch::Contains("2 root links"));
  ModelBuilder<double> cyc("cycle");
  cyc.addLink("a").addLink("b").addLink("c");
  kinegrad::JointSpec<double> s1, s2;
  s1.name = "m1";
  s1.type = JointType::Continuous;
  s1.parent = "a";
  s1.child = "b";
  s1.mimic_of = "m2";
  s2 = s1;
  s2.name = "m2";
  s2.parent = "b";
  s2.child = "c";
  s2.mimic_of = "m1";
  cyc.addJoint(s1).addJoint(s2);
  CHECK_THROWS_WITH(cyc.build(), Catch::Contains("cycle"));
}

#if defined(KINEGRAD_TEST_HAVE_URDF)
namespace {
Model<double> fixture(const std::string& name) {
  return kinegrad::loadUrdf(std::string(KINEGRAD_SOURCE_DIR) + "/tests/support/urdf/" + name);
}
}  // namespace

TEST_CASE("analytic Jacobians agree with dual and finite differences on the URDF fixtures", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  std::vector<Model<double>> robots{kinegrad::robots::iiwa14(), fixture("planar2.urdf"), fixture("tree_gripper.urdf"),
                                    fixture("oblique_prismatic.urdf")};
  for (Model<double>& m : robots) {
    m = kinegrad::withFrame(m, "virtual_link", m.numLinks() - 1, xyzRpy(0.05, -0.02, 0.1, 0.3, 0.2, 0.1));
    checkAllJacobians(m, Eigen::VectorXd::Zero(m.nq()));  // straight arm / zero angles: singular for the iiwa
    for (int k = 0; k < 3; ++k) checkAllJacobians(m, randomConfiguration(rng, m));
  }
}

TEST_CASE("the iiwa14 stands straight at q = 0 and its Jacobian is singular there", "[kinematics]") {
  const Model<double> m = kinegrad::robots::iiwa14();
  Data<double> d(m);
  kinegrad::forwardKinematics(m, d, Eigen::VectorXd::Zero(7));
  const int ee = m.linkIndex("iiwa_link_ee");
  CHECK_THAT(d.world_T_link[ee].t, kgtest::isApprox(Eigen::Vector3d(0, 0, 1.306), 1e-14));
  const Matrix6X<double> J = kinegrad::linkJacobian(m, d, ee);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  CHECK(svd.singularValues().minCoeff() < 1e-12);  // joints 1, 3, 5, 7 are collinear
}
#endif
