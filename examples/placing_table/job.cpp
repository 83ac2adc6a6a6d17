// placing_table: one job (see stages.hpp and the program's header comment).

#include <cstdio>

#include "kinegrad/dynamics/training.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {
namespace {

RigidTransform<double> graspOf(int i) {
  switch (i) {
    case 0: return scene::flangeGrasp(0.0, 0.0, 0.0);
    case 1: return scene::flangeGrasp(0.03, 0.5, 0.0);
    case 2: return scene::flangeGrasp(0.05, -0.4, 0.3);
    default: return scene::flangeGrasp(0.02, 1.2, -0.3);
  }
}

/// A method: its model and the detector whose keypoints the model uses.
struct Method {
  std::string key;
  perception::KeypointDetector* detector = nullptr;
  std::unique_ptr<PlacingModel> model;
};

}  // namespace

Json runJob(const JobSpec& job, const RunOptions& ro, const std::vector<PlacingTask>& tasks) {
  const Clock::time_point t_job = Clock::now();
  Json result;
  result["id"] = job.id();
  result["object"] = job.object;
  result["grasp"] = job.grasp;
  result["seed"] = job.seed;
  scene::GraspedObject object = scene::makeObject(job.object);
  object = object.regrasped(graspOf(job.grasp));
  const scene::Scene sc = scene::defaultIiwaScene(kImageSize, object);

  // Data and detectors.
  scene::CollectionOptions co;
  co.seed = static_cast<std::uint64_t>(job.seed);
  // The tasks put the object down to 0.5 cm above the table (placingTasks); the protocol's
  // default keeps every keypoint 5 cm above it, which would leave the goals' images outside
  // what the detectors are trained on.
  co.min_height_above_table = 0.005;
  const Dataset ds = scene::collectDataset(sc, co);
  auto train = [&](bool multimodal) {
    Json info;
    auto det = trainJobDetector(ds, sc, multimodal, static_cast<std::uint64_t>(job.seed) + 1, ro.detector_steps,
                                ro.detector_trainings, ro.detector_threads, info);
    std::printf("  %s: %s detector trained in %.0f s (%s)\n", job.id().c_str(), multimodal ? "multimodal" : "vision-only",
                info["seconds"].get<double>(), info["status"].get<std::string>().c_str());
    std::fflush(stdout);
    result["detectors"][multimodal ? "multimodal" : "vision_only"] = info;
    return det;
  };
  std::shared_ptr<perception::KeypointDetector> mm;
  if (!ro.multimodal_detector.empty() && job.object == "t" && job.grasp == 0) {
    mm = loadJobDetector(ro.multimodal_detector);
    result["detectors"]["multimodal"] = {{"file", ro.multimodal_detector}};
  } else {
    mm = train(true);
  }
  const std::shared_ptr<perception::KeypointDetector> vo = train(false);

  // Ours: the schema from the multimodal detections.
  const schema::KeypointDataset obs = detectFrames(*mm, framesOf(ds, 0, ds.numSequences()));
  std::vector<Method> methods(5);
  methods[0].key = kMethods[0];
  methods[0].detector = mm.get();
  methods[0].model = makeSchemaModel(sc, fitJobSchema(sc, obs, result["schema"]));

  // Baselines: the sine-motion transitions, 2 000 to train and 400 held out.
  std::vector<DetectedTransition> tr_mm, tr_vo;
  sineTransitions(sc, *mm, *vo, static_cast<std::uint64_t>(job.seed) + 100, 2400, tr_mm, tr_vo);
  KINEGRAD_CHECK(tr_mm.size() >= 2400, ValueError, "runJob: only ", tr_mm.size(),
                 " sine-motion transitions with the object in view (need 2400)");
  for (int m = 1; m < 5; ++m) {
    const bool multimodal = m >= 3, three_d = (m % 2) == 0;
    Method& me = methods[static_cast<size_t>(m)];
    me.key = kMethods[m];
    me.detector = multimodal ? mm.get() : vo.get();
    const std::vector<DetectedTransition>& all = multimodal ? tr_mm : tr_vo;
    const std::vector<DetectedTransition> train_set(all.begin(), all.begin() + 2000), held(all.begin() + 2000, all.end());
    Json& info = result["networks"][me.key];
    me.model = trainNetworkModel(sc, numKeypoints(*mm), three_d,
                                 static_cast<std::uint64_t>(job.seed) * 10 + static_cast<std::uint64_t>(m),
                                 ro.max_epochs, train_set, held, info);
    std::printf("  %s: network %s: %s (%.0f s)\n", job.id().c_str(), me.key.c_str(),
                info["message"].get<std::string>().c_str(), info["seconds"].get<double>());
    std::fflush(stdout);
  }

  // The schema's one-step NMSE on the multimodal held-out transitions (networks c's and d's), by
  // the networks' formula (dynamics::normalisedMse), so the networks' NMSE can be read against
  // that of a model of the right structure fitted to the same detector. Where a detection has no
  // depth its target is the clamp kMissingDepth, and the schema's predicted depth is set to the
  // clamp too (it cannot know that the detector missed).
  {
    const std::vector<DetectedTransition> held(tr_mm.begin() + 2000, tr_mm.end());
    const int nq = sc.robot.nq(), K = numKeypoints(*mm);
    for (int dims : {2, 3}) {
      const Eigen::Index rows = nq + K * dims, n = static_cast<Eigen::Index>(held.size());
      Eigen::MatrixXd S(rows, n), S_next(rows, n), pred(rows, n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const DetectedTransition& t = held[static_cast<size_t>(i)];
        const Eigen::Matrix3Xd h = methods[0].model->predict({t.theta, t.theta_next}, t.z, t.theta_next - t.theta)[0];
        S.col(i).head(nq) = t.theta;
        S_next.col(i).head(nq) = t.theta_next;
        pred.col(i).head(nq) = t.theta_next;
        for (int k = 0; k < K; ++k)
          for (int d = 0; d < dims; ++d) {
            const Eigen::Index row = nq + k * dims + d;
            S(row, i) = t.z(d, k);
            S_next(row, i) = t.z_next(d, k);
            pred(row, i) = (d == 2 && t.z_next(2, k) == kMissingDepth) ? kMissingDepth : h(d, k);
          }
      }
      const dynamics::NmseResult r = dynamics::normalisedMse(S, S_next, pred, nq);
      result["schema"][dims == 2 ? "held_out_nmse_2d" : "held_out_nmse_3d"] = {{"nmse", r.all},
                                                                              {"nmse_keypoints", r.keypoints}};
    }
    std::printf("  %s: the schema's held-out NMSE (networks c, d's transitions): 2-D %.3f, 3-D %.3f\n",
                job.id().c_str(), result["schema"]["held_out_nmse_2d"]["nmse"].get<double>(),
                result["schema"]["held_out_nmse_3d"]["nmse"].get<double>());
    std::fflush(stdout);
  }

  // The tasks.
  for (size_t ti = 0; ti < tasks.size(); ++ti) {
    const PlacingTask& task = tasks[ti];
    const scene::RenderResult goal_img = scene::render(sc, task.goal), start_img = scene::render(sc, task.start);
    const Eigen::Matrix3Xd judge_goal = detectKeypoints(*mm, goal_img.rgb, goal_img.depth, task.goal);
    const Eigen::Matrix3Xd true_goal = toMatrix(goal_img.ground_truth.keypoints_uvd);
    Json tj;
    tj["name"] = task.name;
    // How well ours can represent the goal at all: the schema's keypoints at the goal
    // configuration against the detections on the goal image (a floor for its paper's metric).
    tj["ours_model_at_goal_px"] =
        pixelRmse(methods[0].model->predict({task.goal, task.goal}, judge_goal, Eigen::MatrixXd::Zero(sc.robot.nq(), 1))[0],
                  judge_goal);
    Eigen::MatrixXd ours_executed_actions;
    for (Method& me : methods) {
      const Eigen::Matrix3Xd goal = detectKeypoints(*me.detector, goal_img.rgb, goal_img.depth, task.goal);
      const Eigen::Matrix3Xd z0 = detectKeypoints(*me.detector, start_img.rgb, start_img.depth, task.start);
      const Clock::time_point t0 = Clock::now();
      const PlanOutcome p = me.model->plan(task.start, z0, goal, static_cast<std::uint64_t>(job.seed) * 31 + ti);
      const double plan_seconds = secondsSince(t0);
      const std::vector<Eigen::VectorXd> executed = executeClamped(sc.robot, task.start, p.actions);
      const scene::RenderResult final_img = scene::render(sc, executed.back());
      const Eigen::Matrix3Xd judge_final = detectKeypoints(*mm, final_img.rgb, final_img.depth, executed.back());
      const Eigen::Matrix3Xd own_final = detectKeypoints(*me.detector, final_img.rgb, final_img.depth, executed.back());
      if (&me == &methods[0]) ours_executed_actions = p.actions;
      tj["methods"][me.key] = {{"paper_rmse", pixelRmse(judge_final, judge_goal)},
                               {"own_detector_rmse", pixelRmse(own_final, goal)},
                               {"truth_rmse", pixelRmse(toMatrix(final_img.ground_truth.keypoints_uvd), true_goal)},
                               {"predicted_max_px", p.predicted_max_px}, {"status", p.status},
                               {"restarts", p.restarts}, {"plan_seconds", plan_seconds}};
    }
    // Long-horizon prediction along ours' placing actions and along a random sequence.
    Rng rng(static_cast<std::uint64_t>(job.seed) * 97 + ti);
    Eigen::MatrixXd random_actions(sc.robot.nq(), kHorizon);
    for (Eigen::Index i = 0; i < random_actions.size(); ++i) random_actions.data()[i] = rng.uniform(-0.06, 0.06);
    const std::pair<const char*, const Eigen::MatrixXd*> sequences[2] = {{"placing", &ours_executed_actions},
                                                                        {"random", &random_actions}};
    for (const auto& [seq_name, U] : sequences) {
      const std::vector<Eigen::VectorXd> qs = executeClamped(sc.robot, task.start, *U);
      std::vector<scene::RenderResult> imgs;
      for (const auto& q : qs) imgs.push_back(scene::render(sc, q));
      Eigen::MatrixXd U_exec(sc.robot.nq(), kHorizon);  // the actions as executed (after clamping)
      for (int t = 0; t < kHorizon; ++t) U_exec.col(t) = qs[static_cast<size_t>(t) + 1] - qs[static_cast<size_t>(t)];
      for (Method& me : methods) {
        std::vector<Eigen::Matrix3Xd> detected;
        for (size_t t = 0; t < qs.size(); ++t) detected.push_back(detectKeypoints(*me.detector, imgs[t].rgb, imgs[t].depth, qs[t]));
        const std::vector<Eigen::Matrix3Xd> predicted = me.model->predict(qs, detected[0], U_exec);
        Json errs = Json::array();
        for (size_t t = 1; t < qs.size(); ++t) errs.push_back(pixelRmse(predicted[t - 1], detected[t]));
        tj["long_horizon"][seq_name][me.key] = errs;
      }
    }
    result["tasks"].push_back(tj);
  }
  result["seconds"] = secondsSince(t_job);
  return result;
}

}  // namespace kinegrad_examples::placing
