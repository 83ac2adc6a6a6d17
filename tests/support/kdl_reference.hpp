#pragma once
// Orocos KDL as an independent oracle for forward kinematics and world-aligned
// link Jacobians. KDL treats every joint as independent, so the caller says
// what each KDL joint's value is and which configuration coordinate its
// column folds into (with d value / d q): the chain rule through mimic joints
// is then checked, not assumed. Needs KINEGRAD_TEST_HAVE_KDL.

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>

#include <functional>
#include <string>
#include <utility>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "support/eigen_matchers.hpp"

namespace kgtest {

/// KDL's pose of a link and its Jacobian folded onto the nq configuration coordinates.
struct KdlLinkReference {
  Eigen::Vector3d position;
  Eigen::Matrix3d rotation;
  Eigen::MatrixXd jacobian;  ///< 6 × nq, rows (v, ω), world axes, reference point at the link origin
};

/// value_of(joint) is a KDL joint's value; column_of(joint) is (its coordinate, d value / d q).
inline KdlLinkReference kdlLinkReference(const KDL::Tree& tree, const std::string& root, const std::string& tip,
                                         int nq, const std::function<double(const std::string&)>& value_of,
                                         const std::function<std::pair<int, double>(const std::string&)>& column_of) {
  KDL::Chain chain;
  REQUIRE(tree.getChain(root, tip, chain));
  KDL::JntArray qk(chain.getNrOfJoints());
  Eigen::MatrixXd fold = Eigen::MatrixXd::Zero(chain.getNrOfJoints(), nq);  // KDL column -> q
  for (unsigned s = 0, c = 0; s < chain.getNrOfSegments(); ++s) {
    const KDL::Joint& kj = chain.getSegment(s).getJoint();
    if (kj.getType() == KDL::Joint::None) continue;
    qk(c) = value_of(kj.getName());
    const std::pair<int, double> column = column_of(kj.getName());
    fold(c, column.first) += column.second;
    ++c;
  }
  KDL::Frame F;
  REQUIRE(KDL::ChainFkSolverPos_recursive(chain).JntToCart(qk, F) >= 0);
  KdlLinkReference out;
  out.position = Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z());
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.rotation(r, c) = F.M(r, c);
  KDL::Jacobian Jk(chain.getNrOfJoints());
  REQUIRE(KDL::ChainJntToJacSolver(chain).JntToJac(qk, Jk) >= 0);
  out.jacobian = Jk.data * fold;
  return out;
}

/// kinegrad's FK (already run on d) and linkJacobian of `link` against KDL's.
inline void checkLinkAgainstKdl(const kinegrad::Model<double>& m, const kinegrad::Data<double>& d, int link,
                                const KdlLinkReference& kdl, double tol) {
  CHECK_THAT(d.world_T_link[link].t, isApprox(kdl.position, tol));
  CHECK_THAT(d.world_T_link[link].R, isApprox(kdl.rotation, tol));
  CHECK_THAT(kinegrad::linkJacobian(m, d, link), isApprox(kdl.jacobian, tol));
}

}  // namespace kgtest
