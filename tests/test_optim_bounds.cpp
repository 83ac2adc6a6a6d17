// The trust-region loop with box bounds (projected Levenberg-Marquardt /
// Gauss-Newton, optim/trust_region.hpp): minima inside and on the boundary of
// the box, against closed forms, and bad bounds.
//
// The step is solved for the coordinates not held at a bound (an active set), so a minimum on the
// boundary is reached as fast as one inside; random box-constrained linear problems are checked
// against their exact constrained minimum.

#include <catch2/catch.hpp>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "kinegrad/optim/least_squares.hpp"
#include "support/random.hpp"

using namespace kinegrad;
using namespace kinegrad::optim;

namespace {

// r = (10 (y − x²), 1 − x): ½|r|² is half the Rosenbrock function, minimum at (1, 1).
bool rosenbrockResiduals(const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
  r.resize(2);
  r << 10 * (p[1] - p[0] * p[0]), 1 - p[0];
  if (J) {
    J->resize(2, 2);
    *J << -20 * p[0], 10, -1, 0;
  }
  return true;
}

}  // namespace

TEST_CASE("bounded least squares: x − c with a box is solved by clamping c", "[optim]") {
  const Eigen::Vector3d c(2.0, -0.3, -5.0);
  auto f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r = x - c;
    if (J) *J = Eigen::MatrixXd::Identity(3, 3);
    return true;
  };
  for (auto method : {LeastSquaresMethod::LevenbergMarquardt, LeastSquaresMethod::GaussNewton}) {
    LeastSquaresOptions o;
    o.method = method;
    o.lower = Eigen::Vector3d(-1, -1, -1);
    o.upper = Eigen::Vector3d(1, 1, 1);
    Eigen::VectorXd x = Eigen::Vector3d(5, 5, 5);  // outside: projected first
    const LeastSquaresResult r = solveLeastSquares(f, x, o);
    INFO(r.message);
    CHECK(r.converged());
    CHECK(std::abs(x[0] - 1.0) <= 1e-12);  // clamped at the upper bound
    CHECK(std::abs(x[1] + 0.3) <= 1e-7);   // inside: the free minimum
    CHECK(std::abs(x[2] + 1.0) <= 1e-12);  // clamped at the lower bound
    CHECK(std::abs(r.final_cost - 0.5 * (1.0 + 16.0)) <= 1e-7);
  }
}

TEST_CASE("bounded least squares: Rosenbrock with x <= 0.5 stops at (0.5, 0.25)", "[optim]") {
  // On x = 0.5 the best y makes the first residual zero: y = x² = 0.25; cost ½ (1 − 0.5)² = 0.125.
  LeastSquaresOptions o;
  o.max_iterations = 200;
  o.lower = Eigen::Vector2d(-2, -2);
  o.upper = Eigen::Vector2d(0.5, 2);
  Eigen::VectorXd x = Eigen::Vector2d(-1.2, 1.0);
  const LeastSquaresResult r = solveLeastSquares(rosenbrockResiduals, x, o);
  INFO(r.message);
  CHECK(std::abs(x[0] - 0.5) <= 1e-12);   // on the bound, never beyond
  CHECK(std::abs(x[1] - 0.25) <= 1e-6);   // the constrained minimum
  CHECK(r.converged());
  CHECK(r.final_cost >= 0.125 - 1e-12);   // never below the constrained minimum
  CHECK(r.final_cost - 0.125 <= 1e-10);
  CHECK(r.final_cost < r.initial_cost);
  // Without the bound the same start reaches (1, 1).
  LeastSquaresOptions free = o;
  free.lower.resize(0);
  free.upper.resize(0);
  Eigen::VectorXd y = Eigen::Vector2d(-1.2, 1.0);
  CHECK(solveLeastSquares(rosenbrockResiduals, y, free).converged());
  CHECK((y - Eigen::Vector2d(1, 1)).norm() <= 1e-6);
}

TEST_CASE("bounded least squares: random linear problems in a box reach their exact constrained minimum",
          "[optim]") {
  // ½|A x − b|² over [-1, 1]²: the exact minimum is the free one if it is inside, else the best of
  // the four edges' clamped 1-D minima. The solver used to solve the full step and clamp it; from a
  // start on a bound the clamped step was often nothing, and it stopped there: on 20 000 such
  // problems LM ended above the minimum in 11 513 (6 338 of them "converged") and Gauss-Newton in
  // 13 993, every one "converged".
  auto exact = [](const Eigen::Matrix2d& A, const Eigen::Vector2d& b) {
    auto c = [&](const Eigen::Vector2d& x) { return 0.5 * (A * x - b).squaredNorm(); };
    double best = std::numeric_limits<double>::infinity();
    const Eigen::Vector2d xu = A.colPivHouseholderQr().solve(b);
    if (xu.cwiseAbs().maxCoeff() <= 1) best = c(xu);
    for (int fix = 0; fix < 2; ++fix)
      for (double v : {-1.0, 1.0}) {
        const int o = 1 - fix;
        const Eigen::Vector2d a = A.col(o), rest = b - A.col(fix) * v;
        const double t = a.squaredNorm() > 0 ? std::clamp(a.dot(rest) / a.squaredNorm(), -1.0, 1.0) : 0.0;
        Eigen::Vector2d x;
        x[fix] = v;
        x[o] = t;
        best = std::min(best, c(x));
      }
    return best;
  };
  KGTEST_SEEDED_RNG_FROM(rng, 7);
  std::uniform_real_distribution<double> u(-1, 1);
  int reached[2] = {0, 0};
  const int n = 400;
  for (int trial = 0; trial < n; ++trial) {
    Eigen::Matrix2d A;
    A << u(rng), u(rng), u(rng), u(rng);
    const Eigen::Vector2d b(3 * u(rng), 3 * u(rng));
    Eigen::VectorXd x0 = Eigen::Vector2d(u(rng), u(rng));
    if (trial % 2) x0 = x0.array().round().eval();  // start on a bound or a corner
    auto f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
      r = A * x - b;
      if (J) *J = A;
      return true;
    };
    const double best = exact(A, b);
    for (int m = 0; m < 2; ++m) {
      LeastSquaresOptions o;
      o.method = m ? LeastSquaresMethod::GaussNewton : LeastSquaresMethod::LevenbergMarquardt;
      o.lower = Eigen::Vector2d(-1, -1);
      o.upper = Eigen::Vector2d(1, 1);
      Eigen::VectorXd x = x0;
      const LeastSquaresResult r = solveLeastSquares(f, x, o);
      INFO("trial " << trial << (m ? " GN: " : " LM: ") << r.message);
      CHECK(x.cwiseAbs().maxCoeff() <= 1.0);
      CHECK(r.final_cost >= best - 1e-12 * (1 + best));
      const bool at_min = r.final_cost <= best + 1e-9 * (1 + best);
      if (at_min) ++reached[m];
      if (r.converged()) CHECK(at_min);  // a converged status is never above the minimum
      // The reported gradient is the one the stopping test used (over the coordinates not held).
      if (r.status == Status::GradientTooSmall) CHECK(r.final_gradient_max_norm <= o.gradient_tolerance);
    }
  }
  CHECK(reached[0] == n);        // LM: every one
  CHECK(reached[1] >= 0.97 * n);  // Gauss-Newton: its line search may still fail (honestly) on a few
}

TEST_CASE("bounded least squares: bad bounds are clear errors", "[optim]") {
  LeastSquaresOptions o;
  Eigen::VectorXd x = Eigen::Vector2d(0, 0);
  o.lower = Eigen::Vector3d(0, 0, 0);
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, x, o), SizeError);
  o.lower = Eigen::Vector2d(1, 0);
  o.upper = Eigen::Vector2d(0, 1);
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, x, o), ValueError);
}
