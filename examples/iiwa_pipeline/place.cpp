// iiwa_pipeline, step 5: goals, placing runs and their pictures (see stages.hpp).

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "iiwa_pipeline/stages.hpp"
#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/placing.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"

namespace kinegrad_examples::pipeline {

Eigen::VectorXd pickGoal(const scene::Scene& sc, const Eigen::VectorXd& home, std::uint64_t seed, int& attempts) {
  Rng rng(seed);
  Eigen::VectorXd lo, hi;
  control::detail::limitsWithMargin(sc.robot, 0.1, lo, hi);
  scene::CollectionOptions accept;
  accept.image_margin = 0.1 * sc.camera.width();
  const GroundTruth gt_home = scene::computeGroundTruth(sc, home);
  Data<double> data(sc.robot);
  for (attempts = 1; attempts <= 10000; ++attempts) {
    Eigen::VectorXd q = home;
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] = std::min(hi[i], std::max(lo[i], q[i] + rng.uniform(-0.6, 0.6)));
    forwardKinematics(sc.robot, data, q);
    const GroundTruth gt = scene::computeGroundTruth(sc, data);
    if (!scene::configurationAcceptable(sc, data, gt, accept)) continue;
    double moved = 0;
    for (size_t k = 0; k < gt.keypoints_uvd.size(); ++k)
      moved = std::max(moved, (gt.keypoints_uvd[k] - gt_home.keypoints_uvd[k]).head<2>().norm());
    if (moved < 0.15 * sc.camera.width()) continue;
    const scene::RenderResult r = scene::render(sc, data);
    const auto n = std::count(r.labels.pixels.begin(), r.labels.pixels.end(), scene::kLabelObject);
    if (double(n) < 0.01 * double(r.labels.pixels.size())) continue;
    return q;
  }
  KINEGRAD_THROW(ValueError, "pickGoal: no acceptable goal configuration after 10000 attempts");
}

PlacingRun place(const scene::Scene& sc, KeypointSource& source, const schema::VirtualLinks& links,
                 const Eigen::VectorXd& home, const Eigen::VectorXd& q_goal, std::uint64_t seed) {
  PlacingRun run;
  const Clock::time_point t0 = Clock::now();
  const scene::RenderResult goal_image = scene::render(sc, q_goal);
  run.goal = source.keypointsOf(goal_image, q_goal);
  const control::KeypointModel km(sc.robot, sc.camera, links);
  control::HorizonCost cost;  // the paper's: final-step pixel error
  cost.goal = run.goal;
  for (Eigen::Index k = 0; k < cost.goal.cols(); ++k)
    if (!std::isfinite(cost.goal(2, k))) cost.goal(2, k) = 0;  // depth is not costed
  auto ws = km.makeWorkspace();
  const int T = 10;
  control::PlanRestartOptions ro;
  ro.seed = seed;
  const control::ActionOptimizationOptions oo;
  const control::ActionResult plan = control::planWithRestarts(
      [&](const Eigen::MatrixXd* init) { return control::optimizeActions(km, ws, home, cost, T, oo, init); },
      sc.robot.nq(), T, ro, &run.restarts);
  run.predicted = plan.predicted.keypoints.back();
  run.status = plan.status;
  run.iterations = plan.iterations;
  run.max_pixel_error = plan.max_pixel_error;
  run.executed = executeClamped(sc.robot, home, plan.actions);
  const scene::RenderResult final_image = scene::render(sc, run.executed.back());
  run.final_kp = source.keypointsOf(final_image, run.executed.back());
  run.paper_rmse = pixelRmse(run.final_kp, run.goal);
  run.truth_rmse = pixelRmse(toMatrix(final_image.ground_truth.keypoints_uvd), toMatrix(goal_image.ground_truth.keypoints_uvd));
  run.seconds = secondsSince(t0);
  return run;
}

void printPlacing(const char* what, const PlacingRun& run) {
  std::printf("  %s: planner %s after %d iterations%s, predicted max error %.3f px; paper's metric (detections "
              "final vs goal) %.3f px RMSE, ground truth (object keypoints) %.3f px RMSE (%.2f s)\n",
              what, optim::toString(run.status), run.iterations,
              run.restarts ? (" + " + std::to_string(run.restarts) + " restart(s)").c_str() : "", run.max_pixel_error,
              run.paper_rmse, run.truth_rmse, run.seconds);
}

RgbImage annotated(const scene::Scene& sc64, const Eigen::VectorXd& q, const Eigen::Matrix3Xd* goal,
                   const Eigen::Matrix3Xd* achieved) {
  const scene::Scene big = scene::defaultIiwaScene(256, sc64.object);
  scene::RenderOptions ro;
  ro.supersample = 3;
  scene::RenderResult r = scene::render(big, q, ro);
  auto px = [](double u) { return (u + 0.5) * 4.0 - 0.5; };
  if (achieved)
    for (Eigen::Index k = 0; k < achieved->cols(); ++k)
      scene::drawBox(r.rgb, px((*achieved)(0, k)), px((*achieved)(1, k)), 9, kAchievedColour);
  if (goal)
    for (Eigen::Index k = 0; k < goal->cols(); ++k)
      scene::drawMarker(r.rgb, px((*goal)(0, k)), px((*goal)(1, k)), 6, kGoalColour);
  return std::move(r.rgb);
}

}  // namespace kinegrad_examples::pipeline
