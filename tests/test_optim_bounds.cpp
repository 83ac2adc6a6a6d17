// The trust-region loop with box bounds (projected Levenberg-Marquardt /
// Gauss-Newton, optim/trust_region.hpp): minima inside and on the boundary of
// the box, against closed forms, and bad bounds.
//
// Known limitation (documented in trust_region.hpp): the step is solved for all coordinates and
// then clamped, not restricted to the free ones, so at an active bound convergence is slow
// (linear): the assertions below are what it guarantees, at the accuracy it reaches.

#include <catch2/catch.hpp>

#include <cmath>

#include "kinegrad/optim/least_squares.hpp"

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
  CHECK(std::abs(x[1] - 0.25) <= 1e-3);   // approaching the constrained minimum (slowly, see above)
  CHECK(r.final_cost >= 0.125 - 1e-12);   // never below the constrained minimum
  CHECK(r.final_cost - 0.125 <= 1e-5);
  CHECK(r.final_cost < r.initial_cost);
  // Without the bound the same start reaches (1, 1).
  LeastSquaresOptions free = o;
  free.lower.resize(0);
  free.upper.resize(0);
  Eigen::VectorXd y = Eigen::Vector2d(-1.2, 1.0);
  CHECK(solveLeastSquares(rosenbrockResiduals, y, free).converged());
  CHECK((y - Eigen::Vector2d(1, 1)).norm() <= 1e-6);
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
