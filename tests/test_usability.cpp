// The newcomer's conveniences (issue 14): names instead of indices, "did you mean"
// on an unknown name, Eigen expressions as points, Jacobians by dual numbers with the
// model cast once, configurations and joint limits. The parent link of the virtual-link
// regression on a branched robot is in test_usability_schema.cpp.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/configuration.hpp"
#include "kinegrad/kinematics/dual_jacobian.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "support/branched_robot.hpp"
#include "support/eigen_matchers.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"

using namespace kinegrad;

namespace {

std::string lookupMessage(const Model<double>& m, const std::string& link) {
  try {
    m.linkIndex(link);
  } catch (const LookupError& e) {
    return e.what();
  }
  return "";
}


}  // namespace

TEST_CASE("editDistance and didYouMean: hand-computed values", "[usability]") {
  CHECK(detail::editDistance("kitten", "sitting") == 3);
  CHECK(detail::editDistance("flaw", "lawn") == 2);
  CHECK(detail::editDistance("", "abc") == 3);
  CHECK(detail::editDistance("same", "same") == 0);
  CHECK(detail::didYouMean("elbw", {"shoulder", "elbow", "wrist"}) == "; did you mean 'elbow'?");
  CHECK(detail::didYouMean("zzzzzzzzzz", {"a", "b"}) == "; the model has: a, b");
  CHECK(detail::didYouMean("zzzzzzzzzz", {}) == "");
}

TEST_CASE("LookupError suggests the closest names", "[usability]") {
  const Model<double> m = robots::iiwa14();
  const std::string msg = lookupMessage(m, "iiwa_link_ef");
  CHECK_THAT(msg, Catch::Contains("has no link named 'iiwa_link_ef'; did you mean 'iiwa_link_ee'"));
  // iiwa_link_0 … iiwa_link_7 are as close to "iiwa_link_e" as iiwa_link_ee; the prefix ranks first.
  CHECK_THAT(lookupMessage(m, "iiwa_link_e"), Catch::Contains("did you mean 'iiwa_link_ee' or 'iiwa_link_0' or"));
  const Model<double> b = kgtest::branchedRobot();
  CHECK_THAT(lookupMessage(b, "qqqqqqqqqqqq"), Catch::EndsWith("the model has: base, arm, palm, left, right, mount"));
  CHECK_THROWS_WITH(b.jointIndex("wirst"), Catch::Contains("did you mean 'wrist'"));
  CHECK_THROWS_AS(b.frameIndex("tool"), LookupError);
  CHECK(b.linkIndices({"palm", "base"}) == std::vector<int>{2, 0});
  CHECK(b.leafLinks() == std::vector<int>{3, 4, 5});
}

TEST_CASE("name overloads give the index results", "[usability]") {
  const Model<double> m0 = robots::iiwa14();
  const RigidTransform<double> ee_T_tool = RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.01, 0.02, 0.1));
  Model<double> m = withFrame(m0, "tool", "iiwa_link_ee", ee_T_tool);
  m = withFramePlacement(m, "tool", ee_T_tool);
  Data<double> d(m);
  const Eigen::VectorXd q = kgtest::iiwaTypicalConfiguration();
  forwardKinematics(m, d, q);
  const int ee = m.linkIndex("iiwa_link_ee");
  CHECK_THAT(linkJacobian(m, d, "iiwa_link_ee"), kgtest::isApprox(linkJacobian(m, d, ee), 0.0));
  CHECK_THAT(linkJacobian(m, d, "iiwa_link_ee", ReferenceFrame::Local),
             kgtest::isApprox(linkJacobian(m, d, ee, ReferenceFrame::Local), 0.0));
  CHECK_THAT(frameJacobian(m, d, "tool"), kgtest::isApprox(frameJacobian(m, d, 0), 0.0));
  CHECK_THAT(linkPlacement(m, q, "iiwa_link_ee").t, kgtest::isApprox(d.world_T_link[ee].t, 1e-14));
  CHECK_THAT(framePlacement(m, q, "tool").t, kgtest::isApprox(d.world_T_frame[0].t, 1e-14));
  CHECK_THAT(framePlacement(m, q, "tool").R, kgtest::isApprox(d.world_T_frame[0].R, 1e-14));
  const Eigen::Vector3d p(0.01, 0.02, 0.1);
  CHECK_THAT(pointPosition(m, d, "iiwa_link_ee", p), kgtest::isApprox(d.world_T_frame[0].t, 1e-14));
  CHECK_THROWS_WITH(linkJacobian(m, d, "iiwa_link_8"), Catch::Contains("did you mean"));
  CHECK_THROWS_AS(framePlacement(m, q, 3), LookupError);
  CHECK(m.frameIndices({"tool"}) == std::vector<int>{0});
  CHECK_THROWS_WITH(m.frameIndices({"tool", "tol"}), Catch::Contains("no frame named 'tol'; did you mean 'tool'"));
}

TEST_CASE("pointPosition takes Eigen expressions and a MatrixXd Jacobian, central differences", "[usability]") {
  const Model<double> m = robots::iiwa14();
  Data<double> d(m);
  const Eigen::VectorXd q = kgtest::iiwaTypicalConfiguration();
  forwardKinematics(m, d, q);
  const Eigen::Vector3d base(0.05, -0.02, 0.1), offset(0.0, 0.01, 0.02);
  Eigen::MatrixXd J_dyn;
  Matrix3X<double> J_fixed;
  const Eigen::Vector3d p_dyn = pointPosition(m, d, "iiwa_link_ee", base + offset, &J_dyn);
  const Eigen::Vector3d p_fixed = pointPosition(m, d, m.linkIndex("iiwa_link_ee"), Eigen::Vector3d(base + offset), &J_fixed);
  CHECK_THAT(p_dyn, kgtest::isApprox(p_fixed, 0.0));
  REQUIRE(J_dyn.rows() == 3);
  REQUIRE(J_dyn.cols() == 7);
  CHECK_THAT(J_dyn, kgtest::isApprox(Eigen::MatrixXd(J_fixed), 0.0));
  CHECK_THAT(pointJacobian(m, d, "iiwa_link_ee", base + offset), kgtest::isApprox(Eigen::MatrixXd(J_fixed), 0.0));
  // Central differences of world position = linkPlacement(q) · p.
  const double h = 1e-6;
  Eigen::MatrixXd J_fd(3, 7);
  for (int i = 0; i < 7; ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    J_fd.col(i) = (linkPlacement(m, qp, "iiwa_link_ee") * (base + offset) -
                   linkPlacement(m, qm, "iiwa_link_ee") * (base + offset)) / (2 * h);
  }
  CHECK_THAT(J_dyn, kgtest::isApprox(J_fd, 1e-8));
  Eigen::MatrixXd* none = nullptr;
  CHECK_THAT(pointPosition(m, d, "iiwa_link_ee", base, none), kgtest::isApprox(d.world_T_link[m.linkIndex("iiwa_link_ee")] * base, 1e-15));
}

TEST_CASE("PinholeCamera::project takes Eigen expressions: hand-computed pixels", "[usability]") {
  Intrinsics K;
  K.fx = 100;
  K.fy = 200;
  K.cx = 50;
  K.cy = 40;
  K.width = 101;
  K.height = 81;
  const PinholeCamera cam(K, RigidTransform<double>::fromTranslation(Eigen::Vector3d(0, 0, -1)));
  const Eigen::Vector3d p(0.1, 0.2, 1.0), offset(0.1, -0.2, 0.0);
  // Camera coordinates (0.2, 0, 2): u = 100·0.1 + 50 = 60, v = 40, depth 2.
  const Projection<double> pr = cam.project(p + offset);
  REQUIRE(pr.in_front);
  CHECK_THAT(pr.uvd, kgtest::isApprox(Eigen::Vector3d(60, 40, 2), 1e-12));
  Eigen::Matrix3d J_expr, J_plain;
  cam.project(p + offset, &J_expr);
  cam.project(Eigen::Vector3d(p + offset), &J_plain);
  CHECK_THAT(J_expr, kgtest::isApprox(J_plain, 0.0));
  // ∂u/∂x = fx/z = 50, ∂u/∂z = −fx·x/z² = −5, ∂v/∂y = fy/z = 100.
  CHECK(J_expr(0, 0) == Approx(50));
  CHECK(J_expr(0, 2) == Approx(-5));
  CHECK(J_expr(1, 1) == Approx(100));
  Eigen::Matrix3Xd points(3, 2);
  points << 0.2, 0.0, 0.0, 0.0, 1.0, -3.0;
  CHECK_THAT(cam.projectOrThrow(points.col(0)), kgtest::isApprox(Eigen::Vector3d(60, 40, 2), 1e-12));
  CHECK_THROWS_WITH(cam.projectOrThrow(points.col(1)), Catch::Contains("behind the camera"));
  CHECK_THAT(cam.unproject(cam.project(p + offset).uvd), kgtest::isApprox(Eigen::Vector3d(p + offset), 1e-14));
  const Eigen::VectorXd four = Eigen::VectorXd::Ones(4);
  CHECK_THROWS_AS(cam.project(four), SizeError);
}

TEST_CASE("DualKinematics: Jacobians by dual numbers equal the analytic ones", "[usability]") {
  const Model<double> m0 = robots::iiwa14();
  const Model<double> m = withFrame(m0, "tool", "iiwa_link_7",
                                    RigidTransform<double>(rotationAboutAxis(Eigen::Vector3d(1, 0, 0), 0.4),
                                                           Eigen::Vector3d(0.02, -0.01, 0.15)));
  Data<double> d(m);
  std::mt19937 rng(kgtest::testSeed());
  const Eigen::VectorXd q = kgtest::randomNear(kgtest::iiwaTypicalConfiguration(), 0.5, rng);
  forwardKinematics(m, d, q);
  DualKinematics<> dk8(m);   // one pass of 8 lanes
  DualKinematics<3> dk3(m);  // three passes: 3 + 3 + 1 coordinates
  for (ReferenceFrame rf : {ReferenceFrame::WorldAligned, ReferenceFrame::Local, ReferenceFrame::World}) {
    const Matrix6X<double> J = linkJacobian(m, d, "iiwa_link_ee", rf);
    CHECK_THAT(dk8.linkJacobian(q, "iiwa_link_ee", rf), kgtest::isApprox(J, 1e-13));
    CHECK_THAT(dk3.linkJacobian(q, "iiwa_link_ee", rf), kgtest::isApprox(J, 1e-13));
    CHECK_THAT(dk3.frameJacobian(q, "tool", rf), kgtest::isApprox(frameJacobian(m, d, "tool", rf), 1e-13));
  }
  const Eigen::Vector3d p(0.03, 0.0, 0.05);
  CHECK_THAT(dk3.pointJacobian(q, "iiwa_link_4", p), kgtest::isApprox(pointJacobian(m, d, "iiwa_link_4", p), 1e-13));
  // The cast model is reused: a second q gives that q's Jacobian.
  const Eigen::VectorXd q2 = q.reverse();
  forwardKinematics(m, d, q2);
  CHECK_THAT(dk3.linkJacobian(q2, "iiwa_link_ee"), kgtest::isApprox(linkJacobian(m, d, "iiwa_link_ee"), 1e-13));
  CHECK_THROWS_AS(dk8.linkJacobian(Eigen::VectorXd::Zero(6), "iiwa_link_ee"), SizeError);
  CHECK_THROWS_WITH(dk8.linkJacobian(q, "iiwa_link_9"), Catch::Contains("did you mean"));
}

TEST_CASE("randomConfiguration: revolute, prismatic and continuous coordinates", "[usability]") {
  const Model<double> m = kgtest::branchedRobot();
  REQUIRE(m.nq() == 4);  // shoulder [-2, 2], wrist [-2, 2], left_slide [0, 0.04], right_spin continuous
  REQUIRE(std::isinf(m.lowerLimits()[3]));
  Rng rng(kgtest::testSeed());
  Eigen::Vector4d lo = Eigen::Vector4d::Constant(1e9), hi = Eigen::Vector4d::Constant(-1e9);
  for (int n = 0; n < 2000; ++n) {
    const Eigen::VectorXd q = randomConfiguration(m, rng);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  CHECK(lo[0] >= -2.0);
  CHECK(hi[0] <= 2.0);
  CHECK(lo[0] < -1.9);
  CHECK(hi[0] > 1.9);
  CHECK(lo[2] >= 0.0);
  CHECK(hi[2] <= 0.04);
  CHECK(hi[2] > 0.038);
  CHECK(lo[3] >= -kPi);
  CHECK(hi[3] < kPi);
  CHECK(lo[3] < -3.0);
  CHECK(hi[3] > 3.0);
  // One uniform draw per coordinate, in coordinate order.
  Rng a(7), b(7);
  const Eigen::VectorXd q = randomConfiguration(m, a);
  CHECK(q[0] == -2.0 + 4.0 * b.uniform());
  CHECK(q[1] == -2.0 + 4.0 * b.uniform());
  CHECK(q[2] == 0.0 + 0.04 * b.uniform());
  CHECK(q[3] == -kPi + 2 * kPi * b.uniform());
}

TEST_CASE("clampToLimits, withinLimits and limitViolations: hand-computed values", "[usability]") {
  const Model<double> m = kgtest::branchedRobot();
  const Eigen::Vector4d q(2.5, -0.5, -0.1, 100.0);
  const Eigen::VectorXd c = clampToLimits(m, q);
  CHECK_THAT(c, kgtest::isApprox(Eigen::Vector4d(2.0, -0.5, 0.0, 100.0), 0.0));
  CHECK_FALSE(withinLimits(m, q));
  CHECK(withinLimits(m, c));
  CHECK(withinLimits(m, Eigen::Vector4d(2.05, 0, 0, 0), 0.1));
  CHECK_FALSE(withinLimits(m, Eigen::Vector4d(2.05, 0, 0, 0), 0.01));
  CHECK_FALSE(withinLimits(m, Eigen::Vector4d(std::nan(""), 0, 0, 0)));
  CHECK(withinLimits(m, q * 0.0 + Eigen::Vector4d(0, 0, 0.02, -50)));  // an expression; continuous has no limits
  CHECK(limitViolations(m, c).empty());
  CHECK_THAT(limitViolations(m, q), Catch::Contains("shoulder = 2.5") && Catch::Contains("left_slide = -0.1") &&
                                        !Catch::Contains("right_spin"));
  CHECK_THROWS_AS(clampToLimits(m, Eigen::Vector3d::Zero()), SizeError);
  CHECK_THROWS_AS(withinLimits(m, Eigen::Vector3d::Zero()), SizeError);
}
