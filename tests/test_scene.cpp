// Tests of the synthetic RGB-D scene: exact depth for the analytic primitives,
// labels, ground truth, determinism, noise, grasps and the data-collection protocol.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <set>

#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/scene/raycast.hpp"
#include "kinegrad/scene/renderer.hpp"
#if defined(KINEGRAD_TEST_HAVE_URDF)
#include "kinegrad/scene/default_scene.hpp"
#endif

using namespace kinegrad;
using Catch::Matchers::WithinAbs;

namespace {

Visual makeVisual(Visual::Shape shape, const Eigen::Vector3d& size, const Eigen::Vector3d& xyz,
                  const Eigen::Vector3d& rpy = Eigen::Vector3d::Zero(),
                  const Eigen::Vector4d& rgba = Eigen::Vector4d(0.7, 0.7, 0.7, 1)) {
  Visual v;
  v.shape = shape;
  v.size = size;
  v.link_T_visual = RigidTransform<double>::fromXyzRpy(xyz, rpy);
  v.rgba = rgba;
  return v;
}

/// A kinematic model with its visuals.
struct Robot {
  Model<double> model;
  GeometryModel geometry;
};

scene::Scene makeScene(Robot robot, const std::string& ee, const PinholeCamera& cam,
                       scene::GraspedObject object = scene::makeTObject()) {
  return scene::Scene(std::move(robot.model), std::move(robot.geometry), ee, cam, std::move(object));
}

/// A single fixed link holding the given visuals (no joints: nq = 0).
Robot staticRobot(const std::vector<Visual>& visuals) {
  ModelBuilder<double> b("static");
  b.addLink("base");
  Robot r{b.build(), {}};
  for (const Visual& v : visuals) r.geometry.addVisual(0, v);
  return r;
}

/// A 4-DoF arm (yaw, pitch, pitch, wrist roll) with cylinder links and a sphere at the flange "ee".
Robot testArm() {
  ModelBuilder<double> b("test_arm");
  b.addLink("base").addLink("l1").addLink("l2").addLink("l3").addLink("ee");
  const Eigen::Vector3d z(0, 0, 1), y(0, 1, 0);
  b.addJoint("j1", JointType::Revolute, "base", "l1", RigidTransform<double>::fromTranslation({0, 0, 0.1}), z, -2.5, 2.5);
  b.addJoint("j2", JointType::Revolute, "l1", "l2", RigidTransform<double>::fromTranslation({0, 0, 0.3}), y, -1.5, 1.5);
  b.addJoint("j3", JointType::Revolute, "l2", "l3", RigidTransform<double>::fromTranslation({0, 0, 0.4}), y, -2.0, 2.0);
  b.addJoint("j4", JointType::Revolute, "l3", "ee", RigidTransform<double>::fromTranslation({0, 0, 0.3}), z, -2.8, 2.8);
  Robot r{b.build(), {}};
  r.geometry.addVisual(r.model, "base", makeVisual(Visual::Shape::Cylinder, {0.1, 0.1, 0}, {0, 0, 0.05}));
  r.geometry.addVisual(r.model, "l1",
                       makeVisual(Visual::Shape::Cylinder, {0.05, 0.3, 0}, {0, 0, 0.15}, {0, 0, 0}, {0.9, 0.4, 0.1, 1}));
  r.geometry.addVisual(r.model, "l2",
                       makeVisual(Visual::Shape::Box, {0.06, 0.06, 0.4}, {0, 0, 0.2}, {0, 0, 0}, {0.2, 0.4, 0.9, 1}));
  r.geometry.addVisual(r.model, "l3",
                       makeVisual(Visual::Shape::Cylinder, {0.04, 0.3, 0}, {0, 0, 0.15}, {0, 0, 0}, {0.2, 0.8, 0.3, 1}));
  r.geometry.addVisual(r.model, "ee",
                       makeVisual(Visual::Shape::Sphere, {0.03, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0.1, 0.8, 0.8, 1}));
  return r;
}

PinholeCamera testCamera(int size, const Eigen::Vector3d& eye = {1.8, 0.6, 0.9},
                         const Eigen::Vector3d& target = {0.0, 0.0, 0.5}) {
  return PinholeCamera::lookAt(Intrinsics::fromFieldOfView(55.0 * kinegrad::kPi / 180.0, size, size), eye, target);
}

scene::Scene testArmScene(int size) { return makeScene(testArm(), "ee", testCamera(size), scene::makeTObject()); }

/// Unit ray direction of pixel (x, y) in the world.
Eigen::Vector3d worldRay(const PinholeCamera& cam, int x, int y) {
  return (cam.unproject(x, y, 1.0) - cam.world_T_camera().t).normalized();
}

}  // namespace

TEST_CASE("ray casts hit analytic primitives at the right parameter and normal", "[scene]") {
  scene::RayHit hit;
  const Eigen::Vector3d o(0, 0, -5), d(0, 0, 2);  // t is in units of |d|
  REQUIRE(scene::intersectBox(o, d, {1, 2, 3}, 1e-4, hit));
  CHECK_THAT(hit.t, WithinAbs(1.0, 1e-15));
  CHECK(hit.normal.isApprox(Eigen::Vector3d(0, 0, -1)));
  REQUIRE(scene::intersectSphere(o, d, 1.5, 1e-4, hit));
  CHECK_THAT(hit.t, WithinAbs(1.75, 1e-15));
  REQUIRE(scene::intersectCylinder(o, d, 0.5, 1.0, 1e-4, hit));  // through the bottom cap
  CHECK_THAT(hit.t, WithinAbs(2.0, 1e-15));
  CHECK(hit.normal.isApprox(Eigen::Vector3d(0, 0, -1)));
  REQUIRE(scene::intersectCylinder({-3, 0, 0.2}, {1, 0, 0}, 0.5, 1.0, 1e-4, hit));  // through the side
  CHECK_THAT(hit.t, WithinAbs(2.5, 1e-15));
  CHECK(hit.normal.isApprox(Eigen::Vector3d(-1, 0, 0)));
  CHECK_FALSE(scene::intersectCylinder({-3, 0, 1.2}, {1, 0, 0}, 0.5, 1.0, 1e-4, hit));  // above the top
  CHECK_FALSE(scene::intersectBox({0, 0, 0}, d, {1, 1, 1}, 1e-4, hit));                // starts inside
  CHECK_FALSE(scene::intersectSphere({0, 3, -5}, d, 1.5, 1e-4, hit));                  // misses
}

TEST_CASE("table depth equals the analytic plane depth", "[scene]") {
  scene::Scene s = makeScene(staticRobot({}), "base", testCamera(48));
  s.has_object = false;
  s.table.half_extents = {50, 50};
  SECTION("camera looking straight down: depth = height above the table everywhere") {
    Intrinsics k = Intrinsics::fromFieldOfView(1.0, 40, 32);
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // z forward = world −z
    s.camera = PinholeCamera(k, RigidTransform<double>(R, Eigen::Vector3d(0.2, -0.1, 1.7)));
    s.table.height = 0.3;
    const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 40; ++x) {
        REQUIRE(r.labels(x, y) == scene::kLabelTable);
        REQUIRE_THAT(r.depth(x, y), WithinAbs(1.4, 1e-6));
      }
  }
  SECTION("oblique camera: every pixel's label and depth are the analytic ray-plane intersection") {
    // Oracle, for every pixel: the ray d = R (xn, yn, 1) with xn = (x - cx)/fx, yn = (y - cy)/fy meets
    // z = h at camera depth t = (h - c_z)/d_z (d has unit camera z); it is a table pixel iff t > 0,
    // t < far_plane and the hit lies inside the rectangle. Pixels within 1e-3 of an edge of that
    // condition are left out (the renderer's arithmetic may fall either way there).
    s.table.height = -0.05;
    auto check = [&](const Eigen::Vector2d& centre, const Eigen::Vector2d& half) {
      s.table.centre = centre;
      s.table.half_extents = half;
      const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
      const Intrinsics& k = s.camera.intrinsics();
      const Eigen::Matrix3d& R = s.camera.world_T_camera().R;
      const Eigen::Vector3d& c = s.camera.world_T_camera().t;
      int table = 0, far_table = 0, checked = 0;
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
          const Eigen::Vector3d d = R * Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
          const double t = d.z() < 0 ? (s.table.height - c.z()) / d.z() : -1.0;
          const Eigen::Vector2d hit = c.head<2>() + t * d.head<2>();
          const double margin = std::min({t - 0.0, s.far_plane - t, half.x() - std::abs(hit.x() - centre.x()),
                                          half.y() - std::abs(hit.y() - centre.y())});
          if (std::abs(margin) < 1e-3) continue;
          ++checked;
          INFO("pixel (" << x << ", " << y << "), analytic depth " << t);
          if (margin > 0) {
            ++table;
            far_table += t > 2.15;
            REQUIRE(r.labels(x, y) == scene::kLabelTable);
            REQUIRE_THAT(r.depth(x, y), WithinAbs(t, 2e-6 * t));
          } else {
            REQUIRE(r.labels(x, y) == scene::kLabelBackground);
            REQUIRE(r.depth(x, y) == static_cast<float>(s.far_plane));
          }
        }
      CHECK(checked > 48 * 48 - 100);
      return std::make_pair(table, far_table);
    };
    // A table reaching the far plane: a quarter of the image and more is table, much of it beyond 2.15 m.
    const auto big = check({0.3, 0.0}, {50, 50});
    CHECK(big.first > 48 * 48 / 4);
    CHECK(big.second > 100);
    // A small table: its edges cut the image.
    const auto small = check({0.1, -0.1}, {0.4, 0.3});
    CHECK(small.first > 30);
    CHECK(small.first < big.first - 100);
  }
}

TEST_CASE("sphere depth and silhouette match the analytic sphere", "[scene]") {
  const Eigen::Vector3d c(0.1, -0.05, 0.6);
  const double radius = 0.2;
  scene::Scene s = makeScene(staticRobot({makeVisual(Visual::Shape::Sphere, {radius, 0, 0}, c)}), "base", testCamera(64));
  s.has_object = false;
  s.table.enabled = false;
  const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
  const Eigen::Vector3d eye = s.camera.world_T_camera().t;
  const Eigen::Vector3d axis = s.camera.world_T_camera().R.col(2);
  const double footprint = (c - eye).norm() / s.camera.intrinsics().fx;  // metres per pixel at the sphere
  int inside = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const Eigen::Vector3d ray = worldRay(s.camera, x, y);
      const Eigen::Vector3d oc = c - eye;
      const double along = oc.dot(ray);
      const double dist = (oc - along * ray).norm();  // ray–centre distance
      if (dist < radius - footprint) {
        ++inside;
        REQUIRE(r.labels(x, y) == scene::robotLinkLabel(0));
        const double range = along - std::sqrt(radius * radius - dist * dist);
        const double depth = range * ray.dot(axis);  // camera z
        REQUIRE_THAT(r.depth(x, y), WithinAbs(depth, 1e-5));
      } else if (dist > radius + footprint) {
        REQUIRE(r.labels(x, y) == scene::kLabelBackground);
      }
    }
  CHECK(inside > 60);
}

TEST_CASE("box and cylinder hits lie on their surfaces", "[scene]") {
  const Eigen::Vector3d rpy(0.3, -0.4, 0.7);
  scene::Scene s = makeScene(staticRobot({makeVisual(Visual::Shape::Box, {0.3, 0.2, 0.4}, {0, -0.25, 0.5}, rpy),
                              makeVisual(Visual::Shape::Cylinder, {0.1, 0.35, 0}, {0, 0.25, 0.5}, rpy)}),
                 "base", testCamera(64));
  s.has_object = false;
  s.table.enabled = false;
  const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
  const std::vector<Visual> vis = s.geometry.visualsOf(0);
  int box = 0, cyl = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      if (r.labels(x, y) == scene::kLabelBackground) continue;
      const Eigen::Vector3d p = s.camera.unproject(x, y, r.depth(x, y));
      const Eigen::Vector3d pb = vis[0].link_T_visual.inverse() * p, pc = vis[1].link_T_visual.inverse() * p;
      // On the box surface: inside the box and on one face; or on the cylinder's side or caps.
      const Eigen::Vector3d hb(0.15, 0.1, 0.2);
      const double box_err = std::max((pb.cwiseAbs() - hb).maxCoeff(), 0.0);
      const double face_err = (hb - pb.cwiseAbs()).minCoeff();
      const bool on_box = box_err < 1e-5 && std::abs(face_err) < 1e-5;
      const double rr = std::hypot(pc.x(), pc.y());
      const bool on_side = std::abs(rr - 0.1) < 1e-5 && std::abs(pc.z()) < 0.175 + 1e-5;
      const bool on_cap = std::abs(std::abs(pc.z()) - 0.175) < 1e-5 && rr < 0.1 + 1e-5;
      REQUIRE((on_box || on_side || on_cap));
      box += on_box;
      cyl += on_side || on_cap;
    }
  CHECK(box > 100);
  CHECK(cyl > 50);
}

TEST_CASE("ground truth: end-effector and keypoints follow forward kinematics", "[scene]") {
  const scene::Scene s = testArmScene(64);
  Eigen::VectorXd q(4);
  q << 0.4, 0.5, 0.9, 0.3;
  Data<double> data(s.robot);
  forwardKinematics(s.robot, data, q);
  const kinegrad::GroundTruth gt = scene::computeGroundTruth(s, q);
  const RigidTransform<double>& world_T_ee = data.world_T_link[static_cast<size_t>(s.robot.linkIndex("ee"))];
  CHECK((gt.ee_uvd - s.camera.project(Eigen::Vector3d(world_T_ee.t)).uvd).norm() < 1e-12);
  REQUIRE(gt.keypoints_world.size() == 3);
  const auto kp_ee = s.object.keypointsInEe();
  for (size_t i = 0; i < 3; ++i) {
    CHECK((gt.keypoints_world[i] - world_T_ee * kp_ee[i]).norm() < 1e-12);
    CHECK((gt.keypoints_uvd[i] - s.camera.project(gt.keypoints_world[i]).uvd).norm() < 1e-9);
  }
  SECTION("the end-effector pixel shows the end-effector sphere") {
    scene::RenderOptions o;
    o.draw_object = false;
    const scene::RenderResult r = scene::render(s, q, o);
    const int x = static_cast<int>(std::lround(gt.ee_uvd.x())), y = static_cast<int>(std::lround(gt.ee_uvd.y()));
    REQUIRE(r.labels.contains(x, y));
    CHECK(r.labels(x, y) == scene::robotLinkLabel(s.robot.linkIndex("ee")));
    CHECK_THAT(r.depth(x, y), WithinAbs(gt.ee_uvd.z() - 0.03, 0.03));
    CHECK((r.ground_truth.ee_uvd - gt.ee_uvd).norm() == 0.0);
  }
}

namespace {
/// Every keypoint projects onto the object: the object is seen at the keypoint's
/// pixel or a neighbour (pixel rounding on thin parts), in front of the interior
/// keypoint, unless something nearer occludes the whole neighbourhood.
void checkKeypointsOnObject(const scene::Scene& s, const Eigen::VectorXd& q, int& visible, int& occluded) {
  const scene::RenderResult r = scene::render(s, q);
  for (const auto& k : r.ground_truth.keypoints_uvd) {
    const int x = static_cast<int>(std::lround(k.x())), y = static_cast<int>(std::lround(k.y()));
    REQUIRE(r.labels.contains(x, y));
    bool object = false;
    float nearest = 1e9f;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!r.labels.contains(x + dx, y + dy)) continue;
        nearest = std::min(nearest, r.depth(x + dx, y + dy));
        if (r.labels(x + dx, y + dy) == scene::kLabelObject) {
          object = true;
          CHECK(std::abs(r.depth(x + dx, y + dy) - k.z()) < 0.35);  // within the object's extent
        }
      }
    if (object) {
      ++visible;
    } else {
      ++occluded;
      INFO("keypoint at (" << k.transpose() << ") shows label " << r.labels(x, y));
      CHECK(nearest < k.z() - 1e-3);
    }
  }
}
}  // namespace

TEST_CASE("projected keypoints land on pixels labelled object", "[scene]") {
  scene::CollectionOptions opt;
  opt.num_sequences = 4;
  opt.frames_per_sequence = 3;
  opt.render_images = false;
  opt.seed = 7;
  INFO("seed " << opt.seed);
  int visible = 0, occluded = 0;
  const scene::Scene arm = testArmScene(64);
  for (const auto& sm : scene::collectDataset(arm, opt).samples) checkKeypointsOnObject(arm, sm.q, visible, occluded);
#if defined(KINEGRAD_TEST_HAVE_URDF)
  for (auto obj : {scene::makeTObject(), scene::makeMugObject(), scene::makeBoxObject(), scene::makeCylinderObject()}) {
    const scene::Scene iiwa = scene::defaultIiwaScene(64, obj);
    for (const auto& sm : scene::collectDataset(iiwa, opt).samples) checkKeypointsOnObject(iiwa, sm.q, visible, occluded);
  }
#endif
  CHECK(visible >= 4 * (visible + occluded) / 5);
}

TEST_CASE("rendering is deterministic, noise is seeded", "[scene]") {
  const scene::Scene s = testArmScene(48);
  Eigen::VectorXd q(4);
  q << -0.3, 0.6, 0.7, 1.0;
  scene::RenderOptions o;
  o.rgb_noise_sigma = 4.0;
  o.depth_noise_sigma = 0.01;
  o.noise_seed = 42;
  o.supersample = 2;
  const scene::RenderResult a = scene::render(s, q, o), b = scene::render(s, q, o);
  CHECK(a.rgb == b.rgb);
  CHECK(a.depth == b.depth);
  CHECK(a.labels == b.labels);
  o.noise_seed = 43;
  const scene::RenderResult c = scene::render(s, q, o);
  CHECK(a.rgb != c.rgb);
  CHECK(a.depth != c.depth);
  CHECK(a.labels == c.labels);

  // Noise statistics against the clean render: mean ≈ 0, std ≈ sigma (depth, non-background pixels).
  scene::RenderOptions clean_opt = o;
  clean_opt.rgb_noise_sigma = clean_opt.depth_noise_sigma = 0.0;
  const scene::RenderResult clean = scene::render(s, q, clean_opt);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < clean.depth.pixels.size(); ++i) {
    if (clean.labels.pixels[i] == scene::kLabelBackground) {
      CHECK(a.depth.pixels[i] == clean.depth.pixels[i]);
      continue;
    }
    const double e = double(a.depth.pixels[i]) - clean.depth.pixels[i];
    sum += e;
    sum2 += e * e;
    ++n;
  }
  REQUIRE(n > 300);
  CHECK(std::abs(sum / n) < 0.003);
  CHECK_THAT(std::sqrt(sum2 / n), WithinAbs(0.01, 0.002));
}

TEST_CASE("supersampling changes RGB only at edges, never depth or labels", "[scene]") {
  const scene::Scene s = testArmScene(96);
  Eigen::VectorXd q(4);
  q << 0.2, 0.3, 1.1, 0.0;
  scene::RenderOptions o;
  const scene::RenderResult one = scene::render(s, q, o);
  o.supersample = 3;
  const scene::RenderResult three = scene::render(s, q, o);
  CHECK(one.depth == three.depth);
  CHECK(one.labels == three.labels);
  CHECK(one.rgb != three.rgb);
  // Pixels whose 3×3 neighbourhood has one label and no checker edge keep their colour (±1 rounding).
  int same = 0, interior = 0;
  for (int y = 1; y < 95; ++y)
    for (int x = 1; x < 95; ++x) {
      bool uniform = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) uniform = uniform && one.labels(x + dx, y + dy) == one.labels(x, y);
      if (!uniform || one.labels(x, y) == scene::kLabelTable || one.labels(x, y) == scene::kLabelBackground) continue;
      ++interior;
      int diff = 0;
      for (int c = 0; c < 3; ++c) diff = std::max(diff, std::abs(int(one.rgb(x, y, c)) - int(three.rgb(x, y, c))));
      same += diff <= 12;
    }
  REQUIRE(interior > 20);
  CHECK(same >= interior * 9 / 10);
}

TEST_CASE("image sizes, labels and bad input", "[scene]") {
  scene::Scene s = testArmScene(32);
  Eigen::VectorXd q(4);
  q << 0.1, 0.4, 0.8, 0.2;
  for (int size : {32, 64, 256}) {
    s.camera = scene::withImageSize(s.camera, size, size);
    const scene::RenderResult r = scene::render(s, q);
    REQUIRE(r.rgb.width == size);
    REQUIRE(r.depth.height == size);
    std::set<std::uint16_t> labels(r.labels.pixels.begin(), r.labels.pixels.end());
    CHECK(labels.count(scene::kLabelObject) == 1);
    CHECK(labels.count(scene::kLabelTable) == 1);
    CHECK(labels.count(scene::robotLinkLabel(s.robot.linkIndex("l2"))) == 1);
    CHECK(scene::linkOfLabel(scene::robotLinkLabel(3)) == 3);
    CHECK(scene::linkOfLabel(scene::kLabelObject) == -1);
  }
  // The camera's field of view is kept by withImageSize: the ee lands at the same relative position.
  const auto small = scene::computeGroundTruth(s, q);
  s.camera = scene::withImageSize(s.camera, 64, 64);
  const auto big = scene::computeGroundTruth(s, q);
  CHECK_THAT((big.ee_uvd.x() + 0.5) / 64, WithinAbs((small.ee_uvd.x() + 0.5) / 256, 1e-12));

  scene::RenderOptions bad;
  bad.supersample = 0;
  CHECK_THROWS_AS(scene::render(s, q, bad), ValueError);
  bad.supersample = 1;
  bad.depth_noise_sigma = std::nan("");
  CHECK_THROWS_AS(scene::render(s, q, bad), ValueError);
  CHECK_THROWS_AS(scene::render(s, Eigen::VectorXd::Zero(3)), SizeError);
  Eigen::VectorXd qn = q;
  qn[1] = std::nan("");
  CHECK_THROWS_AS(scene::render(s, qn), ValueError);
  CHECK_THROWS_AS(makeScene(testArm(), "no_such_link", testCamera(32)), LookupError);
  CHECK_THROWS_AS(scene::makeObject("teapot"), LookupError);
  scene::GraspedObject broken = scene::makeBoxObject();
  broken.parts[0].size.x() = -1;
  CHECK_THROWS_AS(broken.validate(), ValueError);
}

TEST_CASE("mesh visuals are skipped, other visuals of the link still drawn", "[scene]") {
  Visual mesh;
  mesh.shape = Visual::Shape::Mesh;
  mesh.mesh_filename = "package://nowhere/arm.stl";
  mesh.size = Eigen::Vector3d::Ones();
  scene::Scene s = makeScene(staticRobot({mesh, makeVisual(Visual::Shape::Sphere, {0.1, 0, 0}, {0, 0, 0.5})}), "base",
                 testCamera(32));
  s.has_object = false;
  const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
  CHECK(std::count(r.labels.pixels.begin(), r.labels.pixels.end(), scene::robotLinkLabel(0)) > 10);
  REQUIRE(r.warnings.size() == 1);  // returned, not printed
  CHECK(r.warnings[0].find("package://nowhere/arm.stl") != std::string::npos);
}

TEST_CASE("a re-grasp moves the object in the hand", "[scene]") {
  scene::Scene s = testArmScene(48);
  Eigen::VectorXd q(4);
  q << 0.3, 0.5, 0.8, 0.0;
  const scene::RenderResult a = scene::render(s, q);
  const auto kp_a = s.object.keypointsInEe();
  s.object = s.object.regrasped(scene::flangeGrasp(0.05, 0.8, 0.4));
  const auto kp_b = s.object.keypointsInEe();
  const scene::RenderResult b = scene::render(s, q);
  CHECK(a.rgb != b.rgb);
  for (size_t i = 0; i < kp_a.size(); ++i) {
    CHECK((kp_b[i] - s.object.ee_T_object * s.object.keypoints_in_object[i]).norm() < 1e-15);
    CHECK((kp_a[i] - kp_b[i]).norm() > 0.01);
    CHECK((b.ground_truth.keypoints_world[i] - b.ground_truth.world_T_ee * kp_b[i]).norm() < 1e-12);
  }
}

TEST_CASE("data collection follows the protocol and is deterministic", "[scene]") {
  const scene::Scene s = testArmScene(32);
  scene::CollectionOptions opt;
  opt.num_sequences = 3;
  opt.frames_per_sequence = 6;
  opt.wrist_coordinates = {2, 3};
  opt.seed = 11;
  INFO("seed " << opt.seed);
  const kinegrad::Dataset a = scene::collectDataset(s, opt);
  REQUIRE(a.samples.size() == 18);
  CHECK(a.numSequences() == 3);
  CHECK(a.joint_names == std::vector<std::string>{"j1", "j2", "j3", "j4"});
  CHECK(a.keypoints_in_ee.size() == 3);
  for (const auto& sm : a.samples) {
    const kinegrad::Sample& first = a.samples[static_cast<size_t>(sm.sequence * 6)];
    CHECK_THAT(sm.time, WithinAbs(sm.frame / 5.0, 1e-15));
    CHECK(sm.q.head<2>() == first.q.head<2>());  // only the wrist moves
    CHECK((sm.q.array() >= s.robot.lowerLimits().array()).all());
    CHECK((sm.q.array() <= s.robot.upperLimits().array()).all());
    CHECK(sm.ground_truth.keypointsInImage(s.camera, opt.image_margin));
    for (const auto& k : sm.ground_truth.keypoints_world) CHECK(k.z() > s.table.height);
    CHECK(sm.rgb.width == 32);
    CHECK(sm.labels.width == 32);
  }
  // Smooth wrist motion: consecutive frames differ, by less than amplitude · 2π f_max / rate.
  const double max_step = opt.wrist_amplitude * 2 * kinegrad::kPi * opt.wrist_max_frequency / opt.rate_hz;
  for (size_t i = 1; i < 6; ++i) {
    const double step = (a.samples[i].q - a.samples[i - 1].q).cwiseAbs().maxCoeff();
    CHECK(step > 0.0);
    CHECK(step <= max_step + 1e-12);
  }
  const kinegrad::Dataset b = scene::collectDataset(s, opt);
  for (size_t i = 0; i < a.samples.size(); ++i) {
    CHECK(a.samples[i].q == b.samples[i].q);
    CHECK(a.samples[i].rgb == b.samples[i].rgb);
    CHECK(a.samples[i].depth == b.samples[i].depth);
  }
  opt.seed = 12;
  CHECK(scene::collectDataset(s, opt).samples[0].q != a.samples[0].q);

  scene::Scene hidden = s;  // the camera looks away: no configuration is acceptable
  hidden.camera = testCamera(32, {2, 0, 0.5}, {4, 0, 0.5});
  opt.max_attempts_per_sequence = 50;
  CHECK_THROWS_AS(scene::collectDataset(hidden, opt), ValueError);
}

TEST_CASE("sine-motion transitions stay within limits and chain", "[scene]") {
  const Model<double> arm = testArm().model;
  scene::SineMotionOptions opt;
  opt.seed = 3;
  const auto tr = scene::sineMotionDataset(arm, opt);
  REQUIRE(tr.size() == 2000);
  for (size_t i = 0; i < tr.size(); ++i) {
    CHECK(((tr[i].theta_next - tr[i].theta) - tr[i].u).norm() < 1e-15);
    CHECK((tr[i].theta.array() >= arm.lowerLimits().array() + opt.limit_margin - 1e-12).all());
    CHECK((tr[i].theta.array() <= arm.upperLimits().array() - opt.limit_margin + 1e-12).all());
    if (i % static_cast<size_t>(opt.steps_per_episode) != 0) CHECK(tr[i].theta == tr[i - 1].theta_next);
  }
  const auto again = scene::sineMotionDataset(arm, opt);
  CHECK(again.back().theta_next == tr.back().theta_next);
  CHECK(tr[0].theta != tr[static_cast<size_t>(opt.steps_per_episode)].theta);
}

#if defined(KINEGRAD_TEST_HAVE_URDF)
TEST_CASE("default iiwa scene: the object is in view at the default configuration", "[scene]") {
  const scene::Scene s = scene::defaultIiwaScene();
  CHECK(s.camera.width() == 64);
  CHECK(s.eeLinkName() == "iiwa_link_ee");
  const double distance = (s.camera.world_T_camera().t - Eigen::Vector3d(0, 0, 0.5)).norm();
  CHECK(distance > 1.7);
  CHECK(distance < 2.3);
  const scene::RenderResult r = scene::render(s, scene::defaultIiwaConfiguration());
  CHECK(r.ground_truth.keypointsInImage(s.camera, 2.0));
  const auto n_object = std::count(r.labels.pixels.begin(), r.labels.pixels.end(), scene::kLabelObject);
  CHECK(n_object > 20);
  std::set<int> links;
  for (auto l : r.labels.pixels)
    if (scene::isRobotLabel(l)) links.insert(scene::linkOfLabel(l));
  CHECK(links.size() >= 6);
}
#endif

TEST_CASE("RGB is the hand-computed Lambert value: one-sided, in R, G, B order", "[scene]") {
  // Lighting defaults: l = (0.45, 0.25, 1)/|.|, ambient 0.35, diffuse 0.65. For the table's upward
  // normal n·l = 1/sqrt(1.265) = 0.889108, shade = 0.35 + 0.65·0.889108 = 0.927920; seen from below
  // (n = −z) n·l < 0 and the shade is the ambient 0.35 alone. 8-bit value = round(255 · rgb · shade).
  scene::Scene s = makeScene(staticRobot({}), "base", testCamera(16));
  s.has_object = false;
  s.table.height = 0.3;
  s.table.checker_size = 0;
  s.table.half_extents = {50, 50};
  s.table.rgb = {0.8, 0.5, 0.2};
  const Intrinsics k = Intrinsics::fromFieldOfView(1.0, 12, 10);
  auto expectEverywhere = [](const scene::RenderResult& r, int red, int green, int blue) {
    for (int y = 0; y < r.rgb.height; ++y)
      for (int x = 0; x < r.rgb.width; ++x) {
        INFO("pixel (" << x << ", " << y << ")");
        REQUIRE(r.labels(x, y) == scene::kLabelTable);
        REQUIRE(int(r.rgb(x, y, 0)) == red);
        REQUIRE(int(r.rgb(x, y, 1)) == green);
        REQUIRE(int(r.rgb(x, y, 2)) == blue);
      }
  };
  SECTION("from above: 255 · (0.8, 0.5, 0.2) · 0.927920 = (189.30, 118.31, 47.32)") {
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // looking down
    s.camera = PinholeCamera(k, RigidTransform<double>(R, Eigen::Vector3d(0.2, -0.1, 1.7)));
    expectEverywhere(scene::render(s, Eigen::VectorXd(0)), 189, 118, 47);
  }
  SECTION("from below: 255 · (0.8, 0.5, 0.2) · 0.35 = (71.4, 44.625, 17.85)") {
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, 1, 0, 0, 0, 1;  // looking up
    s.camera = PinholeCamera(k, RigidTransform<double>(R, Eigen::Vector3d(0.2, -0.1, -0.5)));
    expectEverywhere(scene::render(s, Eigen::VectorXd(0)), 71, 45, 18);
  }
  SECTION("no table: the background gradient runs from top (row 0) to bottom (last row)") {
    s.table.enabled = false;
    s.background.top = {0.2, 0.4, 0.6};
    s.background.bottom = {1.0, 0.0, 0.32};
    s.camera = PinholeCamera(k, RigidTransform<double>(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 5)));
    const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
    // Row y of 10 mixes s = y/9: 255·(0.2, 0.4, 0.6) = (51, 102, 153) at the top, (255, 0, 81.6) at the bottom,
    // and at y = 3: 255·((2/3)·top + (1/3)·bottom) = (119.0, 68.0, 129.2).
    for (int x = 0; x < 12; ++x) {
      CHECK(r.labels(x, 0) == scene::kLabelBackground);
      CHECK(std::vector<int>{r.rgb(x, 0, 0), r.rgb(x, 0, 1), r.rgb(x, 0, 2)} == std::vector<int>{51, 102, 153});
      CHECK(std::vector<int>{r.rgb(x, 9, 0), r.rgb(x, 9, 1), r.rgb(x, 9, 2)} == std::vector<int>{255, 0, 82});
      CHECK(std::vector<int>{r.rgb(x, 3, 0), r.rgb(x, 3, 1), r.rgb(x, 3, 2)} == std::vector<int>{119, 68, 129});
    }
  }
}

TEST_CASE("a sphere's RGB is Lambert with the analytic normal, its far side gets the ambient alone", "[scene]") {
  // Light from the side (about perpendicular to the view) so that half of the visible sphere faces away from it.
  const Eigen::Vector3d c(0.1, -0.05, 0.6), rgb(0.9, 0.4, 0.1);
  const double radius = 0.2;
  scene::Scene s = makeScene(
      staticRobot({makeVisual(Visual::Shape::Sphere, {radius, 0, 0}, c, {0.4, -0.2, 1.1}, {rgb.x(), rgb.y(), rgb.z(), 1})}),
      "base", testCamera(64));
  s.has_object = false;
  s.table.enabled = false;
  s.light.direction_to_light = Eigen::Vector3d(0.3, -1.0, 0.2).normalized();
  s.light.ambient = 0.3;
  s.light.diffuse = 0.7;
  const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
  const Eigen::Vector3d eye = s.camera.world_T_camera().t;
  const double footprint = (c - eye).norm() / s.camera.intrinsics().fx;
  int lit = 0, dark = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const Eigen::Vector3d ray = worldRay(s.camera, x, y);
      const Eigen::Vector3d oc = c - eye;
      const double along = oc.dot(ray), dist = (oc - along * ray).norm();
      if (dist > radius - 2 * footprint) continue;  // silhouette edge
      const Eigen::Vector3d p = eye + (along - std::sqrt(radius * radius - dist * dist)) * ray;
      const double n_dot_l = ((p - c) / radius).dot(s.light.direction_to_light);
      const double shade = 0.3 + 0.7 * std::max(0.0, n_dot_l);
      (n_dot_l > 0.05 ? lit : n_dot_l < -0.05 ? dark : lit) += 1;
      INFO("pixel (" << x << ", " << y << "), n.l = " << n_dot_l);
      REQUIRE(r.labels(x, y) == scene::robotLinkLabel(0));
      for (int ch = 0; ch < 3; ++ch) REQUIRE_THAT(double(r.rgb(x, y, ch)), WithinAbs(255.0 * rgb[ch] * shade, 1.0));
    }
  CHECK(lit > 25);  // 34 and 33 at this size
  CHECK(dark > 25);
}

TEST_CASE("drawing helpers: pixels written by hand", "[scene][draw]") {
  using scene::Rgb;
  const Rgb red{255, 0, 0}, white{255, 255, 255}, black{0, 0, 0};
  auto img = [&](int w, int h) { return RgbImage(w, h, 3, 255); };
  auto at = [](const RgbImage& im, int x, int y) { return Rgb{im(x, y, 0), im(x, y, 1), im(x, y, 2)}; };
  auto countOf = [&](const RgbImage& im, const Rgb& col) {
    int n = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) n += at(im, x, y) == col;
    return n;
  };
  SECTION("upscale repeats each pixel in a factor x factor block") {
    RgbImage in(2, 1, 3);
    in(0, 0, 0) = 10, in(0, 0, 1) = 20, in(0, 0, 2) = 30, in(1, 0, 0) = 40, in(1, 0, 1) = 50, in(1, 0, 2) = 60;
    const RgbImage out = scene::upscale(in, 3);
    REQUIRE(out.width == 6);
    REQUIRE(out.height == 3);
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 6; ++x) CHECK(at(out, x, y) == (x < 3 ? Rgb{10, 20, 30} : Rgb{40, 50, 60}));
    CHECK_THROWS_AS(scene::upscale(in, 0), ValueError);
  }
  SECTION("putPixel ignores pixels outside the image") {
    RgbImage im = img(3, 2);
    scene::putPixel(im, -1, 0, red);
    scene::putPixel(im, 3, 1, red);
    scene::putPixel(im, 0, 2, red);
    CHECK(countOf(im, white) == 6);
    scene::putPixel(im, 2, 1, red);
    CHECK(at(im, 2, 1) == red);
    CHECK(countOf(im, white) == 5);
  }
  SECTION("lines: horizontal, diagonal, clipped, non-finite") {
    RgbImage im = img(8, 6);
    scene::drawLine(im, 1, 1, 5, 1, red);
    for (int x = 0; x < 8; ++x) CHECK(at(im, x, 1) == (x >= 1 && x <= 5 ? red : white));
    CHECK(countOf(im, red) == 5);
    RgbImage d = img(8, 6);
    scene::drawLine(d, 0, 0, 3, 3, red);
    CHECK(countOf(d, red) == 4);
    for (int i = 0; i < 4; ++i) CHECK(at(d, i, i) == red);
    RgbImage c = img(8, 6);
    scene::drawLine(c, -5, 2, 20, 2, red);  // runs off both sides: the row inside is drawn, nothing else
    CHECK(countOf(c, red) == 8);
    RgbImage n = img(8, 6);
    scene::drawLine(n, 0, 0, std::nan(""), 3, red);
    CHECK(countOf(n, white) == 48);
  }
  SECTION("marker: a + of half-size r in the colour inside a one-pixel dark outline") {
    RgbImage im = img(9, 9);
    scene::drawMarker(im, 4.2, 3.8, 2, red);  // rounds to (4, 4)
    // Colour: x = 2..6 on row 4 and y = 2..6 on column 4: 5 + 5 − 1 = 9 pixels.
    CHECK(countOf(im, red) == 9);
    for (int d = -2; d <= 2; ++d) {
      CHECK(at(im, 4 + d, 4) == red);
      CHECK(at(im, 4, 4 + d) == red);
    }
    // Outline: the bands x = 1..7, y = 3..5 and x = 3..5, y = 1..7 (21 + 21 − 9 = 33) less the colour.
    CHECK(countOf(im, black) == 33 - 9);
    CHECK(at(im, 1, 3) == black);
    CHECK(at(im, 5, 7) == black);
    CHECK(at(im, 2, 2) == white);
    CHECK(at(im, 0, 4) == white);
    CHECK(at(im, 4, 8) == white);
  }
  SECTION("box: the outline of a (2r+1)-square, 8r pixels") {
    RgbImage im = img(9, 9);
    scene::drawBox(im, 4, 4, 2, red);
    CHECK(countOf(im, red) == 16);
    for (int d = -2; d <= 2; ++d) {
      CHECK(at(im, 4 + d, 2) == red);
      CHECK(at(im, 4 + d, 6) == red);
      CHECK(at(im, 2, 4 + d) == red);
      CHECK(at(im, 6, 4 + d) == red);
    }
    CHECK(at(im, 4, 4) == white);
  }
  SECTION("contact sheet: tiles on a grid, gap pixels of the fill") {
    std::vector<RgbImage> tiles;
    for (std::uint8_t i = 0; i < 3; ++i) tiles.emplace_back(2, 2, 3, static_cast<std::uint8_t>(10 * (i + 1)));
    const RgbImage sheet = scene::contactSheet(tiles, 2, 1, {1, 2, 3});
    REQUIRE(sheet.width == 2 * 2 + 3 * 1);  // two columns of 2 px, three 1 px gaps
    REQUIRE(sheet.height == 2 * 2 + 3 * 1);
    CHECK(at(sheet, 0, 0) == Rgb{1, 2, 3});
    CHECK(at(sheet, 1, 1) == Rgb{10, 10, 10});  // tile 0 at (1, 1)
    CHECK(at(sheet, 2, 2) == Rgb{10, 10, 10});
    CHECK(at(sheet, 3, 1) == Rgb{1, 2, 3});
    CHECK(at(sheet, 4, 1) == Rgb{20, 20, 20});  // tile 1 at (4, 1)
    CHECK(at(sheet, 1, 4) == Rgb{30, 30, 30});  // tile 2 at (1, 4)
    CHECK(at(sheet, 5, 5) == Rgb{1, 2, 3});     // no fourth tile
    CHECK_THROWS_AS(scene::contactSheet({}, 2), ValueError);
    tiles.emplace_back(3, 2, 3);
    CHECK_THROWS_AS(scene::contactSheet(tiles, 2), SizeError);
  }
  SECTION("depth to grey: near white, far and beyond black, linear between") {
    DepthImage d(5, 1, 1);
    d(0, 0) = 0.5f, d(1, 0) = 1.0f, d(2, 0) = 2.0f, d(3, 0) = 3.0f, d(4, 0) = 7.0f;
    const RgbImage g = scene::depthToRgb(d, 1.0, 3.0);
    CHECK(at(g, 0, 0) == Rgb{255, 255, 255});
    CHECK(at(g, 1, 0) == Rgb{255, 255, 255});
    CHECK(at(g, 2, 0) == Rgb{128, 128, 128});  // lround(255 · 0.5) = lround(127.5) = 128
    CHECK(at(g, 3, 0) == Rgb{0, 0, 0});
    CHECK(at(g, 4, 0) == Rgb{0, 0, 0});
    CHECK_THROWS_AS(scene::depthToRgb(d, 3.0, 3.0), ValueError);
  }
}

TEST_CASE("the nearer surface wins whatever the drawing order (depth test)", "[scene]") {
  // A small red sphere in front of a large blue one, on the camera's line of sight to the large one's
  // centre. Wherever the small one covers the large one, depth, colour and shading are the small one's,
  // whether it is drawn first or last.
  const PinholeCamera cam = testCamera(48);
  const Eigen::Vector3d eye = cam.world_T_camera().t;
  const Eigen::Vector3d far_c(0.0, 0.0, 0.5), toward = (eye - far_c).normalized();
  const Eigen::Vector3d near_c = far_c + 1.0 * toward;
  const double far_r = 0.3, near_r = 0.15;
  const Visual big = makeVisual(Visual::Shape::Sphere, {far_r, 0, 0}, far_c, {0, 0, 0}, {0.1, 0.2, 0.9, 1});
  const Visual small = makeVisual(Visual::Shape::Sphere, {near_r, 0, 0}, near_c, {0, 0, 0}, {0.9, 0.2, 0.1, 1});
  const Eigen::Vector3d axis = cam.world_T_camera().R.col(2);
  for (const bool small_first : {true, false}) {
    INFO("small sphere drawn " << (small_first ? "first" : "last"));
    scene::Scene s = makeScene(staticRobot(small_first ? std::vector<Visual>{small, big} : std::vector<Visual>{big, small}),
                               "base", cam);
    s.has_object = false;
    s.table.enabled = false;
    const scene::RenderResult r = scene::render(s, Eigen::VectorXd(0));
    const double footprint = (near_c - eye).norm() / cam.intrinsics().fx;
    int covered = 0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 48; ++x) {
        const Eigen::Vector3d ray = worldRay(cam, x, y);
        const Eigen::Vector3d oc = near_c - eye;
        const double along = oc.dot(ray), dist = (oc - along * ray).norm();
        if (dist > near_r - 2 * footprint) continue;
        ++covered;
        const double depth = (along - std::sqrt(near_r * near_r - dist * dist)) * ray.dot(axis);
        INFO("pixel (" << x << ", " << y << ")");
        REQUIRE_THAT(r.depth(x, y), WithinAbs(depth, 1e-5));
        REQUIRE(int(r.rgb(x, y, 0)) > 2 * int(r.rgb(x, y, 2)));  // red (0.9) over blue (0.1), not the blue sphere's
      }
    CHECK(covered > 60);  // about 90 at this size
  }
}
