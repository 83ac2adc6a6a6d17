// Camera: pinhole projection (vs finite differences), lookAt, behind-camera
// points, invalid intrinsics; Gaussian heat maps and their location derivatives;
// the projection of arm points chained onto the point-set Jacobian.

#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"
#include "kinegrad/camera/heatmap.hpp"
#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "support/eigen_matchers.hpp"
#include "support/random.hpp"

namespace {

using kinegrad::HeatMap;
using kinegrad::Intrinsics;
using kinegrad::PinholeCamera;

Intrinsics testIntrinsics() {
  Intrinsics k;
  k.fx = 500;
  k.fy = 480;
  k.cx = 320;
  k.cy = 240;
  k.width = 640;
  k.height = 480;
  return k;
}

PinholeCamera testCamera() {
  return PinholeCamera::lookAt(testIntrinsics(), Eigen::Vector3d(2.0, 1.0, 1.5), Eigen::Vector3d(0, 0, 0.5));
}

}  // namespace

TEST_CASE("project, its Jacobian and unproject against hand-computed values with fx != fy", "[camera]") {
  // fx = 500, fy = 300, cx = 100, cy = 60 on a 200 x 120 image. The camera sits at t = (1, 2, 3),
  // turned 90 degrees about z, so camera (x, y, z) is world t + (-y, x, z). Camera point
  // (0.2, -0.1, 2) = world (1.1, 2.2, 5): u = 500·0.2/2 + 100 = 150, v = 300·(-0.1)/2 + 60 = 45.
  // d(u, v, d)/dp_cam = [fx/z, 0, -fx·x/z²; 0, fy/z, -fy·y/z²; 0, 0, 1] = [250, 0, -25; 0, 150, 7.5; 0, 0, 1],
  // times camera_R_world = [0, 1, 0; -1, 0, 0; 0, 0, 1]: [0, 250, -25; -150, 0, 7.5; 0, 0, 1].
  Intrinsics k;
  k.fx = 500;
  k.fy = 300;
  k.cx = 100;
  k.cy = 60;
  k.width = 200;
  k.height = 120;
  Eigen::Matrix3d R;
  R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const PinholeCamera cam(k, kinegrad::RigidTransform<double>(R, Eigen::Vector3d(1, 2, 3)));
  Eigen::Matrix3d J;
  const auto pr = cam.project(Eigen::Vector3d(1.1, 2.2, 5.0), &J);
  REQUIRE(pr.in_front);
  CHECK_THAT(pr.uvd, kgtest::isApprox(Eigen::Vector3d(150, 45, 2), 1e-12));
  Eigen::Matrix3d J_expected;
  J_expected << 0, 250, -25, -150, 0, 7.5, 0, 0, 1;
  CHECK_THAT(J, kgtest::isApprox(J_expected, 1e-12));
  CHECK_THAT(cam.unproject(150, 45, 2), kgtest::isApprox(Eigen::Vector3d(1.1, 2.2, 5.0), 1e-12));
  // Pixel (0, 119), depth 4: camera ((0 - 100)/500·4, (119 - 60)/300·4, 4) = (-0.8, 0.78667, 4),
  // world (1 - 0.78667, 2 - 0.8, 7).
  CHECK_THAT(cam.unproject(0, 119, 4), kgtest::isApprox(Eigen::Vector3d(1 - 59.0 * 4 / 300, 2 - 0.8, 7), 1e-12));
  // The image is 200 wide and 120 high: u in [-0.5, 199.5), v in [-0.5, 119.5).
  CHECK(cam.inImage(199.4, 119.4));
  CHECK_FALSE(cam.inImage(150, 119.5));
  CHECK_FALSE(cam.inImage(199.5, 50));
  CHECK(cam.inImage(-0.5, -0.5));
  CHECK_FALSE(cam.inImage(-0.51, 10));
  // fromFieldOfView: fx = fy = (W/2)/tan(fov/2), principal point at the centre of the pixel grid.
  const Intrinsics f = Intrinsics::fromFieldOfView(kinegrad::kPi / 2, 100, 60);
  CHECK_THAT(f.fx, Catch::Matchers::WithinAbs(50.0, 1e-12));
  CHECK_THAT(f.fy, Catch::Matchers::WithinAbs(50.0, 1e-12));
  CHECK(f.cx == 49.5);
  CHECK(f.cy == 29.5);
}

TEST_CASE("projection Jacobian matches finite differences", "[camera]") {
  KGTEST_SEEDED_RNG(rng);
  const PinholeCamera cam = testCamera();
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d p = kgtest::uniformVector(rng, 3, -0.5, 0.5) + Eigen::Vector3d(0, 0, 0.5);
    Eigen::Matrix3d J;
    const auto pr = cam.project<double>(p, &J);
    REQUIRE(pr.in_front);
    auto f = [&](const Eigen::VectorXd& x) { return Eigen::Vector3d(cam.project<double>(Eigen::Vector3d(x)).uvd); };
    const Eigen::MatrixXd Jn = kinegrad::centralDifferenceJacobian(f, Eigen::VectorXd(p), 1e-4, 4);
    CHECK_THAT(J, kgtest::isApprox(Jn, 1e-6, 1e-7));
    // unproject inverts project.
    CHECK_THAT(cam.unproject(pr.uvd.x(), pr.uvd.y(), pr.uvd.z()), kgtest::isApprox(p, 1e-12));
  }
  // The dual-number projection carries the same Jacobian.
  using AD3 = kinegrad::Dual<double, 3>;
  const Eigen::Vector3d p(0.1, -0.2, 0.6);
  kinegrad::Vector3<AD3> pad(AD3(p.x(), 0), AD3(p.y(), 1), AD3(p.z(), 2));
  const auto prad = cam.project<AD3>(pad);
  Eigen::Matrix3d J, Jad;
  cam.project<double>(p, &J);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Jad(r, c) = prad.uvd[r].v[c];
  CHECK_THAT(Jad, kgtest::isApprox(J, 1e-12));
  // float compiles.
  const auto prf = cam.project<float>(p.cast<float>());
  CHECK(prf.in_front);
}

TEST_CASE("lookAt points the optical axis at the target with the image up along up", "[camera]") {
  const Eigen::Vector3d eye(2.0, 1.0, 1.5), target(0, 0, 0.5);
  const PinholeCamera cam = PinholeCamera::lookAt(testIntrinsics(), eye, target);
  const Eigen::Matrix3d R = cam.world_T_camera().R;
  CHECK((R.transpose() * R).isIdentity(1e-14));
  CHECK(R.determinant() == Approx(1.0));
  CHECK_THAT(Eigen::Vector3d(R.col(2)), kgtest::isApprox((target - eye).normalized(), 1e-14));
  const auto pr = cam.projectOrThrow<double>(target);
  CHECK(pr.x() == Approx(320));
  CHECK(pr.y() == Approx(240));
  CHECK(pr.z() == Approx((target - eye).norm()));
  // A point above the target appears higher in the image (smaller v); image x is horizontal.
  const auto above = cam.projectOrThrow<double>(Eigen::Vector3d(target + Eigen::Vector3d(0, 0, 0.1)));
  CHECK(above.y() < 240);
  CHECK(std::abs(R.col(0).z()) < 1e-14);
  CHECK_THROWS_AS(PinholeCamera::lookAt(testIntrinsics(), eye, eye), kinegrad::ValueError);
  CHECK_THROWS_AS(PinholeCamera::lookAt(testIntrinsics(), Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, 0)),
                  kinegrad::ValueError);  // up parallel to the view
}

TEST_CASE("points behind the camera are flagged and invalid cameras rejected", "[camera]") {
  const PinholeCamera cam = testCamera();
  const Eigen::Vector3d behind = cam.world_T_camera() * Eigen::Vector3d(0.1, 0.1, -1.0);
  Eigen::Matrix3d J;
  const auto pr = cam.project<double>(behind, &J);
  CHECK_FALSE(pr.in_front);
  CHECK(std::isnan(pr.uvd.x()));
  CHECK(pr.uvd.z() == Approx(-1.0));
  CHECK(J.hasNaN());
  CHECK_THROWS_AS(cam.projectOrThrow<double>(behind), kinegrad::ValueError);
  CHECK_FALSE(cam.project<double>(Eigen::Vector3d(cam.world_T_camera().t)).in_front);  // the camera centre
  CHECK(cam.inImage(0, 0));
  CHECK_FALSE(cam.inImage(640, 10));
  Intrinsics k = testIntrinsics();
  for (auto mutate : std::vector<void (*)(Intrinsics&)>{[](Intrinsics& i) { i.fx = 0; },
                                                        [](Intrinsics& i) { i.fy = -1; },
                                                        [](Intrinsics& i) { i.cx = NAN; },
                                                        [](Intrinsics& i) { i.width = 0; },
                                                        [](Intrinsics& i) { i.fx = INFINITY; }}) {
    Intrinsics bad = k;
    mutate(bad);
    CHECK_THROWS_AS(bad.validate(), kinegrad::ValueError);
    CHECK_THROWS_AS(PinholeCamera(bad, kinegrad::RigidTransform<double>()), kinegrad::ValueError);
  }
  Eigen::Matrix3d not_rotation = Eigen::Matrix3d::Identity();
  not_rotation(0, 0) = -1;  // a reflection
  CHECK_THROWS_AS(PinholeCamera(k, kinegrad::RigidTransform<double>(not_rotation, Eigen::Vector3d::Zero())),
                  kinegrad::ValueError);
  CHECK_THROWS_AS(Intrinsics::fromFieldOfView(0.0, 64, 48), kinegrad::ValueError);
}

TEST_CASE("Gaussian heat map values and location derivatives", "[camera][heatmap]") {
  const double sigma = 1.5;
  const Eigen::Vector2d uv(4.3, 2.7);
  HeatMap<double> H, Hu, Hv;
  kinegrad::renderGaussianHeatmap(uv, sigma, 9, 6, H, &Hu, &Hv);
  REQUIRE(H.rows() == 6);
  REQUIRE(H.cols() == 9);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) {
      const double d2 = (c - uv.x()) * (c - uv.x()) + (r - uv.y()) * (r - uv.y());
      CHECK(H(r, c) == Approx(std::exp(-d2 / (2 * sigma * sigma))).epsilon(1e-14));
    }
  HeatMap<double> Hc;
  kinegrad::renderGaussianHeatmap(Eigen::Vector2d(3, 2), sigma, 9, 6, Hc);
  CHECK(Hc(2, 3) == 1.0);
  CHECK(Hc(2, 2) == Approx(Hc(2, 4)));
  // Derivatives vs central differences over the location.
  auto flat = [&](const Eigen::VectorXd& x) {
    HeatMap<double> out;
    kinegrad::renderGaussianHeatmap(Eigen::Vector2d(x), sigma, 9, 6, out);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(out.data(), out.size()));
  };
  const Eigen::MatrixXd Jn = kinegrad::centralDifferenceJacobian(flat, Eigen::VectorXd(uv), 1e-4, 4);
  CHECK_THAT(Eigen::Map<const Eigen::VectorXd>(Hu.data(), Hu.size()), kgtest::isApprox(Jn.col(0), 1e-9));
  CHECK_THAT(Eigen::Map<const Eigen::VectorXd>(Hv.data(), Hv.size()), kgtest::isApprox(Jn.col(1), 1e-9));
  // Dual scalars give the same derivative images.
  using AD2 = kinegrad::Dual<double, 2>;
  HeatMap<AD2> Had;
  kinegrad::renderGaussianHeatmap(kinegrad::Vector2<AD2>(AD2(uv.x(), 0), AD2(uv.y(), 1)), sigma, 9, 6, Had);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) {
      CHECK(Had(r, c).v[0] == Approx(Hu(r, c)).margin(1e-14));
      CHECK(Had(r, c).v[1] == Approx(Hv(r, c)).margin(1e-14));
    }
  // float compiles and agrees.
  HeatMap<float> Hf;
  kinegrad::renderGaussianHeatmap(Eigen::Vector2f(4.3f, 2.7f), sigma, 9, 6, Hf);
  CHECK((Hf.cast<double>() - H).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("multi-keypoint heat maps and bad heat-map arguments", "[camera][heatmap]") {
  kinegrad::Matrix2X<double> uvs(2, 3);
  uvs << 1, 5.5, -3, 2, 0.25, 4;
  std::vector<HeatMap<double>> maps, du, dv;
  kinegrad::renderGaussianHeatmaps(uvs, 2.0, 8, 5, maps, &du, &dv);
  REQUIRE(maps.size() == 3);
  for (int k = 0; k < 3; ++k) {
    HeatMap<double> H, Hu, Hv;
    kinegrad::renderGaussianHeatmap(Eigen::Vector2d(uvs.col(k)), 2.0, 8, 5, H, &Hu, &Hv);
    CHECK((maps[k] - H).cwiseAbs().maxCoeff() == 0.0);
    CHECK((du[k] - Hu).cwiseAbs().maxCoeff() == 0.0);
    CHECK((dv[k] - Hv).cwiseAbs().maxCoeff() == 0.0);
  }
  HeatMap<double> H;
  CHECK_THROWS_AS(kinegrad::renderGaussianHeatmap(Eigen::Vector2d(1, 1), 0.0, 8, 5, H), kinegrad::ValueError);
  CHECK_THROWS_AS(kinegrad::renderGaussianHeatmap(Eigen::Vector2d(1, 1), NAN, 8, 5, H), kinegrad::ValueError);
  CHECK_THROWS_AS(kinegrad::renderGaussianHeatmap(Eigen::Vector2d(NAN, 1), 1.0, 8, 5, H), kinegrad::ValueError);
  CHECK_THROWS_AS(kinegrad::renderGaussianHeatmap(Eigen::Vector2d(1, 1), 1.0, 0, 5, H), kinegrad::SizeError);
}

TEST_CASE("projecting arm points chains onto the point-set Jacobian", "[camera]") {
  KGTEST_SEEDED_RNG(rng);
  kinegrad::ModelBuilder<double> b("arm3");
  b.addLink("base").addLink("l1").addLink("l2").addLink("l3");
  using kinegrad::JointType;
  using kinegrad::RigidTransform;
  b.addJoint("j1", JointType::Revolute, "base", "l1", RigidTransform<double>(), Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("j2", JointType::Revolute, "l1", "l2",
             RigidTransform<double>::fromXyzRpy(Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(kinegrad::kPi / 2, 0, 0)),
             Eigen::Vector3d::UnitZ(), -3, 3);
  b.addJoint("j3", JointType::Prismatic, "l2", "l3", RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.3, 0, 0)),
             Eigen::Vector3d(1, 1, 0), -0.2, 0.2);
  const kinegrad::Model<double> m = b.build();
  const PinholeCamera cam = testCamera();
  const std::vector<int> links{3, 3, 2};
  const Eigen::Matrix3d pts = kgtest::uniformMatrix(rng, 3, 3, -0.05, 0.05);
  auto uvd = [&](const Eigen::VectorXd& q) {
    kinegrad::Data<double> d(m);
    kinegrad::forwardKinematics(m, d, q);
    kinegrad::Matrix3X<double> world;
    kinegrad::pointSetPositions(m, d, links, pts, world);
    Eigen::VectorXd out(9);
    for (int k = 0; k < 3; ++k) out.segment<3>(3 * k) = cam.projectOrThrow<double>(Eigen::Vector3d(world.col(k)));
    return out;
  };
  const Eigen::VectorXd q = kgtest::uniformVector(rng, 3, -0.5, 0.5);
  kinegrad::Data<double> d(m);
  kinegrad::forwardKinematics(m, d, q);
  kinegrad::Matrix3X<double> world;
  Eigen::MatrixXd J_p_q;
  kinegrad::pointSetPositions(m, d, links, pts, world, &J_p_q);
  Eigen::MatrixXd J_uvd_q(9, 3);
  for (int k = 0; k < 3; ++k) {
    Eigen::Matrix3d J_uvd_p;
    cam.project<double>(Eigen::Vector3d(world.col(k)), &J_uvd_p);
    J_uvd_q.middleRows<3>(3 * k) = J_uvd_p * J_p_q.middleRows<3>(3 * k);
  }
  const Eigen::MatrixXd Jn = kinegrad::centralDifferenceJacobian(uvd, q, 1e-4, 4);
  CHECK_THAT(J_uvd_q, kgtest::isApprox(Jn, 1e-5, 1e-7));
}

TEST_CASE("non-finite points are not in front and their error says so, and a tiny sigma is refused", "[camera]") {
  const PinholeCamera cam = PinholeCamera::lookAt(testIntrinsics(), {2, 0.5, 1}, {0, 0, 0.5});
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  // A point at infinity gave in_front = true and NaN pixels (0 * inf in the rotation).
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.1, 0.2, inf), Eigen::Vector3d(inf, inf, 0),
                                   Eigen::Vector3d(nan, 0.2, 1), Eigen::Vector3d(-inf, 0, 0.5)}) {
    INFO(p.transpose());
    CHECK_FALSE(cam.project(p).in_front);
    CHECK_THROWS_WITH(cam.projectOrThrow(p), Catch::Contains("is not finite"));
  }
  CHECK(cam.project(Eigen::Vector3d(0, 0, 0.5)).in_front);
  CHECK_THROWS_WITH(PinholeCamera::lookAt(testIntrinsics(), {nan, 0, 1}, {0, 0, 0.5}), Catch::Contains("finite"));
  // 2 sigma^2 underflowing to 0 made the centre pixel exp(-0/0) = NaN.
  HeatMap<double> h;
  CHECK_THROWS_WITH(kinegrad::renderGaussianHeatmap(Eigen::Vector2d(3, 3), 1e-200, 8, 8, h),
                    Catch::Contains("kernel width"));
  kinegrad::renderGaussianHeatmap(Eigen::Vector2d(3, 3), 1e-10, 8, 8, h);
  CHECK(h(3, 3) == 1.0);
}
