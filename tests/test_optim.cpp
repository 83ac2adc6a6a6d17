// Optimisers on standard problems: Rosenbrock, linear least squares, a cost
// that turns NaN, a box-constrained quadratic, robust line fitting.

#include <catch2/catch.hpp>

#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>

#include "kinegrad/optim/adam.hpp"
#include "kinegrad/optim/gradient_descent.hpp"
#include "kinegrad/optim/least_squares.hpp"
#include "support/random.hpp"

using namespace kinegrad;
using namespace kinegrad::optim;

namespace {

// f = (1 − x)² + 100 (y − x²)², minimum 0 at (1, 1).
double rosenbrock(const Eigen::VectorXd& p, Eigen::VectorXd* g) {
  const double x = p[0], y = p[1];
  if (g) {
    g->resize(2);
    (*g)[0] = -2 * (1 - x) - 400 * x * (y - x * x);
    (*g)[1] = 200 * (y - x * x);
  }
  return (1 - x) * (1 - x) + 100 * (y - x * x) * (y - x * x);
}

// The same as residuals r = (1 − x, 10 (y − x²)): cost ½|r|² = f/2.
bool rosenbrockResiduals(const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
  r.resize(2);
  r << 1 - p[0], 10 * (p[1] - p[0] * p[0]);
  if (J) {
    J->resize(2, 2);
    *J << -1, 0, -20 * p[0], 10;
  }
  return true;
}

}  // namespace

TEST_CASE("gradient descent with line search solves Rosenbrock", "[optim]") {
  Eigen::VectorXd x(2);
  x << -1.2, 1.0;
  GradientDescentOptions o;
  o.line_search = true;
  o.max_iterations = 50000;
  o.gradient_tolerance = 1e-7;
  const SolverResult s = gradientDescent(rosenbrock, x, o);
  INFO(s.message << " after " << s.iterations);
  CHECK(s.status == Status::GradientTooSmall);
  CHECK(s.converged());
  CHECK(s.initial_cost == Approx(24.2));
  CHECK(s.final_cost < 1e-10);
  CHECK((x - Eigen::Vector2d(1, 1)).norm() < 1e-4);
}

TEST_CASE("fixed-step gradient descent reports MaxIterations, not an exception", "[optim]") {
  Eigen::VectorXd x(2);
  x << -1.2, 1.0;
  GradientDescentOptions o;
  o.step_size = 1e-4;
  o.max_iterations = 100;
  const SolverResult s = gradientDescent(rosenbrock, x, o);
  CHECK(s.status == Status::MaxIterations);
  CHECK_FALSE(s.converged());
  CHECK(s.iterations == 100);
  CHECK(s.final_cost < s.initial_cost);
  CHECK(std::string(toString(s.status)) == "MaxIterations");
}

TEST_CASE("Adam solves Rosenbrock", "[optim]") {
  Eigen::VectorXd x(2);
  x << -1.2, 1.0;
  AdamOptions o;
  o.learning_rate = 0.02;
  o.max_iterations = 20000;
  o.gradient_tolerance = 1e-8;
  o.keep_best = true;
  const SolverResult s = adam(rosenbrock, x, o);
  INFO(s.message << " after " << s.iterations);
  CHECK(s.final_cost < 1e-8);
  CHECK((x - Eigen::Vector2d(1, 1)).norm() < 1e-3);
}

TEST_CASE("Levenberg-Marquardt and Gauss-Newton solve Rosenbrock as least squares", "[optim]") {
  for (auto method : {LeastSquaresMethod::LevenbergMarquardt, LeastSquaresMethod::GaussNewton}) {
    Eigen::VectorXd x(2);
    x << -1.2, 1.0;
    LeastSquaresOptions o;
    o.method = method;
    const LeastSquaresResult res = solveLeastSquares(rosenbrockResiduals, x, o);
    INFO(res.message);
    CHECK(res.converged());
    CHECK(res.initial_cost == Approx(12.1));
    CHECK(res.final_cost < 1e-20);
    CHECK((x - Eigen::Vector2d(1, 1)).norm() < 1e-10);
    INFO("method " << int(method) << " iterations " << res.iterations);
    CHECK(res.iterations < 50);
  }
}

TEST_CASE("least squares on a linear problem matches QR in one step", "[optim]") {
  KGTEST_SEEDED_RNG_FROM(rng, 12345);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd A(20, 4);
  Eigen::VectorXd b(20);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = n01(rng);
  for (int i = 0; i < 20; ++i) b[i] = n01(rng);
  const Eigen::VectorXd x_qr = A.colPivHouseholderQr().solve(b);
  auto f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r = A * x - b;
    if (J) *J = A;
    return true;
  };
  for (auto method : {LeastSquaresMethod::GaussNewton, LeastSquaresMethod::LevenbergMarquardt}) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
    LeastSquaresOptions o;
    o.method = method;
    o.initial_lambda = 1e-12;
    const LeastSquaresResult res = solveLeastSquares(f, x, o);
    INFO(res.message);
    CHECK(res.converged());
    CHECK((x - x_qr).norm() < 1e-10);
    CHECK(res.iterations <= 2);
    CHECK((res.JtJ - A.transpose() * A).norm() < 1e-10);
  }
}

TEST_CASE("Gauss-Newton on a rank-deficient problem reports LinearSolverFailed", "[optim]") {
  auto f = [](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r.resize(3);
    r << x[0] + x[1] - 1, 2 * (x[0] + x[1]) - 3, x[0] + x[1];
    if (J) {
      J->resize(3, 2);
      *J << 1, 1, 2, 2, 1, 1;
    }
    return true;
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  LeastSquaresOptions o;
  o.method = LeastSquaresMethod::GaussNewton;
  const LeastSquaresResult res = solveLeastSquares(f, x, o);
  CHECK(res.status == Status::LinearSolverFailed);
  CHECK(res.message.find("rank") != std::string::npos);
  // LM's damping regularises it: the cost still reaches the minimum along x0 + x1.
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2);
  const LeastSquaresResult lm = solveLeastSquares(f, y, LeastSquaresOptions{});
  CHECK(std::abs(y[0] + y[1] - (1 + 6) / 6.0) < 1e-6);
  CHECK(lm.final_cost < lm.initial_cost);
}

TEST_CASE("a cost that turns NaN stops every solver with a status that says so", "[optim]") {
  // sqrt-barrier: f = (x − 3)² + sqrt(2 − x) is NaN for x > 2; fixed steps overshoot into it.
  auto f = [](const Eigen::VectorXd& p, Eigen::VectorXd* g) {
    const double x = p[0];
    if (g) {
      g->resize(1);
      (*g)[0] = 2 * (x - 3) - 0.5 / std::sqrt(2 - x);
    }
    return (x - 3) * (x - 3) + std::sqrt(2 - x);
  };
  {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.0);
    GradientDescentOptions o;
    o.step_size = 1.0;
    const SolverResult s = gradientDescent(f, x, o);
    CHECK(s.status == Status::NonFiniteCost);
    CHECK(s.message.find("not finite") != std::string::npos);
    CHECK(std::isfinite(x[0]));
    CHECK(x[0] <= 2.0);
    CHECK(std::isfinite(s.final_cost));
  }
  {
    // The line search backtracks out of the NaN region instead.
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.0);
    GradientDescentOptions o;
    o.step_size = 1.0;
    o.line_search = true;
    o.max_iterations = 200;
    const SolverResult s = gradientDescent(f, x, o);
    CHECK(std::isfinite(s.final_cost));
    CHECK(x[0] <= 2.0);
  }
  {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1.9);
    AdamOptions o;
    o.learning_rate = 0.5;
    const SolverResult s = adam(f, x, o);
    CHECK(s.status == Status::NonFiniteCost);
    CHECK(std::isfinite(x[0]));
  }
  {
    auto nan_grad = [](const Eigen::VectorXd& p, Eigen::VectorXd* g) {
      if (g) *g = Eigen::VectorXd::Constant(p.size(), std::numeric_limits<double>::quiet_NaN());
      return p.squaredNorm();
    };
    Eigen::VectorXd x = Eigen::VectorXd::Ones(3);
    CHECK(gradientDescent(nan_grad, x).status == Status::NonFiniteGradient);
    CHECK(adam(nan_grad, x).status == Status::NonFiniteGradient);
  }
  {
    auto r_nan = [](const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
      r.resize(1);
      r[0] = std::log(p[0]);  // NaN for p < 0; the GN step from 3 overshoots below 0
      if (J) {
        J->resize(1, 1);
        (*J)(0, 0) = 1 / p[0];
      }
      return true;
    };
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 3.0);
    const LeastSquaresResult res = solveLeastSquares(r_nan, x);
    CHECK(res.status == Status::NonFiniteCost);
    auto j_nan = [](const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
      r = p;
      if (J) *J = Eigen::MatrixXd::Constant(1, 1, std::numeric_limits<double>::infinity());
      return true;
    };
    Eigen::VectorXd y = Eigen::VectorXd::Constant(1, 1.0);
    CHECK(solveLeastSquares(j_nan, y).status == Status::NonFiniteGradient);
  }
}

TEST_CASE("box-constrained quadratic: projected GD and Adam find the clamped minimum", "[optim]") {
  // f = ½ |x − c|², c outside the box [0, 1]³ in two coordinates.
  const Eigen::Vector3d c(2.0, -1.0, 0.5);
  auto f = [&](const Eigen::VectorXd& x, Eigen::VectorXd* g) {
    if (g) *g = x - c;
    return 0.5 * (x - c).squaredNorm();
  };
  const Eigen::Vector3d expected(1.0, 0.0, 0.5);
  FeasibleSet box;
  box.lower = Eigen::VectorXd::Zero(3);
  box.upper = Eigen::VectorXd::Ones(3);
  {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(3, 0.3);
    GradientDescentOptions o;
    o.step_size = 0.5;
    o.bounds = box;
    bool inside = true;
    o.callback = [&](const IterationInfo& info) {
      inside = inside && (info.x->array() >= 0).all() && (info.x->array() <= 1).all();
      return true;
    };
    const SolverResult s = gradientDescent(f, x, o);
    CHECK(s.status == Status::GradientTooSmall);
    CHECK(inside);
    CHECK((x - expected).norm() < 1e-9);
    // The raw gradient is not small at the solution; the projected one is.
    CHECK(s.final_gradient_max_norm < 1e-10);
  }
  {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(3, 5.0);  // infeasible start is projected first
    AdamOptions o;
    o.learning_rate = 0.05;
    o.max_iterations = 5000;
    o.gradient_tolerance = 1e-8;
    o.bounds = box;
    const SolverResult s = adam(f, x, o);
    INFO(s.message);
    CHECK((x - expected).norm() < 1e-6);
  }
}

TEST_CASE("robust losses resist outliers in a line fit", "[optim]") {
  KGTEST_SEEDED_RNG_FROM(rng, 777);
  std::normal_distribution<double> noise(0.0, 0.01);
  const int n = 40;
  Eigen::VectorXd t(n), y(n);
  for (int i = 0; i < n; ++i) {
    t[i] = i / double(n);
    y[i] = 2.0 * t[i] + 0.5 + noise(rng);
  }
  for (int i = 0; i < n; i += 8) y[i] += 5.0;  // five gross outliers
  auto f = [&](const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r = (p[0] * t.array() + p[1]).matrix() - y;
    if (J) {
      J->resize(n, 2);
      J->col(0) = t;
      J->col(1).setOnes();
    }
    return true;
  };
  auto fit = [&](RobustLoss loss) {
    Eigen::VectorXd p = Eigen::VectorXd::Zero(2);
    LeastSquaresOptions o;
    o.loss = loss;
    o.max_iterations = 200;
    solveLeastSquares(f, p, o);
    return (p - Eigen::Vector2d(2.0, 0.5)).norm();
  };
  const double plain = fit(RobustLoss::trivial());
  const double huber = fit(RobustLoss::huber(0.05));
  const double cauchy = fit(RobustLoss::cauchy(0.05));
  INFO("plain " << plain << " huber " << huber << " cauchy " << cauchy);
  // Measured at this seed: plain 1.149, Huber 0.0161, Cauchy 0.00241; bounds at 2x margin.
  CHECK(plain > 0.5);
  CHECK(huber < 0.032);
  CHECK(cauchy < 0.005);
  CHECK(RobustLoss::huber(1).rho(4.0) == Approx(3.0));
  CHECK(RobustLoss::cauchy(1).weight(1.0) == Approx(0.5));
}

TEST_CASE("optimisers reject malformed options and bounds", "[optim]") {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  GradientDescentOptions o;
  o.bounds.lower = Eigen::VectorXd::Zero(3);
  CHECK_THROWS_AS(gradientDescent(rosenbrock, x, o), SizeError);
  o.bounds.lower = Eigen::Vector2d(1, 1);
  o.bounds.upper = Eigen::Vector2d(0, 2);
  CHECK_THROWS_AS(gradientDescent(rosenbrock, x, o), ValueError);
  AdamOptions a;
  a.learning_rate = -1;
  CHECK_THROWS_AS(adam(rosenbrock, x, a), ValueError);
  Eigen::VectorXd empty;
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, empty), SizeError);
  LeastSquaresOptions l;
  l.loss = RobustLoss::huber(-1);
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, x, l), ValueError);
  // A negative iteration count or a NaN / negative tolerance is a ValueError naming it (max_iterations
  // = -1 used to run as 0, and a NaN tolerance silently disabled its test).
  GradientDescentOptions gd_bad;
  gd_bad.max_iterations = -1;
  CHECK_THROWS_WITH(gradientDescent(rosenbrock, x, gd_bad), Catch::Contains("max_iterations must be >= 0, got -1"));
  AdamOptions adam_bad;
  adam_bad.gradient_tolerance = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(adam(rosenbrock, x, adam_bad), Catch::Contains("tolerances must be >= 0"));
  LeastSquaresOptions ls_bad;
  ls_bad.max_iterations = -1;
  CHECK_THROWS_WITH(solveLeastSquares(rosenbrockResiduals, x, ls_bad),
                    Catch::Contains("max_iterations must be >= 0, got -1"));
  ls_bad.max_iterations = 50;
  ls_bad.function_tolerance = -1;
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, x, ls_bad), ValueError);
  ls_bad.function_tolerance = 0;
  ls_bad.cost_threshold = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(solveLeastSquares(rosenbrockResiduals, x, ls_bad), ValueError);
  // max_iterations = 0 is allowed: the start is evaluated and returned.
  Eigen::VectorXd x0 = Eigen::Vector2d(-1, 1);
  LeastSquaresOptions zero;
  zero.max_iterations = 0;
  const SolverResult r0 = solveLeastSquares(rosenbrockResiduals, x0, zero);
  CHECK(r0.status == Status::MaxIterations);
  CHECK(x0 == Eigen::Vector2d(-1, 1));
  int calls = 0;
  GradientDescentOptions stop;
  stop.callback = [&](const IterationInfo&) { return ++calls < 3; };
  CHECK(gradientDescent(rosenbrock, x, stop).status == Status::StoppedByCallback);
  CHECK(calls == 3);
}

TEST_CASE("Adam's iterates are Kingma & Ba's bias-corrected update, by hand", "[optim]") {
  // f(x) = x², x0 = 1, α = 0.1, β1 = 0.9, β2 = 0.999, ε = 1e-8. Step 1: g = 2, m = 0.2, v = 0.004,
  // m̂ = 2, v̂ = 4: x1 = 1 − 0.1·2/(2 + 1e-8) = 0.9000000005. Step 2: g = 1.8, m = 0.36, v = 0.007236,
  // m̂ = 0.36/0.19, v̂ = 0.007236/0.001999: x2 = 0.8004122286917928; step 3: x3 = 0.7015862729460303.
  // Without the bias corrections or with m ← β1·m + g the first step alone is off by a factor of 10 or more.
  auto square = [](const Eigen::VectorXd& p, Eigen::VectorXd* g) {
    if (g) *g = 2 * p;
    return p.squaredNorm();
  };
  const double expected[] = {0.9000000005, 0.8004122286917928, 0.7015862729460303};
  for (int iterations = 1; iterations <= 3; ++iterations) {
    INFO(iterations << " iteration(s)");
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1.0);
    AdamOptions o;
    o.learning_rate = 0.1;
    o.max_iterations = iterations;
    const SolverResult s = adam(square, x, o);
    CHECK(s.status == Status::MaxIterations);
    CHECK(s.iterations == iterations);
    CHECK_THAT(x[0], Catch::Matchers::WithinAbs(expected[iterations - 1], 1e-15));
  }
  // A constant gradient a: m̂ = a and v̂ = a² at every step, so each coordinate moves by α·a/(|a| + ε).
  auto linear = [](const Eigen::VectorXd& p, Eigen::VectorXd* g) {
    if (g) *g = Eigen::Vector2d(3.0, -0.5);
    return 3.0 * p[0] - 0.5 * p[1];
  };
  Eigen::VectorXd x = Eigen::Vector2d(0.0, 0.0);
  AdamOptions o;
  o.learning_rate = 0.01;
  o.max_iterations = 4;
  adam(linear, x, o);
  CHECK_THAT(x[0], Catch::Matchers::WithinAbs(-4 * 0.01 * 3.0 / (3.0 + 1e-8), 1e-15));
  CHECK_THAT(x[1], Catch::Matchers::WithinAbs(4 * 0.01 * 0.5 / (0.5 + 1e-8), 1e-15));
}
