// Schema and control benchmarks, each against a baseline in the same run:
//  - T = 10 rollout cost + gradient on the iiwa (K = 3 keypoints): the product
//    (structured, nq dual lanes per step) vs a hand-written fused analytic
//    gradient, the library's structured-analytic path, and the naive
//    all-lanes duals (Dynamic and Dual<double, 70>);
//  - virtual-link regression on 15 samples, K = 3: LM to 1e-12 (total time of
//    fitVirtualLinks, FK included) on the block-diagonal normal equations (the
//    product) and with the dense generic solver, GN, the paper's gradient
//    descent, Adam.
// Paper stack reference (measured by the lead on this machine with
// differentiable-robot-model on torch 1.13 CPU): rollout cost+gradient 4.0 ms,
// regression 90 Adam steps 0.21 s or 2 Gauss-Newton iterations 9–37 ms.

// GCC 12 at -march=native reports -Wmaybe-uninitialized inside Eigen 3.4's
// AVX-512 packet code (avx512fintrin.h's `__m512d __Y = __Y;` idiom), inlined
// through Dual<double, 70> and the fixed-size 3×3 products here, and
// -Warray-bounds / -Wstringop-overread / -Wstringop-overflow for 512-bit packet
// paths on Vector3d that are never taken: false positives in a system header.
// Silenced for this benchmark only, before any include, so a -Werror build works.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wstringop-overread"
#pragma GCC diagnostic ignored "-Wstringop-overflow"
#endif

#include <benchmark/benchmark.h>

#include <algorithm>

#include <cstdio>
#include <random>

#include "kinegrad/control/rollout.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"

using namespace kinegrad;
using namespace kinegrad::control;

namespace {

PinholeCamera benchCamera() {
  return PinholeCamera::lookAt(Intrinsics::fromFieldOfView(55.0 * kinegrad::kPi / 180.0, 640, 480),
                               Eigen::Vector3d(2.0, 0.4, 1.2), Eigen::Vector3d(0.0, 0.0, 0.6));
}

Eigen::Matrix3Xd benchPhi() {
  Eigen::Matrix3Xd phi(3, 3);
  phi.col(0) << 0.10, 0.00, 0.05;
  phi.col(1) << -0.05, 0.08, 0.10;
  phi.col(2) << 0.00, -0.06, 0.15;
  return phi;
}

schema::VirtualLinks benchLinks() {
  schema::VirtualLinks l;
  l.parent_link = "iiwa_link_ee";
  l.phi = benchPhi();
  return l;
}

Eigen::VectorXd typical() {
  Eigen::VectorXd q(7);
  q << 0.35, 0.7, 0.0, -1.2, 0.0, 0.9, 0.0;
  return q;
}

struct RolloutSetup {
  KeypointModel km{robots::iiwa14(), benchCamera(), benchLinks()};
  KeypointModel::Workspace ws{km};
  Eigen::VectorXd theta0 = typical();
  Eigen::MatrixXd U;
  HorizonCost cost;
  explicit RolloutSetup(bool all_steps) {
    std::mt19937 rng(1);
    std::normal_distribution<double> n01;
    U.resize(7, 10);
    for (int i = 0; i < U.size(); ++i) U.data()[i] = 0.02 * n01(rng);
    Eigen::VectorXd goal_q = theta0;
    for (int i = 0; i < 7; ++i) goal_q[i] += 0.2 * n01(rng);
    cost.goal = km.keypoints(ws, goal_q);
    cost.all_steps = all_steps;
    cost.action_weight = 1.0;
  }
};

// The hand-written baseline: FK in double, then per keypoint b = 2 J_projᵀ W e
// and ∂c/∂θ_j = b · (a_j × (p − o_j)) over the supporting joints; no Jacobian
// matrices are formed. Backward accumulation over time as in the product.
double handAnalytic(const KeypointModel& km, Data<double>& data, const Eigen::VectorXd& theta0,
                    const Eigen::MatrixXd& U, const HorizonCost& cost, Eigen::MatrixXd& G) {
  const Model<double>& m = km.model();
  const int nq = m.nq(), T = static_cast<int>(U.cols());
  Eigen::VectorXd theta = theta0;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic> step(nq, T);
  double c = cost.action_weight * U.squaredNorm();
  std::vector<int> chain;
  const int parent = m.frames()[static_cast<size_t>(km.frames()[0])].parent_link;
  for (int ji = m.links()[parent].parent_joint; ji >= 0; ji = m.links()[m.joints()[ji].parent_link].parent_joint)
    if (m.joints()[ji].q_index >= 0) chain.push_back(ji);
  for (int t = 0; t < T; ++t) {
    theta += U.col(t);
    step.col(t).setZero();
    if (!(cost.all_steps || t == T - 1)) continue;
    forwardKinematics(m, data, theta);
    Eigen::Vector3d b_sum = Eigen::Vector3d::Zero(), pb_sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d J;
    for (size_t k = 0; k < km.frames().size(); ++k) {
      const Eigen::Vector3d& p = data.world_T_frame[static_cast<size_t>(km.frames()[k])].t;
      const Projection<double> pr = km.camera().project<double>(p, &J);
      Eigen::Vector3d we;
      for (int i = 0; i < 3; ++i) {
        const double e = cost.weights[i] == 0 ? 0.0 : pr.uvd[i] - cost.goal(i, static_cast<Eigen::Index>(k));
        we[i] = cost.weights[i] * e;
        c += we[i] * e;
      }
      const Eigen::Vector3d b = 2.0 * (J.transpose() * we);
      b_sum += b;
      pb_sum += p.cross(b);
    }
    // Σ_k b_k · (a × (p_k − o)) = a · (Σ_k p_k × b_k − o × Σ_k b_k).
    for (int ji : chain) {
      const Joint<double>& j = m.joints()[ji];
      const RigidTransform<double>& wTj = data.world_T_joint[ji];
      const Eigen::Vector3d a = kinegrad::detail::worldAxis(j, wTj);
      step(j.q_index, t) = a.dot(pb_sum - wTj.t.cross(b_sum));
    }
  }
  G.resize(nq, T);
  Eigen::VectorXd acc = Eigen::VectorXd::Zero(nq);
  for (int t = T - 1; t >= 0; --t) {
    acc += step.col(t);
    G.col(t) = acc + 2 * cost.action_weight * U.col(t);
  }
  return c;
}

void BM_RolloutGrad_HandAnalytic(benchmark::State& st, bool AllSteps) {
  RolloutSetup s(AllSteps);
  Eigen::MatrixXd G, G_ref;
  rolloutCost(s.km, s.ws, s.theta0, s.U, s.cost, &G_ref);
  handAnalytic(s.km, s.ws.data, s.theta0, s.U, s.cost, G);
  if ((G - G_ref).cwiseAbs().maxCoeff() > 1e-9 * G_ref.cwiseAbs().maxCoeff()) st.SkipWithError("baseline disagrees");
  for (auto _ : st) {
    benchmark::DoNotOptimize(handAnalytic(s.km, s.ws.data, s.theta0, s.U, s.cost, G));
    benchmark::ClobberMemory();
  }
}

void BM_RolloutGrad(benchmark::State& st, bool AllSteps, RolloutGradient method) {
  RolloutSetup s(AllSteps);
  Eigen::MatrixXd G;
  for (auto _ : st) {
    benchmark::DoNotOptimize(rolloutCost(s.km, s.ws, s.theta0, s.U, s.cost, &G, method));
    benchmark::ClobberMemory();
  }
}

void BM_RolloutGrad_NaiveDual70(benchmark::State& st, bool AllSteps) {
  RolloutSetup s(AllSteps);
  using D = Dual<double, 70>;
  const Model<D> md = s.km.model().cast<D>();
  Data<D> dd(md);
  Eigen::MatrixXd G;
  for (auto _ : st) {
    benchmark::DoNotOptimize(rolloutCostNaive(s.km, md, dd, s.theta0, s.U, s.cost, &G));
    benchmark::ClobberMemory();
  }
}

struct RegressionSetup {
  Model<double> model = robots::iiwa14();
  PinholeCamera camera = benchCamera();
  schema::KeypointDataset ds;
  RegressionSetup() {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-0.6, 0.6);
    Data<double> d(model);
    for (int t = 0; t < 15; ++t) {
      schema::KeypointSample s;
      s.q = typical();
      for (int i = 0; i < 7; ++i) s.q[i] += u(rng);
      Matrix3X<double> z;
      schema::projectVirtualPoints(model, d, camera, model.linkIndex("iiwa_link_ee"), Matrix3X<double>(benchPhi()),
                                   s.q, z);
      s.z = z;
      ds.push_back(s);
    }
  }
};

void BM_Regression(benchmark::State& st, schema::RegressionMethod method, bool block = true) {
  RegressionSetup s;
  schema::RegressionOptions o;
  o.method = method;
  o.block_normal_equations = block;
  o.gradient_descent.gradient_tolerance = 1e-6;
  schema::RegressionResult res;
  for (auto _ : st) {
    res = schema::fitVirtualLinks(s.model, s.camera, s.ds, o);
    benchmark::DoNotOptimize(res.links.phi.data());
  }
  const double err = (res.links.phi - benchPhi()).squaredNorm();
  st.counters["sq_error"] = err;
  st.counters["iterations"] = res.iterations;
  if (err > 1e-12) std::fprintf(stderr, "%s: %s\n", res.message.c_str(), optim::toString(res.status));
  if (method == schema::RegressionMethod::LevenbergMarquardt && err > 1e-12) st.SkipWithError("LM missed 1e-12");
}

}  // namespace

// With --benchmark_repetitions=N, also report the minimum (the least-disturbed
// run on a shared machine).
double minOf(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
#define KG_BENCH(...) BENCHMARK_CAPTURE(__VA_ARGS__)->ComputeStatistics("min", minOf)

KG_BENCH(BM_RolloutGrad_HandAnalytic, x, true)->Name("rollout_T10_allsteps/hand_analytic_baseline");
KG_BENCH(BM_RolloutGrad, x, true, RolloutGradient::StructuredDual)->Name("rollout_T10_allsteps/structured_dual");
KG_BENCH(BM_RolloutGrad, x, true, RolloutGradient::StructuredAnalytic)
    ->Name("rollout_T10_allsteps/structured_analytic");
KG_BENCH(BM_RolloutGrad, x, true, RolloutGradient::NaiveDual)->Name("rollout_T10_allsteps/naive_dual_dynamic");
KG_BENCH(BM_RolloutGrad_NaiveDual70, x, true)->Name("rollout_T10_allsteps/naive_dual_70");
KG_BENCH(BM_RolloutGrad_HandAnalytic, x, false)->Name("rollout_T10_final/hand_analytic_baseline");
KG_BENCH(BM_RolloutGrad, x, false, RolloutGradient::StructuredDual)->Name("rollout_T10_final/structured_dual");
KG_BENCH(BM_RolloutGrad, x, false, RolloutGradient::StructuredAnalytic)
    ->Name("rollout_T10_final/structured_analytic");
KG_BENCH(BM_RolloutGrad_NaiveDual70, x, false)->Name("rollout_T10_final/naive_dual_70");
KG_BENCH(BM_Regression, lm, schema::RegressionMethod::LevenbergMarquardt)->Name("regression_15x3/lm");
KG_BENCH(BM_Regression, lm_dense, schema::RegressionMethod::LevenbergMarquardt, false)
    ->Name("regression_15x3/lm_dense_generic");
KG_BENCH(BM_Regression, gn, schema::RegressionMethod::GaussNewton)->Name("regression_15x3/gauss_newton");
KG_BENCH(BM_Regression, gd, schema::RegressionMethod::GradientDescent)->Name("regression_15x3/gradient_descent");
KG_BENCH(BM_Regression, adam, schema::RegressionMethod::Adam)->Name("regression_15x3/adam");

BENCHMARK_MAIN();
