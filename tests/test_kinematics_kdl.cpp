// Cross-check against Orocos KDL (built from the same URDF by kdl_parser): FK of
// every link and its world-aligned Jacobian, on the iiwa14 and the fixtures.
// kdl_parser treats mimic joints as independent, so KDL gets kinegrad's joint
// values and its per-joint columns are folded with the mimic multipliers here:
// an independent check of the chain rule. Only built when KDL is installed.

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_KDL) && defined(KINEGRAD_TEST_HAVE_URDF)

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include <fstream>
#include <sstream>

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "support/eigen_matchers.hpp"
#include "support/random.hpp"

TEST_CASE("FK and Jacobians agree with Orocos KDL", "[kinematics][kdl]") {
  KGTEST_SEEDED_RNG(rng);
  const std::string dir = std::string(KINEGRAD_SOURCE_DIR);
  for (const std::string& path : {dir + "/data/robots/iiwa14.urdf", dir + "/tests/support/urdf/planar2.urdf",
                                 dir + "/tests/support/urdf/tree_gripper.urdf",
                                 dir + "/tests/support/urdf/oblique_prismatic.urdf"}) {
    INFO("robot " << path);
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    KDL::Tree tree;
    REQUIRE(kdl_parser::treeFromString(ss.str(), tree));
    const kinegrad::Model<double> m = kinegrad::loadUrdf(path);
    kinegrad::Data<double> d(m);
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd q = trial == 0 ? Eigen::VectorXd::Zero(m.nq()) : kgtest::uniformVector(rng, m.nq(), -1.5, 1.5);
      kinegrad::forwardKinematics(m, d, q);
      for (int l = 1; l < m.numLinks(); ++l) {
        INFO("link " << m.link(l).name << ", q = " << q.transpose());
        KDL::Chain chain;
        REQUIRE(tree.getChain(m.link(0).name, m.link(l).name, chain));
        KDL::JntArray qk(chain.getNrOfJoints());
        std::vector<int> joint_of_column;
        for (unsigned s = 0, c = 0; s < chain.getNrOfSegments(); ++s) {
          const KDL::Joint& kj = chain.getSegment(s).getJoint();
          if (kj.getType() == KDL::Joint::None) continue;
          const int ji = m.jointIndex(kj.getName());
          qk(c++) = d.joint_value[ji];
          joint_of_column.push_back(ji);
        }
        KDL::Frame F;
        REQUIRE(KDL::ChainFkSolverPos_recursive(chain).JntToCart(qk, F) >= 0);
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = F.M(r, c);
        CHECK_THAT(d.world_T_link[l].t, kgtest::isApprox(Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z()), 1e-12));
        CHECK_THAT(d.world_T_link[l].R, kgtest::isApprox(R, 1e-12));
        KDL::Jacobian Jk(chain.getNrOfJoints());
        REQUIRE(KDL::ChainJntToJacSolver(chain).JntToJac(qk, Jk) >= 0);
        Eigen::MatrixXd folded = Eigen::MatrixXd::Zero(6, m.nq());
        for (size_t c = 0; c < joint_of_column.size(); ++c) {
          const auto& j = m.joint(joint_of_column[c]);
          folded.col(j.q_index) += j.multiplier * Jk.data.col(static_cast<Eigen::Index>(c));
        }
        CHECK_THAT(kinegrad::linkJacobian(m, d, l), kgtest::isApprox(folded, 1e-12));
      }
    }
  }
}

#endif
