// Kinematics against dual numbers and finite differences (split from test_kinematics.cpp):
// every analytic link, frame and point Jacobian against a dual-number Jacobian through FK and
// against central differences, on seeded random trees and on the URDF fixtures (iiwa14, a tree
// with a mimic gripper, oblique/prismatic axes with a mimic chain), at ordinary and singular
// poses; every algorithm for float, double and a dual; dual derivatives of frame translations.

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "support/eigen_matchers.hpp"
#include "support/kinematics_fixtures.hpp"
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
using namespace kgtest::kin;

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

TEST_CASE("analytic Jacobians agree with dual and finite-difference Jacobians on random trees", "[kinematics]") {
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 12; ++trial) {
    const Model<double> m = randomTree(rng, 3 + trial);
    checkAllJacobians(m, randomConfiguration(rng, m));
    checkAllJacobians(m, Eigen::VectorXd::Zero(m.nq()));  // zero angles: aligned, often singular
  }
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
#endif
