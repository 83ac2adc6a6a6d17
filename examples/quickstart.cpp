// docs/quickstart.md as one program: every ```cpp block of that page is a piece
// of this file, verbatim, in order (`ctest -R quickstart` checks it and runs the
// program, which exits non-zero when a number is wrong).
//
//   ./quickstart [robot.urdf]      (default: data/robots/iiwa14.urdf)

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <kinegrad/kinegrad.hpp>  // the core: needs only Eigen (target kinegrad::kinegrad)
#include <kinegrad/io/urdf.hpp>   // kinegrad::loadUrdf (target kinegrad::urdf, links urdfdom)

using namespace kinegrad;

int main(int argc, char** argv) {
  bool ok = true;
  auto expect = [&ok](bool condition, const char* what) {
    if (!condition) std::printf("FAIL: %s\n", what);
    ok = ok && condition;
  };

  // 1. Load a robot: the built-in iiwa14 (built in code), or any URDF file.
  const Model<double> model = robots::iiwa14();
  const Model<double> from_file = loadUrdf(argc > 1 ? argv[1] : "data/robots/iiwa14.urdf");
  std::printf("%s: %d links, %d joints, nq = %d\n", from_file.name().c_str(), from_file.numLinks(),
              from_file.numJoints(), from_file.nq());
  for (int i = 0; i < model.nq(); ++i)
    std::printf("  q[%d]: joint %s, limits [%.3f, %.3f] rad\n", i, model.coordinateName(i).c_str(),
                model.lowerLimits()[i], model.upperLimits()[i]);

  // 2. Forward kinematics: a Data workspace (one per thread), then poses by link name.
  Data<double> data(model);
  Eigen::VectorXd q(7);
  q << 0.1, 0.5, -0.2, -1.2, 0.3, 0.8, 0.0;
  forwardKinematics(model, data, q);
  const int ee = model.linkIndex("iiwa_link_ee");  // unknown name: LookupError, "did you mean ...?"
  const RigidTransform<double> world_T_ee = data.world_T_link[ee];
  std::printf("end-effector at (%.4f, %.4f, %.4f) m\n", world_T_ee.t.x(), world_T_ee.t.y(), world_T_ee.t.z());
  const RigidTransform<double> same = linkPlacement(model, q, "iiwa_link_ee");  // one link, no Data
  expect((same.t - world_T_ee.t).norm() < 1e-12, "linkPlacement agrees with forwardKinematics");

  // Joint limits are not applied by forwardKinematics; these helpers do.
  Rng rng(42);                                                       // seeded: same numbers every run
  const Eigen::VectorXd q_random = randomConfiguration(model, rng);  // uniform within the limits
  const Eigen::VectorXd q_clamped = clampToLimits(model, 3.0 * q_random);
  expect(withinLimits(model, q_random) && withinLimits(model, q_clamped), "random and clamped q within limits");

  // 3. Jacobians by link name (after forwardKinematics with the same q).
  const Matrix6X<double> J = linkJacobian(model, data, "iiwa_link_ee");  // rows vx vy vz wx wy wz
  const Eigen::Vector3d tip_in_ee(0.0, 0.0, 0.1);                        // a point 10 cm along the flange axis
  Eigen::MatrixXd J_tip;                                                 // 3 x nq
  const Eigen::Vector3d tip = pointPosition(model, data, "iiwa_link_ee", tip_in_ee, &J_tip);
  // Check the first against central differences of the end-effector position.
  double fd_error = 0;
  for (int i = 0; i < model.nq(); ++i) {
    Eigen::VectorXd q_plus = q, q_minus = q;
    q_plus[i] += 1e-6;
    q_minus[i] -= 1e-6;
    const Eigen::Vector3d dp_dqi =
        (linkPlacement(model, q_plus, ee).t - linkPlacement(model, q_minus, ee).t) / 2e-6;
    fd_error = std::max(fd_error, (dp_dqi - J.col(i).head<3>()).cwiseAbs().maxCoeff());
  }
  std::printf("linkJacobian vs central differences: max error %.2e\n", fd_error);
  expect(fd_error < 1e-8, "linkJacobian matches central differences");

  // 4. The same derivatives by dual numbers: cast the model once, seed one lane per coordinate.
  using D = Dual<double, 7>;                 // a value and 7 derivative lanes
  const Model<D> model_d = model.cast<D>();  // once, not per evaluation
  Data<D> data_d(model_d);
  VectorX<D> q_d(7);
  for (int i = 0; i < 7; ++i) q_d[i] = D(q[i], i);  // value q[i], derivative 1 in lane i
  forwardKinematics(model_d, data_d, q_d);           // q's scalar must be the model's
  const Vector3<D>& p_d = data_d.world_T_link[ee].t;
  double dual_error = std::abs(p_d.x().a - world_T_ee.t.x());  // .a: the value
  for (int i = 0; i < 7; ++i)
    for (int r = 0; r < 3; ++r) dual_error = std::max(dual_error, std::abs(p_d[r].v[i] - J(r, i)));  // .v[i]: d/dq_i
  // Or the whole 6 x nq Jacobian in one call; DualKinematics keeps the cast model.
  DualKinematics<> dual(model);
  const Matrix6X<double> J_dual = dual.linkJacobian(q, "iiwa_link_ee");
  dual_error = std::max(dual_error, (J_dual - J).cwiseAbs().maxCoeff());
  std::printf("dual vs analytic Jacobian: max difference %.2e\n", dual_error);
  expect(dual_error < 1e-12, "dual and analytic Jacobians agree");

  // 5. A camera: intrinsics (pixels) and extrinsics (world_T_camera; x right, y down, z forward).
  const Intrinsics K = Intrinsics::fromFieldOfView(1.0, 320, 240);  // 1 rad wide, centred principal point
  const PinholeCamera camera =
      PinholeCamera::lookAt(K, Eigen::Vector3d(2.0, 0.5, 1.2), Eigen::Vector3d(0.3, 0.0, 0.6));
  Eigen::Matrix3d J_uvd_p;  // d(u, v, depth)/d(world point)
  const Projection<double> seen = camera.project(tip, &J_uvd_p);
  expect(seen.in_front && camera.inImage(seen.uvd[0], seen.uvd[1]), "the tool tip is in the image");
  std::printf("tool tip at pixel (%.2f, %.2f), depth %.3f m\n", seen.uvd[0], seen.uvd[1], seen.uvd[2]);
  const Eigen::MatrixXd J_uvd_q = J_uvd_p * J_tip;  // chain rule: 3 x nq, pixels (and metres) per radian
  const Projection<double> above = camera.project(tip + Eigen::Vector3d(0, 0, 0.05));  // expressions work
  expect((camera.unproject(seen.uvd) - tip).norm() < 1e-9, "unproject inverts project");
  expect(above.in_front && J_uvd_q.allFinite(), "projection Jacobian");

  // 6. Fit virtual links: K = 3 points of a held object on the end-effector, from
  //    noisy keypoints (0.5 px, 5 mm) seen at 40 configurations.
  Eigen::Matrix3Xd phi_true(3, 3);  // column k: point k in end-effector coordinates (m)
  phi_true << 0.05, -0.05, 0.00,
              0.00, 0.00, 0.08,
              0.10, 0.10, 0.15;
  schema::KeypointDataset dataset;
  for (int t = 0; t < 40; ++t) {
    schema::KeypointSample sample;
    sample.q = q;
    for (int i = 0; i < 7; ++i) sample.q[i] += rng.uniform(-0.4, 0.4);
    forwardKinematics(model, data, sample.q);
    sample.z.resize(3, 3);  // (u, v, depth) per keypoint
    for (int k = 0; k < 3; ++k)
      sample.z.col(k) = camera.projectOrThrow(data.world_T_link[ee] * phi_true.col(k)) +
                        Eigen::Vector3d(0.5 * rng.normal(), 0.5 * rng.normal(), 0.005 * rng.normal());
    dataset.push_back(sample);
  }
  schema::RegressionOptions fit_options;
  fit_options.parent_link = "iiwa_link_ee";               // required when the robot has several leaf links
  fit_options.sigma = Eigen::Vector3d(0.5, 0.5, 0.005);   // the noise per coordinate: px, px, m
  const schema::RegressionResult fit = schema::fitVirtualLinks(model, camera, dataset, fit_options);
  const Eigen::Matrix3Xd phi_sd = fit.links.stddev();     // from the covariance of phi
  for (int k = 0; k < 3; ++k)
    std::printf("phi_%d = (%.4f, %.4f, %.4f) m, sd (%.1f, %.1f, %.1f) mm, error %.1f mm\n", k, fit.links.phi(0, k),
                fit.links.phi(1, k), fit.links.phi(2, k), 1e3 * phi_sd(0, k), 1e3 * phi_sd(1, k), 1e3 * phi_sd(2, k),
                1e3 * (fit.links.phi.col(k) - phi_true.col(k)).norm());
  expect(fit.converged() && (fit.links.phi - phi_true).colwise().norm().maxCoeff() < 0.01, "fit recovers phi to 1 cm");

  // 7. Place the object: plan joint actions so that its keypoints reach a goal image.
  const control::KeypointModel keypoint_model(model, camera, fit.links);
  Eigen::VectorXd q_goal = q;
  q_goal[0] += 0.3;
  q_goal[3] += 0.2;
  const Eigen::Matrix3Xd goal = control::goalKeypointsAt(keypoint_model, q_goal);  // (u, v, depth) per point
  control::PlacingOptions place_options;
  place_options.horizon = 10;  // T steps of joint motion
  const control::ActionResult plan = control::placeObject(keypoint_model, q, goal, place_options);
  std::printf("placing: %s after %d iterations, max pixel error %.4f px\n", optim::toString(plan.status),
              plan.iterations, plan.max_pixel_error);
  const Eigen::VectorXd q_final = plan.predicted.theta.col(place_options.horizon);  // theta_T
  expect(plan.max_pixel_error < 1.0 && withinLimits(model, q_final, 1e-9), "placing reaches the goal within 1 px");

  // 8. Bad input is a kinegrad::Error with a message that names the problem.
  try {
    model.linkIndex("iiwa_link_e");
  } catch (const LookupError& e) {
    std::printf("%s\n", e.what());  // ... has no link named 'iiwa_link_e'; did you mean 'iiwa_link_ee' ...
  }
  try {
    forwardKinematics(model, data, Eigen::VectorXd::Zero(6));
  } catch (const Error& e) {
    std::printf("%s\n", e.what());  // forwardKinematics: q: expected 7 coordinates, got 6
  }

  std::printf("%s\n", ok ? "quickstart: OK" : "quickstart: FAILED");
  return ok ? EXIT_SUCCESS : EXIT_FAILURE;
}
