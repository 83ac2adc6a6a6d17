// Usability of the regression API (split from test_usability.cpp to keep each translation unit
// small for the compiler): fitVirtualLinks refuses to guess the parent link on a branched robot.

#include <catch2/catch.hpp>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/configuration.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"
#include "support/branched_robot.hpp"
#include "support/eigen_matchers.hpp"
#include "support/random.hpp"

using namespace kinegrad;

TEST_CASE("fitVirtualLinks needs the parent link on a branched robot, keeps the default on a chain", "[usability]") {
  const Model<double> m = kgtest::branchedRobot();
  const PinholeCamera cam = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 200, 200),
                                                  Eigen::Vector3d(0.4, -2.0, 0.5), Eigen::Vector3d(0.4, 0, 0));
  const Eigen::Vector3d phi(0.15, 0.0, 0.03);
  schema::KeypointDataset ds;
  Data<double> d(m);
  Rng rng(kgtest::testSeed());
  for (int t = 0; t < 12; ++t) {
    schema::KeypointSample s;
    s.q = randomConfiguration(m, rng) * 0.5;
    forwardKinematics(m, d, s.q);
    s.z = cam.projectOrThrow(d.world_T_link[m.linkIndex("palm")] * phi);
    ds.push_back(s);
  }
  CHECK_THROWS_WITH(schema::fitVirtualLinks(m, cam, ds),
                    Catch::Contains("3 leaf links ('left', 'right', 'mount')") && Catch::Contains("parent_link"));
  schema::RegressionOptions options;
  options.parent_link = "palm";
  const schema::RegressionResult fit = schema::fitVirtualLinks(m, cam, ds, options);
  CHECK(fit.converged());
  CHECK_THAT(Eigen::Vector3d(fit.links.phi.col(0)), kgtest::isApprox(phi, 1e-7));
  // A chain (the iiwa) has one leaf, its end-effector: the default.
  const Model<double> iiwa = robots::iiwa14();
  REQUIRE(iiwa.leafLinks().size() == 1);
  CHECK(iiwa.link(schema::defaultParentLink(iiwa, "test")).name == "iiwa_link_ee");
}
