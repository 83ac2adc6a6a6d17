// Virtual-link regression, its derivatives (split from test_schema.cpp to keep each translation
// unit small for the compiler): the regression Jacobian against a dual number and finite
// differences, and projectVirtualPoints for double, float and a dual.

#include <catch2/catch.hpp>

#include <cstdio>
#include <random>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression_problem.hpp"
#include "kinegrad/schema/virtual_links.hpp"
#include "support/gradient_check.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"
#include "support/schema_fixtures.hpp"

using namespace kinegrad;
using namespace kinegrad::schema;

using kgtest::makeDataset;

TEST_CASE("regression Jacobian J_z_phi = J_proj R_parent matches the dual number and finite differences", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 2011);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  const KeypointDataset ds = makeDataset(m, cam, phi, 4, rng);
  schema::detail::RegressionProblem prob;
  prob.camera = &cam;
  prob.K = 3;
  prob.w = Eigen::Vector3d(1, 1, 100);
  Data<double> d(m);
  for (size_t t = 0; t < ds.size(); ++t) {
    forwardKinematics(m, d, ds[t].q);
    prob.world_T_parent.push_back(d.world_T_link[m.linkIndex("iiwa_link_ee")]);
    for (int k = 0; k < 3; ++k) prob.obs.push_back({static_cast<int>(t), k, ds[t].z.col(k)});
  }
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(phi.data(), 9) + Eigen::VectorXd::Constant(9, 0.01);
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  REQUIRE(prob.evaluate(x, r, &J));
  // Dual: 9 lanes, one per φ coordinate, through FK and projection on the dual model.
  using D = Dual<double, 9>;
  const Model<D> md = m.cast<D>();
  Data<D> dd(md);
  Matrix3X<D> phi_d(3, 3);
  for (int i = 0; i < 9; ++i) phi_d.data()[i] = D(x[i], i);
  for (size_t t = 0; t < ds.size(); ++t) {
    Matrix3X<D> z;
    REQUIRE(projectVirtualPoints(md, dd, cam, md.linkIndex("iiwa_link_ee"), phi_d, ds[t].q.cast<D>().eval(), z));
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) {
        const int row = static_cast<int>(t) * 9 + 3 * k + c;
        CHECK(std::abs(z(c, k).a - ds[t].z(c, k)) * prob.w[c] == Approx(std::abs(r[row])).margin(1e-9));
        for (int i = 0; i < 9; ++i) CHECK(std::abs(z(c, k).v[i] * prob.w[c] - J(row, i)) < 1e-9 * (1 + std::abs(J(row, i))));
      }
  }
  // Central differences.
  const double h = 1e-6;
  for (int i = 0; i < 9; ++i) {
    Eigen::VectorXd xp = x, xm = x, rp, rm;
    xp[i] += h;
    xm[i] -= h;
    prob.evaluate(xp, rp, nullptr);
    prob.evaluate(xm, rm, nullptr);
    const Eigen::VectorXd fd = (rp - rm) / (2 * h);
    CHECK((fd - J.col(i)).norm() < 1e-5 * (1 + J.col(i).norm()));
  }
}

TEMPLATE_TEST_CASE("projectVirtualPoints compiles and agrees for double, float and a dual", "[schema]", double, float,
                   (Dual<double, 3>)) {
  using S = TestType;
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  Eigen::VectorXd q(7);
  q << 0.35, 0.7, 0.0, -1.2, 0.0, 0.9, 0.0;
  Data<double> d(m);
  Matrix3X<double> z;
  REQUIRE(projectVirtualPoints(m, d, cam, m.linkIndex("iiwa_link_ee"), Matrix3X<double>(kgtest::iiwaVirtualPoints()), q, z));
  const Model<S> ms = m.cast<S>();
  Data<S> ds(ms);
  Matrix3X<S> zs;
  const Matrix3X<S> phi = kgtest::iiwaVirtualPoints().cast<S>();
  REQUIRE(projectVirtualPoints(ms, ds, cam, ms.linkIndex("iiwa_link_ee"), phi, q.cast<S>().eval(), zs));
  for (int k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c) CHECK(value(zs(c, k)) == Approx(z(c, k)).epsilon(1e-4));
}
