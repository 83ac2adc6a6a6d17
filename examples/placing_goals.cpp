// Placing over a seeded set of reachable goals on the iiwa, for each planner:
// the fraction of goals reached within 0.1 px, whether the plan's `converged()`
// agreed with that truth, and the time per plan.
//
//   ./placing_goals [--goals N] [--radius R] [--seed S] [--tolerance PX]
//
// A goal is reachable by construction: its keypoints are those of a configuration
// θ_goal = clamp(θ_home + U(−R, R)^7, lower, upper) (per joint, within the joint limits;
// R = 0.5 rad by default) of the default scene (the paper's T-shaped object on the
// iiwa, docs/pipeline.md), drawn again if a keypoint would be behind the camera. Every
// planner starts at θ_home. The truth is computed independently of the planner's
// report: forward kinematics and projection at θ_0 + Σ u_t, keypoint RMSE against the goal.
// docs/control.md records the table.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/default_scene.hpp"

using namespace kinegrad;

namespace {

struct Planner {
  const char* name;
  control::PlacingOptions options;
};

double rmse(const Eigen::Matrix3Xd& z, const Eigen::Matrix3Xd& goal) {
  double sq = 0;
  for (Eigen::Index k = 0; k < z.cols(); ++k) sq += (z.col(k).head<2>() - goal.col(k).head<2>()).squaredNorm();
  return std::sqrt(sq / static_cast<double>(z.cols()));
}

[[noreturn]] void usage() {
  std::fprintf(stderr, "usage: placing_goals [--goals N] [--radius R] [--seed S] [--tolerance PX]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  int n_goals = 50;
  double radius = 0.5, tolerance = 0.1;
  unsigned seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage();
    const char* v = argv[++i];
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    if (end == v || *end != '\0' || !(x >= 0)) usage();
    if (a == "--goals") n_goals = static_cast<int>(x);
    else if (a == "--radius") radius = x;
    else if (a == "--seed") seed = static_cast<unsigned>(x);
    else if (a == "--tolerance") tolerance = x;
    else usage();
  }
  if (n_goals < 1) usage();

  const Model<double> model = robots::iiwa14();
  const auto truth = scene::makeTObject().keypointsInEe();
  schema::VirtualLinks links;
  links.parent_link = "iiwa_link_ee";
  links.phi.resize(3, static_cast<Eigen::Index>(truth.size()));
  for (size_t k = 0; k < truth.size(); ++k) links.phi.col(static_cast<Eigen::Index>(k)) = truth[k];
  const control::KeypointModel km(model, scene::defaultCamera(256), links);
  const Eigen::VectorXd home = scene::defaultIiwaConfiguration();
  const Eigen::VectorXd lo = model.lowerLimits(), hi = model.upperLimits();

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-radius, radius);
  std::vector<Eigen::Matrix3Xd> goals;
  while (static_cast<int>(goals.size()) < n_goals) {
    Eigen::VectorXd q = home;
    for (int i = 0; i < 7; ++i) q[i] = std::clamp(home[i] + offset(rng), lo[i], hi[i]);
    try {
      goals.push_back(control::goalKeypointsAt(km, q));
    } catch (const ValueError&) {  // a keypoint behind the camera: draw again
    }
  }

  std::vector<Planner> planners;
  auto add = [&](const char* name, control::PlacingPlanner p, optim::FirstOrderMethod m, int restarts) {
    Planner pl{name, {}};
    pl.options.planner = p;
    pl.options.optimization.method = m;
    pl.options.restarts.max_restarts = restarts;
    pl.options.tolerance_px = tolerance;
    planners.push_back(pl);
  };
  const auto gd = optim::FirstOrderMethod::GradientDescent, adam = optim::FirstOrderMethod::Adam;
  add("LM + restarts (default)", control::PlacingPlanner::LevenbergMarquardt, gd,
      control::PlacingOptions::defaultRestarts().max_restarts);
  add("LM, no restarts", control::PlacingPlanner::LevenbergMarquardt, gd, 0);
  // Gauss-Newton needs a full-rank Jacobian: the keypoints fix only the 6-DoF hand pose of the
  // 7-DoF arm, so a small action penalty (1e-4 px² per rad²) regularises the null space.
  add("Gauss-Newton (action weight 1e-4) + restarts", control::PlacingPlanner::GaussNewton, gd,
      control::PlacingOptions::defaultRestarts().max_restarts);
  planners.back().options.action_weight = 1e-4;
  add("GD from u = 0 (paper)", control::PlacingPlanner::FirstOrder, gd, 0);
  add("GD + restarts", control::PlacingPlanner::FirstOrder, gd, control::PlacingOptions::defaultRestarts().max_restarts);
  add("Adam from u = 0", control::PlacingPlanner::FirstOrder, adam, 0);

  std::printf("placing_goals: %d goals, radius %.2f rad, seed %u, tolerance %.3g px (keypoint RMSE)\n\n", n_goals,
              radius, seed, tolerance);
  std::printf("| planner | within %.3g px | `converged` agrees | median RMSE [px] | worst RMSE [px] | ms per plan |\n",
              tolerance);
  std::printf("|---|---|---|---|---|---|\n");
  auto ws = km.makeWorkspace();
  bool default_ok = true;
  for (size_t p = 0; p < planners.size(); ++p) {
    int within = 0, agree = 0;
    std::vector<double> errors;
    double seconds = 0;
    for (const Eigen::Matrix3Xd& goal : goals) {
      const auto t0 = std::chrono::steady_clock::now();
      const control::ActionResult plan = control::placeObject(km, home, goal, planners[p].options);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const Eigen::VectorXd theta_T = home + plan.actions.rowwise().sum();
      bool in_front = true;
      const Eigen::Matrix3Xd z = km.keypoints(ws, theta_T, nullptr, &in_front);
      const double e = in_front ? rmse(z, goal) : std::numeric_limits<double>::infinity();
      const bool reached = e <= tolerance;
      within += reached;
      agree += reached == plan.converged();
      errors.push_back(e);
    }
    std::sort(errors.begin(), errors.end());
    std::printf("| %s | %d/%d (%.0f %%) | %d/%d | %.2g | %.3g | %.1f |\n", planners[p].name, within, n_goals,
                100.0 * within / n_goals, agree, n_goals, errors[errors.size() / 2], errors.back(),
                1e3 * seconds / n_goals);
    if (p == 0) default_ok = within >= 0.98 * n_goals && agree == n_goals;
  }
  std::printf("\n%s\n", default_ok ? "OK: the default planner reached >= 98 % and its status agreed on every goal"
                                   : "FAILED: the default planner reached < 98 % or its status disagreed");
  return default_ok ? EXIT_SUCCESS : EXIT_FAILURE;
}
