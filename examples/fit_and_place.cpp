// Fit virtual links to synthetic keypoints on the iiwa (with noise, outliers
// and a missed detection), print the recovered φ with its uncertainty, then
// place the object at a goal in the image and print the final pixel error per
// keypoint. Exits non-zero if the fit or the placing fails.
//
//   ./fit_and_place [seed]

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/schema/regression.hpp"

using namespace kinegrad;

int main(int argc, char** argv) {
  unsigned seed = 1u;
  if (argc > 2 || (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h"))) {
    std::fprintf(argc > 2 ? stderr : stdout, "usage: fit_and_place [SEED]   (a whole number, default 1)\n");
    return argc > 2 ? 2 : 0;
  }
  if (argc == 2) {
    // The whole token is the seed ("abc" or "3x" used to run seed 0 or 3 without a word).
    char* end = nullptr;
    const unsigned long v = std::strtoul(argv[1], &end, 10);
    if (end == argv[1] || *end != '\0' || argv[1][0] == '-' || v > 0xffffffffUL) {
      std::fprintf(stderr, "fit_and_place: SEED: '%s' is not a whole number\n", argv[1]);
      return 2;
    }
    seed = static_cast<unsigned>(v);
  }
  std::printf("fit_and_place: seed %u\n", seed);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> offset(-0.5, 0.5);

  const Model<double> model = robots::iiwa14();
  const PinholeCamera camera = scene::defaultCamera(256);
  const auto truth = scene::makeTObject().keypointsInEe();  // φ̄ on iiwa_link_ee
  const int K = static_cast<int>(truth.size());
  Eigen::Matrix3Xd phi_true(3, K);
  for (int k = 0; k < K; ++k) phi_true.col(k) = truth[static_cast<size_t>(k)];
  const Eigen::VectorXd q_home = scene::defaultIiwaConfiguration();

  // Phase 2 data: 30 configurations, keypoints with 0.5 px / 5 mm noise,
  // three bad detections and one missed one.
  const double sigma_px = 0.5, sigma_depth = 0.005;
  schema::KeypointDataset data;
  Data<double> d(model);
  const int ee = model.linkIndex("iiwa_link_ee");
  for (int t = 0; t < 30; ++t) {
    schema::KeypointSample s;
    s.q = q_home;
    for (int i = 0; i < 7; ++i) s.q[i] += offset(rng);
    Matrix3X<double> z;
    if (!schema::projectVirtualPoints(model, d, camera, ee, Matrix3X<double>(phi_true), s.q, z)) continue;
    for (int k = 0; k < K; ++k) z.col(k) += Eigen::Vector3d(sigma_px * n01(rng), sigma_px * n01(rng), sigma_depth * n01(rng));
    s.z = z;
    data.push_back(s);
  }
  const std::vector<int> corrupted{4, 13, 22};
  for (int t : corrupted) data[static_cast<size_t>(t)].z(0, t % K) += 25.0 + (t % 7);
  data[7].visible.assign(static_cast<size_t>(K), true);
  data[7].visible[1] = false;

  schema::RegressionOptions fit_options;
  fit_options.sigma = Eigen::Vector3d(sigma_px, sigma_px, sigma_depth);
  fit_options.loss = optim::RobustLoss::cauchy(3.0);
  const schema::RegressionResult fit = schema::fitVirtualLinks(model, camera, data, fit_options);
  std::printf("\nvirtual-link regression (%zu samples, K = %d, LM + Cauchy loss): %s after %d iterations, %s\n",
              data.size(), K, optim::toString(fit.status), fit.iterations, fit.message.c_str());
  const Eigen::Matrix3Xd sd = fit.links.stddev();
  std::printf("  %-10s %28s   %28s   %s\n", "point", "phi [m] (+- 1 sd, mm)", "true phi [m]", "error [mm]");
  for (int k = 0; k < K; ++k) {
    const Eigen::Vector3d p = fit.links.phi.col(k);
    std::printf("  %-10s % .4f(%.1f) % .4f(%.1f) % .4f(%.1f)   % .4f % .4f % .4f   %.2f\n", fit.links.name(k).c_str(),
                p.x(), 1e3 * sd(0, k), p.y(), 1e3 * sd(1, k), p.z(), 1e3 * sd(2, k), phi_true(0, k), phi_true(1, k),
                phi_true(2, k), 1e3 * (p - phi_true.col(k)).norm());
  }
  std::printf("  rms pixel error %.3f px, reduced chi-square %.2f, flagged samples:", fit.rms_pixel_error,
              fit.reduced_chi_square);
  for (int t : fit.outlier_samples) std::printf(" %d", t);
  std::printf(" (corrupted: 4 13 22)\n");

  bool ok = true;
  const double fit_error = (fit.links.phi - phi_true).colwise().norm().maxCoeff();
  if (!fit.converged() || fit_error > 0.005) {
    std::printf("FAIL: the fit did not recover phi to 5 mm (max error %.2f mm)\n", 1e3 * fit_error);
    ok = false;
  }
  for (int t : corrupted)
    if (std::find(fit.outlier_samples.begin(), fit.outlier_samples.end(), t) == fit.outlier_samples.end()) {
      std::printf("FAIL: corrupted sample %d was not flagged\n", t);
      ok = false;
    }

  // Save and reload the extended body schema; plan with the loaded one.
  const std::string path = "fit_and_place_links.txt";
  io::saveVirtualLinks(path, fit.links);
  const schema::VirtualLinks links = io::loadVirtualLinks(path);
  std::printf("  saved and reloaded %s\n", path.c_str());

  // Placing: a goal image's keypoints, generated at a random reachable configuration.
  const control::KeypointModel km(model, camera, links);
  Eigen::VectorXd q_goal = q_home;
  for (int i = 0; i < 7; ++i) q_goal[i] += 0.6 * offset(rng);
  const Eigen::Matrix3Xd goal = control::goalKeypointsAt(km, q_goal);
  control::PlacingOptions place_options;
  place_options.horizon = 10;
  const control::ActionResult plan = control::placeObject(km, q_home, goal, place_options);
  std::printf("\nplacing (T = %d, %s): %s after %d iterations, cost %.3g -> %.3g px^2\n", place_options.horizon,
              control::toString(place_options.planner), optim::toString(plan.status), plan.iterations,
              plan.initial_cost, plan.final_cost);
  const Eigen::Matrix3Xd& z_final = plan.predicted.keypoints.back();
  for (int k = 0; k < K; ++k)
    std::printf("  %-10s goal (%7.2f, %7.2f) px  predicted (%7.2f, %7.2f) px  error %.4f px\n", links.name(k).c_str(),
                goal(0, k), goal(1, k), z_final(0, k), z_final(1, k), plan.final_pixel_error[k]);
  if (!(plan.max_pixel_error < 0.5)) {
    std::printf("FAIL: the placing error %.3f px is not below 0.5 px\n", plan.max_pixel_error);
    ok = false;
  }
  std::printf("\n%s\n", ok ? "OK" : "FAILED");
  return ok ? EXIT_SUCCESS : EXIT_FAILURE;
}
