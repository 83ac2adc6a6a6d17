// Tests of the perception module's differentiable pieces, in double: the kinematic-consistency
// loss L_kin (plain and hinged) and the fused encoder's parameter gradients against finite
// differences, and o_kin = 0 against no kinematic map. The detector itself (depth lookup,
// detection, files, training, scores, CLI) is test_perception.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "kinegrad/perception/detector_network.hpp"
#include "kinegrad/random.hpp"
#include "support/gradient_check.hpp"
#include "support/nn_check.hpp"

using namespace kinegrad;
using namespace kinegrad::perception;

namespace {

constexpr std::uint64_t kSeed = 20201106;

nn::Tensor<double> randomTensor(nn::Shape s, Rng& rng, double lo, double hi) {
  return kgtest::nn_check::randomTensor<double>(s, rng, lo, hi);
}

// The gradient `grad` of a loss of keypoints [n, 1, K, 3] at `kp`, against central differences.
template <class Loss>
void requireKeypointGradient(const nn::Tensor<double>& kp, const nn::Tensor<double>& grad, Loss loss, double step,
                             double abs_tol, double rel_tol) {
  auto f = [&](const Eigen::VectorXd& x) {
    nn::Tensor<double> k = kp;
    for (std::ptrdiff_t j = 0; j < k.size(); ++j) k[j] = x[j];
    return loss(k);
  };
  Eigen::VectorXd x(kp.size());
  Eigen::MatrixXd J(1, kp.size());
  for (std::ptrdiff_t j = 0; j < kp.size(); ++j) {
    x[j] = kp[j];
    J(0, j) = grad[j];
  }
  kgtest::GradientCheckOptions opt;
  opt.step = step;
  opt.order = 2;
  opt.abs_tol = abs_tol;
  opt.rel_tol = rel_tol;
  KGTEST_REQUIRE_GRADIENT(kgtest::checkJacobian(f, x, J, opt));
}

}  // namespace

// ---------------------------------------------------------------------------
// Differentiable pieces

TEST_CASE("perception: L_kin gradient matches finite differences (position and depth terms)", "[perception][grad]") {
  Rng rng(kSeed);
  const int n = 2, K = 3, S = 12;
  // A smooth depth image (the bilinear sample is piecewise linear; keep the points off pixel edges).
  nn::Tensor<double> depth(n, S, S, 1);
  for (int i = 0; i < n; ++i)
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c) depth(i, r, c, 0) = 1.5 + 0.05 * c + 0.03 * r * (i + 1) + 0.01 * c * r;
  std::vector<KinematicTarget> targets(2);
  targets[0] = KinematicTarget{0.1, -0.2, 1.9, true};
  targets[1] = KinematicTarget{-0.3, 0.4, 2.2, true};
  nn::Tensor<double> kp = randomTensor({n, 1, K, 3}, rng, -0.8, 0.8);
  // Nudge coordinates to the middle of a pixel cell so ±h stays in one bilinear cell.
  for (std::ptrdiff_t j = 0; j < kp.size(); ++j) {
    const double u = (kp[j] + 1) * 0.5 * (S - 1);
    kp[j] = 2.0 * (std::floor(u) + 0.37) / (S - 1) - 1.0;
  }
  for (bool second_absent : {false, true}) {
    targets[1].present = !second_absent;
    nn::Tensor<double> grad(kp.shape());
    grad.setZero();
    kinematicConsistencyLoss(kp, targets, depth, 0.7, 0.4, &grad);
    requireKeypointGradient(
        kp, grad, [&](const nn::Tensor<double>& k) { return kinematicConsistencyLoss(k, targets, depth, 0.7, 0.4); },
        1e-5, 1e-7, 1e-5);
    if (second_absent) {
      for (int k = 0; k < K; ++k) CHECK(grad(1, 0, k, 0) == 0.0);  // frames without joint angles: no L_kin
    }
  }
  CHECK_THROWS_AS(kinematicConsistencyLoss(kp, std::vector<KinematicTarget>(1), depth, 1.0, 1.0), SizeError);
}

TEST_CASE("perception: the hinged L_kin is zero inside its radius, (r - radius)^2 outside, and its gradient matches "
          "finite differences",
          "[perception][grad]") {
  const int S = 8;
  nn::Tensor<double> depth(1, S, S, 1);
  depth.setConstant(2.0);  // flat: the depth residual is constant, 2.0 - 2.3 = -0.3 (scaled by 1 / 0.5)
  std::vector<KinematicTarget> targets{KinematicTarget{0.1, -0.2, 2.3, true}};
  nn::Tensor<double> kp(1, 1, 2, 3);
  kp.setZero();
  // Keypoint 0 at (0.1 + 0.3, -0.2 + 0.4): r = sqrt(0.09 + 0.16 + 0.36) = sqrt(0.61).
  kp(0, 0, 0, 0) = 0.4;
  kp(0, 0, 0, 1) = 0.2;
  // Keypoint 1 at (0.1, -0.2): r = 0.6 (the depth residual alone).
  kp(0, 0, 1, 0) = 0.1;
  kp(0, 0, 1, 1) = -0.2;
  const double weight = 0.7, depth_scale = 0.5, radius = 0.65;
  nn::Tensor<double>* none = nullptr;  // no gradient wanted
  const double r0 = std::sqrt(0.61);
  // Hand values: keypoint 1 (r = 0.6) is inside the radius and costs nothing.
  CHECK(kinematicConsistencyLoss(kp, targets, depth, weight, depth_scale, none, radius) ==
        Approx(weight * (r0 - radius) * (r0 - radius)).epsilon(1e-12));
  CHECK(kinematicConsistencyLoss(kp, targets, depth, weight, depth_scale, none, 0.0) ==
        Approx(weight * (0.61 + 0.36)).epsilon(1e-12));
  CHECK(kinematicConsistencyLoss(kp, targets, depth, weight, depth_scale, none, 2.0) == 0.0);
  nn::Tensor<double> grad(kp.shape());
  grad.setZero();
  kinematicConsistencyLoss(kp, targets, depth, weight, depth_scale, &grad, radius);
  CHECK(grad(0, 0, 1, 0) == 0.0);
  CHECK(grad(0, 0, 1, 1) == 0.0);
  // d/dx of w (r - ρ)² = 2 w (r - ρ) rx / r (the flat depth adds nothing).
  CHECK(grad(0, 0, 0, 0) == Approx(2 * weight * (r0 - radius) * 0.3 / r0).epsilon(1e-12));
  CHECK(grad(0, 0, 0, 1) == Approx(2 * weight * (r0 - radius) * 0.4 / r0).epsilon(1e-12));
  requireKeypointGradient(
      kp, grad,
      [&](const nn::Tensor<double>& k) {
        return kinematicConsistencyLoss(k, targets, depth, weight, depth_scale, none, radius);
      },
      1e-6, 1e-8, 1e-6);
  CHECK_THROWS_AS(kinematicConsistencyLoss(kp, targets, depth, weight, depth_scale, none, -1.0), ValueError);
}

TEST_CASE("perception: the rigidity loss is zero for one end-effector point seen in two frames, Cauchy when a "
          "keypoint slides, and its gradient matches finite differences",
          "[perception][grad]") {
  // Two frames (target, reference) of a 16-pixel camera; the end-effector moved between them.
  const int S = 16;
  const double fx = 20, fy = 22, cx = 7.5, cy = 7.2;
  const Eigen::Vector3d p_ee(0.03, -0.02, 0.15);  // a point of the held object, in the ee frame
  std::vector<KinematicTarget> targets(2);
  nn::Tensor<double> depth(2, S, S, 1), kp(2, 1, 2, 3);
  kp.setZero();
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(0.3 + 0.4 * f, Eigen::Vector3d(0.2, 1.0, -0.3).normalized())).toRotationMatrix();
    const Eigen::Vector3d t(0.05 * f - 0.02, 0.03 - 0.04 * f, 1.8 + 0.2 * f);  // camera_T_ee
    const Eigen::Vector3d pc = R * p_ee + t;
    targets[size_t(f)].present = true;
    targets[size_t(f)].depth = t.z();  // the end-effector's depth
    targets[size_t(f)].ee_R_camera = R.transpose();
    targets[size_t(f)].ee_t_camera = -R.transpose() * t;
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c) depth(f, r, c, 0) = pc.z();  // flat: the loss holds depth constant
    const double u = fx * pc.x() / pc.z() + cx, v = fy * pc.y() / pc.z() + cy;
    for (int k = 0; k < 2; ++k) {
      kp(f, 0, k, 0) = 2.0 * u / (S - 1) - 1.0;
      kp(f, 0, k, 1) = 1.0 - 2.0 * v / (S - 1);
    }
  }
  nn::Tensor<double>* none = nullptr;
  CHECK(std::abs(rigidityLoss(kp, targets, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, none)) < 1e-20);
  // Keypoint 1 of the reference slides by (0.1, -0.05) grid units: a positive loss, by hand.
  kp(1, 0, 1, 0) += 0.1;
  kp(1, 0, 1, 1) -= 0.05;
  const double D1 = depth(1, 0, 0, 0), su = 0.5 * (S - 1);
  const Eigen::Vector3d moved = targets[1].ee_R_camera * Eigen::Vector3d(0.1 * su / fx * D1, 0.05 * su / fy * D1, 0);
  const double e = moved.squaredNorm() / (0.5 * 0.5), c2 = 0.04 * 0.04;
  const double expected = 0.8 / 1 * c2 * std::log1p(e / c2);
  CHECK(rigidityLoss(kp, targets, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, none) == Approx(expected).epsilon(1e-9));
  nn::Tensor<double> grad(kp.shape());
  grad.setZero();
  rigidityLoss(kp, targets, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, &grad);
  CHECK(grad(0, 0, 0, 0) == Approx(0.0).margin(1e-12));  // keypoint 0 agrees in both frames
  CHECK(grad(1, 0, 1, 0) != 0.0);
  requireKeypointGradient(
      kp, grad,
      [&](const nn::Tensor<double>& k) { return rigidityLoss(k, targets, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, none); },
      1e-6, 1e-9, 1e-6);
  // Cauchy: a keypoint far off the end-effector's body (here 0.6 grid units away) pulls less
  // than one that slid a little.
  nn::Tensor<double> kp_far = kp, g_far(kp.shape());
  kp_far(1, 0, 1, 0) += 0.5;
  g_far.setZero();
  rigidityLoss(kp_far, targets, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, &g_far);
  CHECK(std::abs(g_far(1, 0, 1, 0)) < std::abs(grad(1, 0, 1, 0)));
  // A frame without joint angles leaves its pair out.
  std::vector<KinematicTarget> absent = targets;
  absent[0].present = false;
  CHECK(rigidityLoss(kp, absent, depth, fx, fy, cx, cy, 0.8, 0.5, 0.04, none) == 0.0);
  CHECK_THROWS_AS(rigidityLoss(kp, std::vector<KinematicTarget>(1), depth, fx, fy, cx, cy, 1.0, 1.0, 0.3, none),
                  SizeError);
  CHECK_THROWS_AS(rigidityLoss(kp, targets, depth, fx, fy, cx, cy, 1.0, 0.0, 0.3, none), ValueError);
}

TEST_CASE("perception: the rigidity loss across the batch sees a keypoint that is rigid within each pair but a "
          "different point of the end-effector in another pair, and its gradient matches finite differences",
          "[perception][grad]") {
  // Four frames of a 16-pixel camera (rows 0, 1 targets, 2, 3 their references), one keypoint
  // each, every frame with its own end-effector pose; the depth image is flat at the seen point.
  const int S = 16, n = 4;
  const double fx = 20, fy = 22, cx = 7.5, cy = 7.2, lambda = 0.8, s = 0.5, c = 0.04;
  const Eigen::Vector3d p_ee(0.03, -0.02, 0.15), p_other(0.05, -0.02, 0.16);  // points of the object, ee frame
  std::vector<KinematicTarget> targets(static_cast<size_t>(n));
  nn::Tensor<double> depth(n, S, S, 1), kp(n, 1, 1, 3);
  kp.setZero();
  const auto look = [&](int f, const Eigen::Vector3d& p) {  // frame f's keypoint sees the ee-frame point p
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(0.3 + 0.35 * f, Eigen::Vector3d(0.2, 1.0, -0.3 + 0.2 * f).normalized())).toRotationMatrix();
    const Eigen::Vector3d t(0.04 * f - 0.05, 0.03 - 0.02 * f, 1.7 + 0.15 * f);  // camera_T_ee
    const Eigen::Vector3d pc = R * p + t;
    targets[size_t(f)].present = true;
    targets[size_t(f)].ee_R_camera = R.transpose();
    targets[size_t(f)].ee_t_camera = -R.transpose() * t;
    for (int r = 0; r < S; ++r)
      for (int cc = 0; cc < S; ++cc) depth(f, r, cc, 0) = pc.z();
    kp(f, 0, 0, 0) = 2.0 * (fx * pc.x() / pc.z() + cx) / (S - 1) - 1.0;
    kp(f, 0, 0, 1) = 1.0 - 2.0 * (fy * pc.y() / pc.z() + cy) / (S - 1);
  };
  nn::Tensor<double>* none = nullptr;
  for (int f = 0; f < n; ++f) look(f, p_ee);
  CHECK(std::abs(rigidityLossAcrossBatch(kp, targets, depth, fx, fy, cx, cy, lambda, s, c, none)) < 1e-20);
  // Pair 1 (rows 1 and 3) sees another point of the object: rigid within each pair, so the
  // within-sequence loss is zero, but four of the six frame pairs disagree by p_other - p_ee.
  look(1, p_other);
  look(3, p_other);
  CHECK(std::abs(rigidityLoss(kp, targets, depth, fx, fy, cx, cy, lambda, s, c, none)) < 1e-20);
  const double c2 = c * c, e = (p_other - p_ee).squaredNorm() / (s * s);
  const double expected = 2.0 * lambda / (n * (n - 1)) * 4 * c2 * std::log1p(e / c2);
  CHECK(rigidityLossAcrossBatch(kp, targets, depth, fx, fy, cx, cy, lambda, s, c, none) ==
        Approx(expected).epsilon(1e-9));
  kp(2, 0, 0, 0) += 0.07;  // and a slide, so that no gradient vanishes by symmetry
  kp(0, 0, 0, 1) -= 0.04;
  nn::Tensor<double> grad(kp.shape());
  grad.setZero();
  rigidityLossAcrossBatch(kp, targets, depth, fx, fy, cx, cy, lambda, s, c, &grad);
  for (int f = 0; f < n; ++f) CHECK(std::abs(grad(f, 0, 0, 0)) + std::abs(grad(f, 0, 0, 1)) > 1e-6);
  requireKeypointGradient(
      kp, grad,
      [&](const nn::Tensor<double>& k) {
        return rigidityLossAcrossBatch(k, targets, depth, fx, fy, cx, cy, lambda, s, c, none);
      },
      1e-6, 1e-9, 1e-6);
  // Frames without joint angles drop out: with only rows 0 and 2 (both see p_ee, row 2 slid),
  // it is the within-sequence loss of pair 0, rescaled from one pair of two to one of six.
  std::vector<KinematicTarget> two = targets;
  two[1].present = two[3].present = false;
  nn::Tensor<double> kp2 = kp;
  const double seq = rigidityLoss(kp2, two, depth, fx, fy, cx, cy, lambda, s, c, none);  // λ/2 · pair 0
  CHECK(seq > 0);
  CHECK(rigidityLossAcrossBatch(kp2, two, depth, fx, fy, cx, cy, lambda, s, c, none) ==
        Approx(seq * 2.0 / 6.0).epsilon(1e-12));
  std::vector<KinematicTarget> one = targets;
  one[0].present = one[1].present = one[3].present = false;
  CHECK(rigidityLossAcrossBatch(kp, one, depth, fx, fy, cx, cy, lambda, s, c, none) == 0.0);
  CHECK_THROWS_AS(rigidityLossAcrossBatch(kp, std::vector<KinematicTarget>(1), depth, fx, fy, cx, cy, 1.0, 1.0, 0.3,
                                          none),
                  SizeError);
  CHECK_THROWS_AS(rigidityLossAcrossBatch(kp, targets, depth, fx, fy, cx, cy, 1.0, 1.0, 0.0, none), ValueError);
}

TEST_CASE("perception: the metric separation loss is (1 - r / d0)^2 for keypoints closer than d0 in metres, zero "
          "beyond, and its gradient matches finite differences",
          "[perception][grad]") {
  const int S = 16;
  const double fx = 20, fy = 22, cx = 7.5, cy = 7.2, su = 0.5 * (S - 1);
  nn::Tensor<double> depth(2, S, S, 1), kp(2, 1, 3, 3);
  depth.setConstant(1.6);  // flat: the loss holds the depth constant in its gradient
  for (int r = 0; r < S; ++r)
    for (int c = 0; c < S; ++c) depth(1, r, c, 0) = 2.1;
  kp.setZero();
  // Frame 0: keypoints 0 and 1 0.05 grid units apart in x (Δu = 0.05 su px, ΔX = Δu D / fx = 0.0298 m);
  // keypoint 2 far from both.
  kp(0, 0, 0, 0) = 0.10;
  kp(0, 0, 0, 1) = 0.20;
  kp(0, 0, 1, 0) = 0.15;
  kp(0, 0, 1, 1) = 0.20;
  kp(0, 0, 2, 0) = -0.6;
  kp(0, 0, 2, 1) = -0.5;
  // Frame 1: keypoints 0 and 2 close in y, keypoint 1 far.
  kp(1, 0, 0, 0) = -0.2;
  kp(1, 0, 0, 1) = 0.31;
  kp(1, 0, 1, 0) = 0.7;
  kp(1, 0, 1, 1) = -0.6;
  kp(1, 0, 2, 0) = -0.2;
  kp(1, 0, 2, 1) = 0.34;
  const double d0 = 0.04, weight = 0.9;
  const double r0 = 0.05 * su * 1.6 / fx, r1 = 0.03 * su * 2.1 / fy;
  REQUIRE(r0 < d0);
  REQUIRE(r1 < d0);
  const double expected = weight / 2 * ((1 - r0 / d0) * (1 - r0 / d0) + (1 - r1 / d0) * (1 - r1 / d0));
  nn::Tensor<double>* none = nullptr;
  CHECK(metricSeparationLoss(kp, depth, fx, fy, cx, cy, weight, d0, none) == Approx(expected).epsilon(1e-9));
  CHECK(metricSeparationLoss(kp, depth, fx, fy, cx, cy, weight, 0.01, none) == 0.0);  // all further than 1 cm
  nn::Tensor<double> grad(kp.shape());
  grad.setZero();
  metricSeparationLoss(kp, depth, fx, fy, cx, cy, weight, d0, &grad);
  CHECK(grad(0, 0, 0, 0) > 0);  // keypoint 0 is pushed to smaller x (away from keypoint 1)...
  CHECK(grad(0, 0, 1, 0) < 0);  // ... and keypoint 1 to larger x
  CHECK(grad(0, 0, 2, 0) == 0.0);
  CHECK(grad(1, 0, 1, 1) == 0.0);
  requireKeypointGradient(
      kp, grad,
      [&](const nn::Tensor<double>& k) { return metricSeparationLoss(k, depth, fx, fy, cx, cy, weight, d0, none); },
      1e-6, 1e-9, 1e-6);
  // Coincident keypoints: the loss is the weight, the gradient finite (no direction to push).
  nn::Tensor<double> same = kp, g_same(kp.shape());
  same(0, 0, 1, 0) = same(0, 0, 0, 0);
  same(0, 0, 1, 1) = same(0, 0, 0, 1);
  g_same.setZero();
  CHECK(metricSeparationLoss(same, depth, fx, fy, cx, cy, weight, d0, &g_same) ==
        Approx(weight / 2 * (1 + (1 - r1 / d0) * (1 - r1 / d0))).epsilon(1e-9));
  CHECK(g_same.array().isFinite().all());
  CHECK_THROWS_AS(metricSeparationLoss(kp, depth, fx, fy, cx, cy, weight, 0.0, none), ValueError);
  CHECK_THROWS_AS(metricSeparationLoss(kp, nn::Tensor<double>(1, S, S, 1), fx, fy, cx, cy, weight, d0, none),
                  SizeError);
}

TEST_CASE("perception: fused encoder parameter gradients match finite differences (both fusions)",
          "[perception][grad]") {
  for (bool feature_add : {true, false}) {
    INFO("fusion " << (feature_add ? "feature-add" : "input-concat"));
    EncoderShape s;
    s.image_size = 8;
    s.channels = 2;
    s.num_keypoints = 2;
    s.initial_filters = 2;
    s.feature_map_size = 4;
    s.layers_per_scale = 0;
    s.kinematic_branch = true;
    s.feature_add = feature_add;
    FusedKeypointEncoder<double> enc(s);
    Rng rng(kSeed + 3);
    enc.initialize(rng);
    nn::ParameterList<double> params;
    enc.parameters(params);
    const nn::Tensor<double> x = randomTensor({2, 8, 8, 2}, rng, -0.5, 0.5);
    const int m = enc.kinematicMapSize();
    REQUIRE(m == (feature_add ? 4 : 8));
    const nn::Tensor<double> kin = randomTensor({2, m, m, 1}, rng, 0, 1);
    const nn::Tensor<double> w = randomTensor({2, 1, 2, 3}, rng, -1, 1);
    nn::ConvWorkspace<double> ws;
    // L = Σ w · keypoints + 0.3 Σ heat maps (exercises the extra heat-map gradient too).
    auto loss = [&]() {
      const nn::Tensor<double>& kp = enc.forward(x, &kin, ws);
      return (kp.array() * w.array()).sum() + 0.3 * enc.heatmaps().array().sum();
    };
    nn::zeroGradients(params);
    loss();
    nn::Tensor<double> dheat(enc.heatmaps().shape());
    dheat.setConstant(0.3);
    enc.backward(w, &dheat, ws);
    // The projection (feature-add) or the first kernel (input-concat: its o_kin input row), and the fusion conv.
    for (auto* p : params) {
      const bool wanted = p->name == "keypoint_encoder/kinematic_projection/kernel" ||
                          p->name == "keypoint_encoder/fusion/kernel" || p->name == "keypoint_encoder/conv0/kernel";
      if (!wanted) continue;
      INFO("parameter " << p->name);
      const Eigen::VectorXd g = p->grad;
      const Eigen::VectorXd v0 = p->value;
      auto f = [&](const Eigen::VectorXd& v) {
        p->value = v;
        const double l = loss();
        p->value = v0;
        return l;
      };
      // Small central steps: the leaky ReLU kinks must not fall inside ±h.
      kgtest::GradientCheckOptions opt;
      opt.step = 1e-7;
      opt.order = 2;
      opt.abs_tol = 1e-6;
      opt.rel_tol = 1e-4;
      KGTEST_REQUIRE_GRADIENT(kgtest::checkJacobian(f, v0, g.transpose(), opt));
    }
  }
}

TEST_CASE("perception: o_kin = 0 and no kinematic map give the same keypoints", "[perception]") {
  EncoderShape s;
  s.image_size = 8;
  s.channels = 4;
  s.initial_filters = 2;
  s.feature_map_size = 4;
  s.layers_per_scale = 0;
  s.kinematic_branch = true;
  FusedKeypointEncoder<double> enc(s);
  Rng rng(kSeed + 5);
  enc.initialize(rng);
  const nn::Tensor<double> x = randomTensor({1, 8, 8, 4}, rng, -0.5, 0.5);
  nn::Tensor<double> zero(1, 4, 4, 1);
  zero.setZero();
  nn::ConvWorkspace<double> ws;
  const nn::Tensor<double> a = enc.forward(x, nullptr, ws);
  const nn::Tensor<double> b = enc.forward(x, &zero, ws);
  for (std::ptrdiff_t i = 0; i < a.size(); ++i) CHECK(a[i] == b[i]);
  nn::Tensor<double> wrong(1, 8, 8, 1);
  CHECK_THROWS_AS(enc.forward(x, &wrong, ws), SizeError);
}

