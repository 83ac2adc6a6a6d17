// Virtual-link regression, continued (split from test_schema.cpp to keep each translation unit
// small for the compiler): outliers, robust losses and masks, the block-diagonal solver against
// the dense one, bad input, and the extended model with its file format.

#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <limits>
#include <random>

#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"
#include "kinegrad/schema/virtual_links.hpp"
#include "support/gradient_check.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"
#include "support/schema_fixtures.hpp"

using namespace kinegrad;
using namespace kinegrad::schema;

using kgtest::makeDataset;
using kgtest::randomConfiguration;

TEST_CASE("outliers are flagged and a robust loss resists them, masked keypoints are ignored", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 99);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  KeypointDataset ds = makeDataset(m, cam, phi, 20, rng, 0.5, 0.002);
  ds[3].z(0, 1) += 60;   // bad detections
  ds[11].z(1, 2) -= 45;
  ds[7].z(0, 0) += 3.0;  // a moderate one: 6 sigma, between the threshold (4 sigma) and 3x it
  ds[5].visible = {true, false, true};  // a missed detection
  ds[5].z(0, 1) = std::numeric_limits<double>::quiet_NaN();
  RegressionOptions o;
  o.sigma = Eigen::Vector3d(0.5, 0.5, 0.002);
  const RegressionResult plain = fitVirtualLinks(m, cam, ds, o);
  CHECK(plain.observations.size() == 59u);
  INFO("plain fit flags " << plain.outlier_samples.size() << " samples");
  CHECK(std::count(plain.outlier_samples.begin(), plain.outlier_samples.end(), 3) == 1);
  CHECK(std::count(plain.outlier_samples.begin(), plain.outlier_samples.end(), 11) == 1);
  o.loss = optim::RobustLoss::cauchy(3.0);
  const RegressionResult robust = fitVirtualLinks(m, cam, ds, o);
  INFO("error plain " << (plain.links.phi - phi).norm() << ", cauchy " << (robust.links.phi - phi).norm());
  CHECK((robust.links.phi - phi).norm() < 0.3 * (plain.links.phi - phi).norm());
  CHECK((robust.links.phi - phi).norm() < 2e-3);
  CHECK(robust.outlier_samples == std::vector<int>{3, 7, 11});
  // (u, v) only also works with enough orientations.
  o.use_depth = false;
  o.loss = optim::RobustLoss::huber(2.0);
  const RegressionResult uv = fitVirtualLinks(m, cam, ds, o);
  CHECK((uv.links.phi - phi).norm() < 0.02);
}

TEST_CASE("the block-diagonal LM/GN agrees with the dense generic solver (losses, masks, uv only)", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 7);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  KeypointDataset ds = makeDataset(m, cam, phi, 18, rng, 0.5, 0.002);
  ds[2].z(0, 0) += 50;  // a bad detection, so the robust losses matter
  ds[6].visible = {false, true, true};
  ds[6].z(0, 0) = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    RegressionMethod method;
    optim::RobustLoss loss;
    bool use_depth;
  };
  const Case cases[] = {
      {RegressionMethod::LevenbergMarquardt, optim::RobustLoss::trivial(), true},
      {RegressionMethod::GaussNewton, optim::RobustLoss::trivial(), true},
      {RegressionMethod::LevenbergMarquardt, optim::RobustLoss::cauchy(3.0), true},
      {RegressionMethod::GaussNewton, optim::RobustLoss::huber(2.0), true},
      {RegressionMethod::LevenbergMarquardt, optim::RobustLoss::huber(2.0), false},
  };
  for (const Case& c : cases) {
    RegressionOptions o;
    o.method = c.method;
    o.loss = c.loss;
    o.use_depth = c.use_depth;
    o.sigma = Eigen::Vector3d(0.5, 0.5, 0.002);
    o.true_phi = phi;
    std::vector<double> costs_blk, costs_dense;
    o.block_normal_equations = true;
    o.least_squares.callback = [&](const optim::IterationInfo& info) {
      costs_blk.push_back(info.cost);
      return true;
    };
    const RegressionResult blk = fitVirtualLinks(m, cam, ds, o);
    o.block_normal_equations = false;
    o.least_squares.callback = [&](const optim::IterationInfo& info) {
      costs_dense.push_back(info.cost);
      return true;
    };
    const RegressionResult dense = fitVirtualLinks(m, cam, ds, o);
    INFO("method " << static_cast<int>(c.method) << ", loss " << optim::toString(c.loss.kind) << ", depth "
                   << c.use_depth << "; block: " << blk.message << " after " << blk.iterations
                   << ", dense: " << dense.message << " after " << dense.iterations);
    CHECK(blk.status == dense.status);
    // The same iterates: the cost per accepted step agrees until the rounding-level tail
    // (the robust fits stop on |d cost| <= 1e-14 cost, where rounding decides the step count).
    const size_t common = std::min(costs_blk.size(), costs_dense.size());
    REQUIRE(common >= 3);
    for (size_t i = 0; i < common; ++i) CHECK(costs_blk[i] == Approx(costs_dense[i]).epsilon(1e-10));
    if (c.loss.kind == optim::RobustLoss::Kind::Trivial) {
      CHECK(blk.iterations == dense.iterations);
      CHECK(blk.cost_evaluations <= dense.cost_evaluations);
    }
    CHECK(blk.final_cost == Approx(dense.final_cost).epsilon(1e-9));
    CHECK(blk.initial_cost == Approx(dense.initial_cost).epsilon(1e-12));
    CHECK((blk.links.phi - dense.links.phi).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((blk.covariance - dense.covariance).cwiseAbs().maxCoeff() <= 1e-6 * dense.covariance.cwiseAbs().maxCoeff());
    CHECK(blk.reduced_chi_square == Approx(dense.reduced_chi_square).epsilon(1e-8));
    CHECK(blk.outlier_samples == dense.outlier_samples);
    REQUIRE(blk.observations.size() == dense.observations.size());
    for (size_t i = 0; i < blk.observations.size(); ++i)
      CHECK((blk.observations[i].residual - dense.observations[i].residual).norm() < 1e-6);
    REQUIRE(blk.mse_to_truth.size() == dense.mse_to_truth.size());
    CHECK(blk.mse_to_truth.back() == Approx(dense.mse_to_truth.back()).epsilon(1e-6));
  }
}

TEST_CASE("with box bounds on phi the block-diagonal LM/GN reaches the dense solver's constrained minimum", "[schema]") {
  // Bounds that exclude the true points on some coordinates, so the minimum is on a face of the
  // box, and a start on a bound whose gradient points out: the case where a clamped full step
  // is the current point (the rule before the active set stopped there, StepTooSmall).
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 11);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  const KeypointDataset ds = makeDataset(m, cam, phi, 16, rng, 0.5, 0.002);
  const Eigen::Index n = phi.size();
  const Eigen::VectorXd truth = Eigen::Map<const Eigen::VectorXd>(phi.data(), n);
  for (const RegressionMethod method : {RegressionMethod::LevenbergMarquardt, RegressionMethod::GaussNewton}) {
    for (int trial = 0; trial < 4; ++trial) {
      RegressionOptions o;
      o.method = method;
      o.sigma = Eigen::Vector3d(0.5, 0.5, 0.002);
      o.least_squares.lower = truth.array() - 0.03;
      o.least_squares.upper = truth.array() + 0.03;
      // Coordinates whose box leaves the truth out: 1 cm beyond the bound, above or below.
      std::vector<Eigen::Index> cut;
      for (Eigen::Index i = 0; i < n; ++i)
        if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.4) {
          cut.push_back(i);
          if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.5)
            o.least_squares.upper[i] = truth[i] - 0.01;
          else
            o.least_squares.lower[i] = truth[i] + 0.01;
        }
      // Start at the bounds that cut the truth out, elsewhere 2 cm from the truth.
      Eigen::VectorXd x0 = truth.array() + 0.02;
      for (Eigen::Index i : cut)
        x0[i] = o.least_squares.upper[i] < truth[i] ? o.least_squares.upper[i] : o.least_squares.lower[i];
      o.initial_phi = Eigen::Map<const Eigen::Matrix3Xd>(x0.data(), 3, phi.cols());
      o.block_normal_equations = true;
      const RegressionResult blk = fitVirtualLinks(m, cam, ds, o);
      o.block_normal_equations = false;
      const RegressionResult dense = fitVirtualLinks(m, cam, ds, o);
      INFO("method " << static_cast<int>(method) << ", trial " << trial << ", " << cut.size()
                     << " coordinates cut; block: " << blk.message << " after " << blk.iterations
                     << ", dense: " << dense.message << " after " << dense.iterations);
      CHECK(blk.converged());
      CHECK(blk.status == dense.status);
      CHECK(blk.final_cost == Approx(dense.final_cost).epsilon(1e-9));
      const Eigen::VectorXd xb = Eigen::Map<const Eigen::VectorXd>(blk.links.phi.data(), n);
      const Eigen::VectorXd xd = Eigen::Map<const Eigen::VectorXd>(dense.links.phi.data(), n);
      CHECK((xb - xd).cwiseAbs().maxCoeff() < 1e-7);
      // Every cut coordinate ends on its bound (the unconstrained minimum is 1 cm beyond it).
      for (Eigen::Index i : cut)
        CHECK(std::min(std::abs(xb[i] - o.least_squares.lower[i]), std::abs(xb[i] - o.least_squares.upper[i])) < 1e-12);
      CHECK(((xb - o.least_squares.lower).array() >= 0).all());
      CHECK(((o.least_squares.upper - xb).array() >= 0).all());
    }
  }
}

TEST_CASE("bad regression input gives clear errors", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 5);
  const KeypointDataset good = makeDataset(m, cam, kgtest::iiwaVirtualPoints(), 15, rng);
  auto message = [&](const KeypointDataset& ds, RegressionOptions o = {}) {
    try {
      fitVirtualLinks(m, cam, ds, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, KeypointDataset{}), SizeError);
  CHECK_THAT(message({}), Catch::Contains("empty"));
  KeypointDataset bad_q = good;
  bad_q[2].q.resize(6);
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, bad_q), SizeError);
  CHECK_THAT(message(bad_q), Catch::Contains("sample 2") && Catch::Contains("expected 7"));
  KeypointDataset bad_k = good;
  bad_k[4].z.conservativeResize(3, 2);
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, bad_k), SizeError);
  KeypointDataset bad_mask = good;
  bad_mask[0].visible = {true, true};
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, bad_mask), SizeError);
  KeypointDataset nan = good;
  nan[7].z(1, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, nan), ValueError);
  CHECK_THAT(message(nan), Catch::Contains("not finite"));
  KeypointDataset neg_depth = good;
  neg_depth[1].z(2, 2) = -0.5;
  CHECK_THAT(message(neg_depth), Catch::Contains("behind the camera"));
  // A camera looking away from the robot: every prediction is behind it.
  const PinholeCamera away = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 640, 480),
                                                   Eigen::Vector3d(2.0, 0.4, 1.2), Eigen::Vector3d(4.0, 0.8, 1.2));
  try {
    fitVirtualLinks(m, away, good);
    FAIL("no error");
  } catch (const ValueError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("all of them"));
  }
  // Too few samples: one sample, (u, v) only: 2 equations for 3 unknowns.
  RegressionOptions uv;
  uv.use_depth = false;
  CHECK_THAT(message(KeypointDataset{good[0]}, uv), Catch::Contains("too few samples"));
  // Rank-deficient: the same configuration repeated, (u, v) only.
  CHECK_THAT(message(KeypointDataset(10, good[0]), uv), Catch::Contains("rank-deficient"));
  // A keypoint never observed.
  KeypointDataset unseen = good;
  for (auto& s : unseen) s.visible = {true, true, false};
  CHECK_THAT(message(unseen), Catch::Contains("keypoint 2"));
  RegressionOptions wrong_link;
  wrong_link.parent_link = "no_such_link";
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, good, wrong_link), LookupError);
  RegressionOptions bad_sigma;
  bad_sigma.sigma = Eigen::Vector3d(1, 0, 1);
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, good, bad_sigma), ValueError);
  RegressionOptions bad_init;
  bad_init.initial_phi = Eigen::Matrix3Xd::Zero(3, 2);
  CHECK_THROWS_AS(fitVirtualLinks(m, cam, good, bad_init), SizeError);
  // A NaN ground truth made every recorded mse_to_truth NaN, silently.
  RegressionOptions bad_truth;
  bad_truth.true_phi = Eigen::Matrix3Xd::Zero(3, 3);
  bad_truth.true_phi(1, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(fitVirtualLinks(m, cam, good, bad_truth), Catch::Contains("true_phi is not finite"));
}

TEST_CASE("the extended model carries the learned frames, files round-trip and reject corruption", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 11);
  const KeypointDataset ds = makeDataset(m, cam, kgtest::iiwaVirtualPoints(), 15, rng, 1.0, 0.01);
  const RegressionResult res = fitVirtualLinks(m, cam, ds);
  const Model<double> ext = extendModel(m, res.links);
  REQUIRE(ext.numFrames() == m.numFrames() + 3);
  const std::vector<int> frames = virtualFrameIndices(ext, res.links);
  Data<double> d(ext);
  forwardKinematics(ext, d, ds[0].q);
  Matrix3X<double> z, z2;
  MatrixX<double> J;
  REQUIRE(projectFrames(ext, d, cam, frames, z, &J));
  Data<double> d0(m);
  REQUIRE(projectVirtualPoints(m, d0, cam, m.linkIndex("iiwa_link_ee"), Matrix3X<double>(res.links.phi), ds[0].q, z2));
  CHECK((z - z2).norm() < 1e-9);
  // J_z_q of the frames against five-point differences.
  auto frames_z = [&](const Eigen::VectorXd& q) {
    forwardKinematics(ext, d, q);
    Matrix3X<double> zq;
    projectFrames(ext, d, cam, frames, zq);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(zq.data(), zq.size()));
  };
  kgtest::GradientCheckOptions fd;
  fd.abs_tol = 1e-8;  // they agree to ~1e-10 px/rad (entries up to ~400): a 100× margin
  fd.rel_tol = 0.0;
  KGTEST_CHECK_GRADIENT(kgtest::checkJacobian(frames_z, ds[0].q, J, fd));
  CHECK_THROWS_AS(extendModel(ext, res.links), ValueError);  // names already used

  const std::string path = std::string(KINEGRAD_BINARY_DIR) + "/test_schema_links.txt";
  io::saveVirtualLinks(path, res.links);
  CHECK_FALSE(std::ifstream(path + ".tmp.0").good());
  const VirtualLinks back = io::loadVirtualLinks(path);
  CHECK(back.parent_link == "iiwa_link_ee");
  CHECK(back.phi == res.links.phi);  // exact: 17 significant digits
  CHECK(back.covariance == res.links.covariance);
  CHECK(back.names == std::vector<std::string>{"virtual_0", "virtual_1", "virtual_2"});

  const std::string text = io::virtualLinksToString(res.links);
  auto loadError = [&](const std::string& t) {
    try {
      io::virtualLinksFromString(t, "corrupt.txt");
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto replace = [&](std::string t, const std::string& from, const std::string& to) {
    const size_t p = t.find(from);
    REQUIRE(p != std::string::npos);
    return t.replace(p, from.size(), to);
  };
  CHECK_THAT(loadError(""), Catch::Contains("corrupt.txt") && Catch::Contains("end of file"));
  CHECK_THAT(loadError("{\"json\": 1}\n"), Catch::Contains("not a kinegrad virtual links file"));
  CHECK_THAT(loadError(replace(text, "kinegrad_virtual_links 1", "kinegrad_virtual_links 2")),
             Catch::Contains("unsupported version 2"));
  CHECK_THAT(loadError(text.substr(0, text.size() / 2)), Catch::Contains("line"));
  CHECK_THAT(loadError(replace(text, "virtual_1 ", "virtual_1 abc ")), Catch::Contains("'abc' is not a number"));
  CHECK_THAT(loadError(replace(text, "virtual_1 ", "virtual_1 nan ")), Catch::Contains("non-finite"));
  CHECK_THAT(loadError(replace(text, "covariance 9", "covariance 4")), Catch::Contains("expected 0 or 9"));
  CHECK_THAT(loadError(replace(text, "points 3", "points 4")), Catch::Contains("line"));
  CHECK_THAT(loadError(text + "junk\n"), Catch::Contains("after 'end'"));
  CHECK_THROWS_AS(io::loadVirtualLinks(path + ".missing"), FileError);
  std::remove(path.c_str());
}

TEST_CASE("on noisy data with missed keypoints GN and the default GD end converged at LM's minimum", "[schema]") {
  // Both used to stop at the minimum with a failure status: GN with LineSearchFailed (no step
  // fraction lowers a cost already at its minimum to rounding), GD with MaxIterations (the
  // gradient left there, ~1e-6, is above its absolute tolerance).
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  for (unsigned seed = 1; seed <= 6; ++seed) {
    KGTEST_SEEDED_RNG_FROM(rng, seed);
    KeypointDataset ds = makeDataset(m, cam, phi, 50, rng, 0.5, 0.002);
    for (size_t t = 0; t < ds.size(); ++t)
      for (int k = 0; k < int(phi.cols()); ++k)
        if ((t * 3 + size_t(k)) % 4 == 1) {
          ds[t].visible.assign(size_t(phi.cols()), true);
          ds[t].visible[size_t(k)] = false;
          ds[t].z.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
        }
    RegressionOptions o;
    o.sigma = Eigen::Vector3d(0.5, 0.5, 0.002);
    const RegressionResult lm = fitVirtualLinks(m, cam, ds, o);
    REQUIRE(lm.converged());
    for (RegressionMethod method : {RegressionMethod::GaussNewton, RegressionMethod::GradientDescent}) {
      o.method = method;
      const RegressionResult r = fitVirtualLinks(m, cam, ds, o);
      INFO("seed " << seed << ", " << (method == RegressionMethod::GaussNewton ? "GN" : "GD") << ": " << r.message);
      CHECK(r.converged());
      CHECK((r.links.phi - lm.links.phi).cwiseAbs().maxCoeff() < 1e-6);
    }
  }
}

TEST_CASE("the default start copes with a camera between the parent link and the object", "[schema]") {
  // The hand's origin is behind the camera in every frame, its points in front: phi = 0 cannot
  // start the fit (it threw "give an initial_phi"); with depth the fit starts from the median
  // unprojected observation of each point instead.
  using T = RigidTransform<double>;
  ModelBuilder b("close_camera");
  b.addLink("base").addLink("hand");
  b.addJoint("j", JointType::Revolute, "base", "hand", T::Identity(), Eigen::Vector3d::UnitZ(), -3, 3);
  const Model<double> m = b.build();
  const PinholeCamera cam =
      PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 64, 64), {0, 0, 0.5}, {0, 0, 1}, Eigen::Vector3d::UnitY());
  Eigen::Matrix3Xd phi(3, 2);
  phi << 0.1, -0.05, 0.05, 0.1, 1.0, 0.9;
  Data<double> d(m);
  KeypointDataset ds;
  for (int t = 0; t < 10; ++t) {
    KeypointSample s;
    s.q = Eigen::VectorXd::Constant(1, -0.5 + 0.1 * t);
    REQUIRE(projectVirtualPoints(m, d, cam, m.linkIndex("hand"), phi, s.q, s.z));
    ds.push_back(s);
  }
  RegressionOptions o;
  o.parent_link = "hand";
  const RegressionResult r = fitVirtualLinks(m, cam, ds, o);
  INFO(r.message);
  CHECK(r.converged());
  CHECK((r.links.phi - phi).cwiseAbs().maxCoeff() < 1e-9);
  // Without depth there is nothing to start from: the error still asks for an initial_phi.
  o.use_depth = false;
  CHECK_THROWS_WITH(fitVirtualLinks(m, cam, ds, o), Catch::Contains("behind the camera"));
}
