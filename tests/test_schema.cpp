// Virtual-link regression (the extended body schema): recovery of a known φ̄ by LM/GN/GD, and
// uncertainty. Derivatives are in test_schema_derivatives.cpp; outliers, masks, solver agreement,
// bad input and the extended model with its file format in test_schema_solvers.cpp.

#include <catch2/catch.hpp>

#include <cstdio>
#include <random>

#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"
#include "kinegrad/schema/virtual_links.hpp"
#include "support/iiwa_fixtures.hpp"
#include "support/random.hpp"
#include "support/schema_fixtures.hpp"

using namespace kinegrad;
using namespace kinegrad::schema;

using kgtest::makeDataset;
using kgtest::randomConfiguration;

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
