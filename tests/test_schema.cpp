// Virtual-link regression (the extended body schema): Jacobians, recovery of a
// known φ̄ by LM/GN/GD/Adam, uncertainty, outliers, masks, bad input, and the
// extended model with its file format.

#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <random>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"
#include "kinegrad/schema/virtual_links.hpp"
#include "support/gradient_check.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"

using namespace kinegrad;
using namespace kinegrad::schema;

namespace {

// A configuration near a typical pose, within half the joint ranges.
Eigen::VectorXd randomConfiguration(const Model<double>& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::VectorXd q0 = kgtest::iiwaTypicalConfiguration();
  Eigen::VectorXd q(m.nq());
  for (int i = 0; i < m.nq(); ++i) q[i] = std::min(std::max(q0[i] + 0.6 * u(rng), m.lowerLimits()[i]), m.upperLimits()[i]);
  return q;
}

// N samples of exact (optionally noisy) keypoints of the virtual points phi on iiwa_link_ee.
KeypointDataset makeDataset(const Model<double>& m, const PinholeCamera& cam, const Eigen::Matrix3Xd& phi, int N,
                            std::mt19937& rng, double sigma_px = 0, double sigma_depth = 0) {
  std::normal_distribution<double> n01;
  Data<double> d(m);
  const int ee = m.linkIndex("iiwa_link_ee");
  KeypointDataset ds;
  for (int t = 0; t < N; ++t) {
    KeypointSample s;
    s.q = randomConfiguration(m, rng);
    Matrix3X<double> z;
    REQUIRE(projectVirtualPoints(m, d, cam, ee, Matrix3X<double>(phi), s.q, z));
    for (int k = 0; k < z.cols(); ++k) {
      z(0, k) += sigma_px * n01(rng);
      z(1, k) += sigma_px * n01(rng);
      z(2, k) += sigma_depth * n01(rng);
    }
    s.z = z;
    ds.push_back(s);
  }
  return ds;
}

}  // namespace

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

TEST_CASE("LM and GN recover a known phi from 15 noise-free samples to 1e-12 in a few iterations", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 42);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  const KeypointDataset ds = makeDataset(m, cam, phi, 15, rng);
  for (auto method : {RegressionMethod::LevenbergMarquardt, RegressionMethod::GaussNewton}) {
    RegressionOptions o;
    o.method = method;
    o.true_phi = phi;
    const RegressionResult res = fitVirtualLinks(m, cam, ds, o);
    INFO(res.message << ", " << res.iterations << " iterations");
    CHECK(res.converged());
    CHECK((res.links.phi - phi).squaredNorm() < 1e-12);
    CHECK(res.iterations <= 8);
    CHECK(res.links.parent_link == "iiwa_link_ee");
    CHECK(res.outlier_samples.empty());
    CHECK(res.rms_pixel_error < 1e-6);
    CHECK(res.mse_to_truth.size() == static_cast<size_t>(res.iterations + 1));
    CHECK(res.mse_to_truth.back() < res.mse_to_truth.front());
  }
}

TEST_CASE("gradient descent as in the paper converges, MSE to the true phi per step", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  KGTEST_SEEDED_RNG_FROM(rng, 7);
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  const KeypointDataset ds = makeDataset(m, cam, phi, 15, rng);
  RegressionOptions o;
  o.method = RegressionMethod::GradientDescent;
  o.true_phi = phi;
  o.gradient_descent.gradient_tolerance = 1e-6;
  const RegressionResult gd = fitVirtualLinks(m, cam, ds, o);
  INFO("GD: " << gd.message << ", " << gd.iterations << " steps, final MSE "
              << gd.mse_to_truth.back());
  // Measured at this seed: 24 steps (bound 2x), final MSE 2.8e-26 and MSE[20]/MSE[0] = 3e-20 (round-off
  // floor: bounds 1000x above it). The paper reports ~50 steps; the MSE falls monotonically.
  CHECK(gd.converged());
  CHECK(gd.iterations < 50);
  CHECK(gd.mse_to_truth.back() < 1e-22);
  REQUIRE(gd.mse_to_truth.size() > 20);
  CHECK(gd.mse_to_truth[20] < 1e-16 * gd.mse_to_truth[0]);
  for (size_t i = 1; i < gd.mse_to_truth.size(); ++i) CHECK(gd.mse_to_truth[i] <= gd.mse_to_truth[i - 1] * (1 + 1e-9));
  o.method = RegressionMethod::Adam;
  const RegressionResult ad = fitVirtualLinks(m, cam, ds, o);
  INFO("Adam: " << ad.message << ", " << ad.iterations << " steps");
  CHECK((ad.links.phi - phi).norm() < 1e-12);  // 1.1e-15 measured (round-off floor), after 620 steps
}

TEST_CASE("with 1 px noise the error is consistent with the reported covariance (chi-square, 3K dof)", "[schema]") {
  const Model<double> m = robots::iiwa14();
  const PinholeCamera cam = kgtest::iiwaCamera();
  const Eigen::Matrix3Xd phi = kgtest::iiwaVirtualPoints();
  const int trials = 200;
  double sum_nees = 0, sum_rcs = 0;
  for (int trial = 0; trial < trials; ++trial) {
    KGTEST_SEEDED_RNG_FROM(rng, 1000 + trial);
    const KeypointDataset ds = makeDataset(m, cam, phi, 15, rng, 1.0, 0.005);
    RegressionOptions o;
    o.sigma = Eigen::Vector3d(1.0, 1.0, 0.005);
    const RegressionResult res = fitVirtualLinks(m, cam, ds, o);
    INFO(res.message);
    REQUIRE(res.converged());
    const Eigen::VectorXd e = Eigen::Map<const Eigen::VectorXd>(Eigen::Matrix3Xd(res.links.phi - phi).data(), 9);
    sum_nees += e.dot(res.covariance.ldlt().solve(e));
    sum_rcs += res.reduced_chi_square;
    CHECK(res.links.stddev().allFinite());
  }
  const double mean_nees = sum_nees / trials, mean_rcs = sum_rcs / trials;
  INFO("mean normalised squared error " << mean_nees << " (chi-square mean 9), mean reduced chi-square " << mean_rcs);
  // If the covariance is right, each trial's normalised squared error is (to first order) chi-square with
  // 9 dof, and their sum over N independent seeds is chi-square(9N): the mean has expectation 9 and
  // standard deviation sqrt(2·9/N) = 0.30 for N = 200. The bounds are 9 ± 4 sd = [7.8, 10.2]
  // (a correct covariance fails them with probability < 1e-4 per seed set; the linearisation's bias
  // is small: mean 9.19 measured at the default seeds). A covariance 1.35× too large gives a mean of about 9/1.35 = 6.7,
  // 1.35× too small 12.2: both fail.
  const double sd = std::sqrt(2.0 * 9.0 / trials);
  CHECK(mean_nees > 9.0 - 4 * sd);
  CHECK(mean_nees < 9.0 + 4 * sd);
  CHECK(mean_rcs == Approx(1.0).margin(0.15));
}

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
