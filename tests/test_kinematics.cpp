// Kinematics: Model/ModelBuilder/Data, forward kinematics, analytic Jacobians on
// hand-built robots and seeded random trees: hand-computed poses, point-set and mimic
// Jacobians, threads, bad input. The checks against dual numbers and finite differences are
// in test_kinematics_dual.cpp (split to keep each translation unit small for the compiler).

#include <catch2/catch.hpp>

#include <Eigen/SVD>
#include <cmath>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "support/eigen_matchers.hpp"
#include "support/kinematics_fixtures.hpp"
#include "support/random.hpp"

#if defined(KINEGRAD_TEST_HAVE_URDF)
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
using namespace kgtest::kin;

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

TEST_CASE("support paths are each link's joints back to the root and FK is the product along them",
          "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 10; ++trial) {
    const Model<double> m = randomTree(rng, 14);
    const Model<double> cast_back = m.cast<double>();
    Data<double> d(m);
    const Eigen::VectorXd q = randomConfiguration(rng, m);
    kinegrad::forwardKinematics(m, d, q);
    std::vector<double> values;
    kinegrad::computeJointValues(m, q, values);
    for (int l = 0; l < m.numLinks(); ++l) {
      // The parent walk, root first, and the pose as a product of whole joint transforms
      // (detail::jointTransform: Eigen 3x3 products, no ChainPose, no stored path).
      std::vector<int> walk, moving;
      for (int ji = m.link(l).parent_joint; ji >= 0; ji = m.link(m.joint(ji).parent_link).parent_joint)
        walk.insert(walk.begin(), ji);
      RigidTransform<double> expected;
      for (int ji : walk) {
        const auto& j = m.joint(ji);
        expected = expected * kinegrad::detail::jointTransform(j, j.parent_T_joint, values[ji]);
        if (j.q_index >= 0) moving.push_back(ji);
      }
      const kinegrad::IndexRange support = m.supportJoints(l), moving_support = m.movingSupportJoints(l);
      CHECK(std::vector<int>(support.begin(), support.end()) == walk);
      CHECK(std::vector<int>(moving_support.begin(), moving_support.end()) == moving);
      const kinegrad::IndexRange copied = cast_back.supportJoints(l);
      CHECK(std::vector<int>(copied.begin(), copied.end()) == walk);
      CHECK_THAT(d.world_T_link[l].R, kgtest::isApprox(expected.R, 1e-13));
      CHECK_THAT(d.world_T_link[l].t, kgtest::isApprox(expected.t, 1e-13));
    }
  }
  // A chain of n joints l0 -> l1 -> ... -> ln; spec(i, s) fills joint i's type, origin and axis.
  auto buildChain = [](const std::string& prefix, int n, const std::function<void(int, kinegrad::JointSpec<double>&)>& spec) {
    ModelBuilder<double> b(prefix + "_chain");
    b.addLink(prefix + "0");
    for (int i = 1; i <= n; ++i) {
      b.addLink(prefix + std::to_string(i));
      kinegrad::JointSpec<double> s;
      s.name = prefix + "j" + std::to_string(i);
      s.parent = prefix + std::to_string(i - 1);
      s.child = prefix + std::to_string(i);
      spec(i, s);
      b.addJoint(s);
    }
    return b.build();
  };
  // A 90-joint chain: support paths longer than linkPlacement's 64-joint stack batch.
  const Model<double> long_chain = buildChain("c", 90, [&](int i, kinegrad::JointSpec<double>& s) {
    s.type = i % 7 == 0 ? JointType::Prismatic : JointType::Continuous;
    s.parent_T_joint = RigidTransform<double>::fromXyzRpy(kgtest::uniformVector(rng, 3, -0.1, 0.1),
                                                          kgtest::uniformVector(rng, 3, -3.0, 3.0));
    s.axis = randomUnitishAxis(rng);
    s.has_position_limits = s.type == JointType::Prismatic;
    s.lower = -1;
    s.upper = 1;
  });
  Data<double> dl(long_chain);
  const Eigen::VectorXd ql = randomConfiguration(rng, long_chain);
  kinegrad::forwardKinematics(long_chain, dl, ql);
  std::vector<double> values;
  kinegrad::computeJointValues(long_chain, ql, values);
  RigidTransform<double> expected;
  for (int ji = 0; ji < long_chain.numJoints(); ++ji) {
    const auto& j = long_chain.joint(ji);
    expected = expected * kinegrad::detail::jointTransform(j, j.parent_T_joint, values[ji]);
  }
  const int tip = long_chain.numLinks() - 1;
  CHECK(long_chain.supportJoints(tip).size() == 90);
  CHECK_THAT(dl.world_T_link[tip].t, kgtest::isApprox(expected.t, 1e-11));
  const RigidTransform<double> T = kinegrad::linkPlacement(long_chain, ql, tip);
  CHECK_THAT(T.R, kgtest::isApprox(dl.world_T_link[tip].R, 1e-12));
  CHECK_THAT(T.t, kgtest::isApprox(dl.world_T_link[tip].t, 1e-12));

  // 3 000 links in a chain: Σ depth = 4.5 M entries, more than the Model stores
  // (kMaxStoredSupport), so every range is computed on demand: same answers, linear memory.
  const Model<double> deep_chain = buildChain("d", 3000, [](int i, kinegrad::JointSpec<double>& s) {
    s.type = i % 3 == 0 ? JointType::Fixed : JointType::Continuous;
    s.parent_T_joint = RigidTransform<double>::fromXyzRpy(Eigen::Vector3d(0, 0, 0.001), Eigen::Vector3d(0.01, 0, 0));
  });
  const int deep_tip = deep_chain.numLinks() - 1;
  CHECK(deep_chain.supportJoints(deep_tip).size() == 3000);
  CHECK(deep_chain.movingSupportJoints(deep_tip).size() == 2000);
  CHECK(deep_chain.supportJoints(deep_tip)[0] == 0);
  CHECK(deep_chain.supportJoints(deep_tip)[2999] == 2999);
  CHECK(deep_chain.supportJoints(7).size() == 7);
  Data<double> dd(deep_chain);
  const Eigen::VectorXd qd = randomConfiguration(rng, deep_chain);
  kinegrad::forwardKinematics(deep_chain, dd, qd);
  const RigidTransform<double> Td = kinegrad::linkPlacement(deep_chain, qd, deep_tip);
  CHECK_THAT(Td.t, kgtest::isApprox(dd.world_T_link[deep_tip].t, 1e-10));
  const Matrix6X<double> Jd = kinegrad::linkJacobian(deep_chain, dd, deep_tip);
  CHECK(Jd.cols() == 2000);
  CHECK(Jd.col(0).tail<3>().norm() == Approx(1.0));  // every column's ω is a unit axis

  const Model<double> m = randomTree(rng, 3);
  CHECK_THROWS_AS(m.supportJoints(m.numLinks()), kinegrad::LookupError);
  CHECK_THROWS_AS(m.movingSupportJoints(-1), kinegrad::LookupError);
  CHECK(m.supportJoints(0).empty());
}

TEST_CASE("accumulateSupportTranspose adds J_p^T b without forming J_p", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 10; ++trial) {
    const Model<double> m = randomTree(rng, 12);  // revolute, continuous, prismatic, fixed, mimic
    Data<double> d(m);
    kinegrad::forwardKinematics(m, d, randomConfiguration(rng, m));
    for (int l = 0; l < m.numLinks(); ++l) {
      // Three points on link l with weights b_k: Σ_k J_p_kᵀ b_k, from the stacked Jacobian.
      const Eigen::VectorXd r = kgtest::uniformVector(rng, 18, -1.0, 1.0);
      const Eigen::Matrix3d points_link = Eigen::Map<const Eigen::Matrix3d>(r.data());
      const Eigen::Matrix3d b = Eigen::Map<const Eigen::Matrix3d>(r.data() + 9);
      Matrix3X<double> world;
      Eigen::MatrixXd J;
      kinegrad::pointSetPositions(m, d, std::vector<int>(3, l), points_link, world, &J);
      Eigen::VectorXd expected = Eigen::VectorXd::Zero(m.nq());
      Eigen::Vector3d sum_b = Eigen::Vector3d::Zero(), sum_pb = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        expected += J.middleRows<3>(3 * k).transpose() * b.col(k);
        sum_b += b.col(k);
        sum_pb += world.col(k).cross(b.col(k));
      }
      Eigen::VectorXd grad = Eigen::VectorXd::Constant(m.nq(), 0.5);  // it accumulates
      kinegrad::detail::accumulateSupportTranspose(m, d, l, sum_b, sum_pb, grad);
      CHECK_THAT(grad, kgtest::isApprox((expected.array() + 0.5).matrix(), 1e-12));
    }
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
  KGTEST_SEEDED_RNG_FROM(other_rng, 1);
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
