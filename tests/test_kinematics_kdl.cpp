// Cross-check against Orocos KDL (built from the same URDF by kdl_parser): FK of
// every link and its world-aligned Jacobian, on the iiwa14 and the fixtures.
// kdl_parser treats mimic joints as independent, so KDL gets kinegrad's joint
// values and its per-joint columns are folded with the mimic multipliers here:
// an independent check of the chain rule. Without KDL the test is reported as
// skipped, never passed.

#include <catch2/catch.hpp>

#include "support/skip.hpp"

#if defined(KINEGRAD_TEST_HAVE_KDL) && defined(KINEGRAD_TEST_HAVE_URDF)

#include <kdl_parser/kdl_parser.hpp>

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "support/files.hpp"
#include "support/kdl_reference.hpp"
#include "support/random.hpp"

TEST_CASE("FK and Jacobians agree with Orocos KDL", "[kinematics][kdl]") {
  KGTEST_SEEDED_RNG(rng);
  for (const std::string& path : kgtest::fixtureRobots()) {
    INFO("robot " << path);
    KDL::Tree tree;
    REQUIRE(kdl_parser::treeFromString(kgtest::readFile(path), tree));
    const kinegrad::Model<double> m = kinegrad::loadUrdf(path);
    kinegrad::Data<double> d(m);
    auto value_of = [&](const std::string& joint) { return d.joint_value[m.jointIndex(joint)]; };
    auto column_of = [&](const std::string& joint) {
      const auto& j = m.joint(m.jointIndex(joint));
      return std::make_pair(j.q_index, j.multiplier);
    };
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd q = trial == 0 ? Eigen::VectorXd::Zero(m.nq()) : kgtest::uniformVector(rng, m.nq(), -1.5, 1.5);
      kinegrad::forwardKinematics(m, d, q);
      for (int l = 1; l < m.numLinks(); ++l) {
        INFO("link " << m.link(l).name << ", q = " << q.transpose());
        const kgtest::KdlLinkReference kdl =
            kgtest::kdlLinkReference(tree, m.link(0).name, m.link(l).name, m.nq(), value_of, column_of);
        kgtest::checkLinkAgainstKdl(m, d, l, kdl, 1e-12);
      }
    }
  }
}

#else

TEST_CASE("FK and Jacobians agree with Orocos KDL", "[kinematics][kdl]") {
  KGTEST_SKIP("Orocos KDL, kdl_parser or urdfdom not found at configure time");
}

#endif
