// The paper's placing comparison (arXiv 2011.03882, Table I and the long-horizon
// prediction figure): three placing tasks that put the held object on the table,
// solved by the learned extended body schema ("ours") and by the four neural-network
// dynamics baselines
//   a: 2-D (u, v) keypoints of the vision-only detector     b: 3-D (u, v, depth), vision-only
//   c: 2-D keypoints of the multimodal detector              d: 3-D, multimodal
// all planned with the same T = 10 gradient-based optimiser (control::optimizeActionSequence
// with the same restarts), so the only difference between the methods is the model.
//
//   placing_table tasks --out DIR                     draw the three tasks (DIR/placing_tasks.png)
//   placing_table run --out DIR [--shard i/N] [--full] [--seeds N] [--objects t,mug,box]
//                 [--grasps N] [--detector-steps N] [--max-epochs N] [--multimodal-detector FILE]
//   placing_table summarise --out DIR                 DIR/placing_table.md, DIR/long_horizon.png
//
// A job is (object, grasp, seed): collect the protocol's data with that object and grasp,
// train the multimodal and the vision-only detector, fit the schema on the multimodal
// detections, train the four networks on the 2 000 sine-motion transitions (keypoints
// detected on rendered frames) until their held-out NMSE < 0.1, and run the three tasks
// with every method. `run` executes every N-th job of the sweep (--shard i/N) and writes one
// result file per job, DIR/jobs/<id>.json, atomically; `summarise` reads whatever result
// files exist. Default sweep: the T object, grasp 0, seed 0 (one job); --full: the three
// objects x 4 grasps x 5 seeds (60 jobs).
//
// Metrics, per task and method, at 64×64 (the detectors' input):
//  - the paper's: RMSE in pixels between the keypoints detected on the final image and on
//    the goal image, by one judge for all methods (the multimodal detector of the job);
//  - the ground truth: RMSE between the object's true keypoints at the final and at the goal
//    configuration.
// Long-horizon prediction: per model, the pixel error between its predicted keypoints and
// its own detector's keypoints on the frames actually reached, at every step, along the
// executed placing actions of "ours" and along a seeded random action sequence.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/control/placing.hpp"
#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/dynamics/planning.hpp"
#include "kinegrad/dynamics/training.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/schema/regression.hpp"
#include "pipeline_support.hpp"

using namespace kinegrad;
using namespace kinegrad_examples;
using Json = nlohmann::ordered_json;

namespace {

constexpr int kImageSize = 64;
constexpr int kHorizon = 10;
const char* kMethods[] = {"ours", "a", "b", "c", "d"};
const char* kMethodNames[] = {"ours (schema)", "a: NN, 2-D vision-only", "b: NN, 3-D vision-only",
                              "c: NN, 2-D multimodal", "d: NN, 3-D multimodal"};
const double kPaperOurs[] = {4.85, 2.04, 2.06};  // the paper's simulation figures for ours (px)

// ---------------------------------------------------------------------------------------------
// The three tasks.

struct PlacingTask {
  std::string name;
  Eigen::VectorXd start, goal;
  double displacement_px = 0;  // largest keypoint motion start -> goal (64×64)
  double goal_height = 0;      // lowest object keypoint above the table at the goal (m)
};

/// Lowest object keypoint above the table, or -inf when a link origin beyond the first two is below 2 cm.
double heightAboveTable(const scene::Scene& sc, const Data<double>& data, const GroundTruth& gt) {
  for (int li = 2; li < sc.robot.numLinks(); ++li)
    if (data.world_T_link[static_cast<size_t>(li)].t.z() < sc.table.height + 0.02)
      return -std::numeric_limits<double>::infinity();
  double h = std::numeric_limits<double>::infinity();
  for (const auto& k : gt.keypoints_world) h = std::min(h, k.z() - sc.table.height);
  return h;
}

/// Seeded search for the three tasks on the default scene. Goal: the object put down on the table
/// (its lowest keypoint 0.5–8 cm above it, every link origin beyond the base at least 2 cm above it,
/// the keypoints at least 4 px inside the 64×64 image and the object covering >= 1 % of it), drawn
/// uniformly within the joint limits less 0.1 rad. Start: the goal perturbed by up to ±0.5 rad per
/// joint with the object lifted (lowest keypoint >= 12 cm) and in view, such that the largest keypoint
/// motion start -> goal is in [6, 12), [12, 20), [20, 32) px: increasing difficulty.
std::vector<PlacingTask> placingTasks() {
  const scene::Scene sc = scene::defaultIiwaScene(kImageSize);
  Eigen::VectorXd lo, hi;
  control::detail::limitsWithMargin(sc.robot, 0.1, lo, hi);
  const double bands[3][2] = {{6, 12}, {12, 20}, {20, 32}};
  const char* names[3] = {"task 1 (near)", "task 2 (middle)", "task 3 (far)"};
  std::vector<PlacingTask> tasks;
  Data<double> data(sc.robot);
  scene::CollectionOptions view;
  view.image_margin = 4;
  view.min_height_above_table = 0.0;
  for (int i = 0; i < 3; ++i) {
    Rng rng(1000 + static_cast<std::uint64_t>(i));
    bool found = false;
    for (int attempt = 0; attempt < 200000 && !found; ++attempt) {
      Eigen::VectorXd goal(sc.robot.nq());
      for (Eigen::Index j = 0; j < goal.size(); ++j) goal[j] = rng.uniform(lo[j], hi[j]);
      forwardKinematics(sc.robot, data, goal);
      const GroundTruth gg = scene::computeGroundTruth(sc, data);
      if (!scene::configurationAcceptable(sc, data, gg, view)) continue;
      const double h = heightAboveTable(sc, data, gg);
      if (h < 0.005 || h > 0.08) continue;
      const scene::RenderResult r = scene::render(sc, data);
      if (std::count(r.labels.pixels.begin(), r.labels.pixels.end(), scene::kLabelObject) <
          0.01 * double(r.labels.pixels.size()))
        continue;
      for (int g = 0; g < 300 && !found; ++g) {
        Eigen::VectorXd start = goal;
        for (Eigen::Index j = 0; j < start.size(); ++j) start[j] = std::clamp(goal[j] + rng.uniform(-0.5, 0.5), lo[j], hi[j]);
        forwardKinematics(sc.robot, data, start);
        const GroundTruth gs = scene::computeGroundTruth(sc, data);
        if (!scene::configurationAcceptable(sc, data, gs, view) || heightAboveTable(sc, data, gs) < 0.12) continue;
        double moved = 0;
        for (size_t k = 0; k < gg.keypoints_uvd.size(); ++k)
          moved = std::max(moved, (gg.keypoints_uvd[k] - gs.keypoints_uvd[k]).head<2>().norm());
        if (moved < bands[i][0] || moved >= bands[i][1]) continue;
        tasks.push_back({names[i], start, goal, moved, h});
        found = true;
      }
    }
    KINEGRAD_CHECK(found, ValueError, "placingTasks: no configuration pair found for ", names[i]);
  }
  return tasks;
}

RgbImage annotatedRender(const scene::Scene& sc64, const Eigen::VectorXd& q, const Eigen::Matrix3Xd* goal) {
  const scene::Scene big = scene::defaultIiwaScene(256, sc64.object);
  scene::RenderOptions ro;
  ro.supersample = 3;
  scene::RenderResult r = scene::render(big, q, ro);
  for (const auto& k : r.ground_truth.keypoints_uvd) scene::drawBox(r.rgb, k.x(), k.y(), 7, {0, 255, 255});
  if (goal)
    for (Eigen::Index k = 0; k < goal->cols(); ++k)
      scene::drawMarker(r.rgb, (*goal)(0, k) * 4.0 + 1.5, (*goal)(1, k) * 4.0 + 1.5, 6, {255, 230, 0});
  return std::move(r.rgb);
}

int drawTasks(const std::string& out) {
  std::filesystem::create_directories(out);
  const std::vector<PlacingTask> tasks = placingTasks();
  const scene::Scene sc = scene::defaultIiwaScene(kImageSize);
  std::vector<RgbImage> tiles;
  for (const PlacingTask& t : tasks) {
    const Eigen::Matrix3Xd goal = toMatrix(scene::computeGroundTruth(sc, t.goal).keypoints_uvd);
    tiles.push_back(annotatedRender(sc, t.start, &goal));
    tiles.push_back(annotatedRender(sc, t.goal, nullptr));
    std::printf("%s: keypoints move up to %.1f px (64x64); the object's lowest keypoint ends %.1f cm above the table\n"
                "  start (", t.name.c_str(), t.displacement_px, 100 * t.goal_height);
    for (Eigen::Index j = 0; j < t.start.size(); ++j) std::printf("%s%.3f", j ? ", " : "", t.start[j]);
    std::printf(")\n  goal  (");
    for (Eigen::Index j = 0; j < t.goal.size(); ++j) std::printf("%s%.3f", j ? ", " : "", t.goal[j]);
    std::printf(")\n");
  }
  io::writePng(out + "/placing_tasks.png", scene::contactSheet(tiles, 2, 4));
  std::printf("wrote %s/placing_tasks.png (rows: tasks 1-3; left: start with the goal keypoints (yellow +) and "
              "the true keypoints (cyan), right: goal)\n", out.c_str());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// One job.

struct JobSpec {
  std::string object;
  int grasp = 0;
  int seed = 0;
  std::string id() const { return object + "_g" + std::to_string(grasp) + "_s" + std::to_string(seed); }
};

RigidTransform<double> graspOf(int i) {
  switch (i) {
    case 0: return scene::flangeGrasp(0.0, 0.0, 0.0);
    case 1: return scene::flangeGrasp(0.03, 0.5, 0.0);
    case 2: return scene::flangeGrasp(0.05, -0.4, 0.3);
    default: return scene::flangeGrasp(0.02, 1.2, -0.3);
  }
}

struct RunOptions {
  std::string out;
  int shard = 0, shards = 1;
  bool full = false;
  int seeds = 1;
  std::vector<std::string> objects{"t"};
  int grasps = 1;
  int detector_steps = 0;
  int max_epochs = 1500;
  std::string multimodal_detector;  ///< load this multimodal detector instead of training one (object t, grasp 0 only)
};

/// A method's model: the schema, or a network with its detector.
struct Method {
  std::string key;
  perception::KeypointDetector* detector = nullptr;  // whose keypoints the model uses
  std::unique_ptr<dynamics::NetworkDynamics> net;    // null for ours
};

/// Sine-motion transitions with the keypoints of two detectors on rendered frames; transitions
/// whose two frames keep the object in view and above the table (the protocol's acceptance) and
/// whose keypoints all have valid depth in both detectors.
void sineTransitions(const scene::Scene& sc, perception::KeypointDetector& mm, perception::KeypointDetector& vo,
                     std::uint64_t seed, int wanted, dynamics::KeypointTransitions& out_mm,
                     dynamics::KeypointTransitions& out_vo) {
  scene::SineMotionOptions so;
  so.num_transitions = 12 * wanted;
  so.seed = seed;
  const std::vector<Transition> all = scene::sineMotionDataset(sc.robot, so);
  scene::CollectionOptions accept;
  accept.min_height_above_table = 0.02;
  Data<double> data(sc.robot);
  auto ok = [&](const Eigen::VectorXd& q) {
    forwardKinematics(sc.robot, data, q);
    return scene::configurationAcceptable(sc, data, scene::computeGroundTruth(sc, data), accept);
  };
  std::vector<const Transition*> kept;
  for (const auto& t : all)
    if (static_cast<int>(kept.size()) < 2 * wanted && ok(t.theta) && ok(t.theta_next)) kept.push_back(&t);
  std::vector<Sample> frames;
  frames.reserve(2 * kept.size());
  for (const auto* t : kept)
    for (const Eigen::VectorXd* q : {&t->theta, &t->theta_next}) {
      Sample s;
      s.q = *q;
      scene::RenderResult r = scene::render(sc, *q);
      s.rgb = std::move(r.rgb);
      s.depth = std::move(r.depth);
      frames.push_back(std::move(s));
    }
  std::vector<const Sample*> ptrs;
  for (const auto& f : frames) ptrs.push_back(&f);
  const schema::KeypointDataset dm = detectFrames(mm, ptrs), dv = detectFrames(vo, ptrs);
  auto valid = [](const schema::KeypointSample& s) {
    for (int k = 0; k < s.z.cols(); ++k)
      if (!s.isVisible(k)) return false;
    return true;
  };
  for (size_t i = 0; i < kept.size() && static_cast<int>(out_mm.size()) < wanted; ++i) {
    const auto &a = dm[2 * i], &b = dm[2 * i + 1], &c = dv[2 * i], &d = dv[2 * i + 1];
    if (!valid(a) || !valid(b) || !valid(c) || !valid(d)) continue;
    out_mm.push_back({kept[i]->theta, kept[i]->u, kept[i]->theta_next, a.z, b.z});
    out_vo.push_back({kept[i]->theta, kept[i]->u, kept[i]->theta_next, c.z, d.z});
  }
}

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
  const Dataset ds = scene::collectDataset(sc, co);
  auto train = [&](bool multimodal) {
    perception::TrainDetectorOptions to;
    to.multimodal = multimodal;
    to.seed = static_cast<std::uint64_t>(job.seed) + 1;
    if (ro.detector_steps > 0) to.steps = ro.detector_steps;
    perception::TrainDetectorResult tr = perception::trainDetector(ds, to, &sc.robot);
    std::printf("  %s: %s detector trained in %.0f s (%s)\n", job.id().c_str(), multimodal ? "multimodal" : "vision-only",
                tr.seconds, optim::toString(tr.status));
    std::fflush(stdout);
    result["detectors"][multimodal ? "multimodal" : "vision_only"] = {
        {"seconds", tr.seconds}, {"status", optim::toString(tr.status)}, {"steps", to.steps}};
    return std::make_unique<perception::KeypointDetector>(std::move(tr.detector));
  };
  std::unique_ptr<perception::KeypointDetector> mm;
  if (!ro.multimodal_detector.empty() && job.object == "t" && job.grasp == 0) {
    mm = std::make_unique<perception::KeypointDetector>(io::loadDetector(ro.multimodal_detector));
    result["detectors"]["multimodal"] = {{"file", ro.multimodal_detector}};
  } else {
    mm = train(true);
  }
  std::unique_ptr<perception::KeypointDetector> vo = train(false);

  // Ours: the schema from the multimodal detections.
  const schema::KeypointDataset obs = detectFrames(*mm, framesOf(ds, 0, ds.numSequences()));
  schema::RegressionOptions fo;
  fo.parent_link = sc.eeLinkName();
  fo.sigma = Eigen::Vector3d(1.0, 1.0, 0.02);
  fo.loss = optim::RobustLoss::cauchy(3.0);
  const schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, sc.camera, obs, fo);
  result["schema"] = {{"status", optim::toString(fit.status)}, {"rms_pixel_error", fit.rms_pixel_error}};
  const control::KeypointModel km(sc.robot, sc.camera, fit.links);

  // Baselines: the sine-motion transitions, 2 000 to train and 400 held out.
  dynamics::KeypointTransitions tr_mm, tr_vo;
  sineTransitions(sc, *mm, *vo, static_cast<std::uint64_t>(job.seed) + 100, 2400, tr_mm, tr_vo);
  KINEGRAD_CHECK(tr_mm.size() >= 2400, ValueError, "runJob: only ", tr_mm.size(),
                 " sine-motion transitions with the object in view and valid detections (need 2400)");
  std::vector<Method> methods(5);
  methods[0].key = "ours";
  methods[0].detector = mm.get();
  for (int m = 1; m < 5; ++m) {
    const bool multimodal = m >= 3, three_d = (m % 2) == 0;
    Method& me = methods[static_cast<size_t>(m)];
    me.key = kMethods[m];
    me.detector = multimodal ? mm.get() : vo.get();
    const dynamics::KeypointTransitions& all = multimodal ? tr_mm : tr_vo;
    const dynamics::KeypointTransitions train_set(all.begin(), all.begin() + 2000), held(all.begin() + 2000, all.end());
    dynamics::NetworkDynamicsOptions no;
    no.keypoint_dims = three_d ? 3 : 2;
    no.seed = static_cast<std::uint64_t>(job.seed) * 10 + static_cast<std::uint64_t>(m);
    me.net = std::make_unique<dynamics::NetworkDynamics>(sc.robot.nq(), mm->numKeypoints(), no);
    dynamics::NetworkTrainingOptions to;
    to.max_epochs = ro.max_epochs;
    to.seed = no.seed;
    const dynamics::NetworkTrainingResult r = dynamics::trainNetworkDynamics(*me.net, train_set, held, to);
    std::printf("  %s: network %s: %s (%.0f s)\n", job.id().c_str(), me.key.c_str(), r.message.c_str(), r.seconds);
    std::fflush(stdout);
    Json curve = Json::array();
    for (const auto& p : r.curve) curve.push_back({p.epoch, p.train_loss, p.held_out.all, p.held_out.keypoints});
    result["networks"][me.key] = {{"status", optim::toString(r.status)}, {"message", r.message},
                                  {"nmse", r.final_nmse.all}, {"nmse_keypoints", r.final_nmse.keypoints},
                                  {"epochs", r.epochs}, {"seconds", r.seconds}, {"curve", curve}};
  }

  // The tasks.
  Eigen::VectorXd lo, hi;
  control::detail::limitsWithMargin(sc.robot, 0.0, lo, hi);
  const control::ActionOptimizationOptions oo;  // the one optimiser, for every model
  for (size_t ti = 0; ti < tasks.size(); ++ti) {
    const PlacingTask& task = tasks[ti];
    const scene::RenderResult goal_img = scene::render(sc, task.goal), start_img = scene::render(sc, task.start);
    const Eigen::Matrix3Xd judge_goal = keypointSample(task.goal, mm->detect(goal_img.rgb, goal_img.depth)).z;
    const Eigen::Matrix3Xd true_goal = toMatrix(goal_img.ground_truth.keypoints_uvd);
    Json tj;
    tj["name"] = task.name;
    Eigen::MatrixXd ours_executed_actions;
    for (size_t mi = 0; mi < methods.size(); ++mi) {
      Method& me = methods[mi];
      const Eigen::Matrix3Xd goal = keypointSample(task.goal, me.detector->detect(goal_img.rgb, goal_img.depth)).z;
      control::HorizonCost cost;
      cost.goal = goal;
      const bool three_d = me.net && me.net->keypointDims() == 3;
      for (Eigen::Index k = 0; k < cost.goal.cols(); ++k)
        if (!std::isfinite(cost.goal(2, k)) || !three_d) cost.goal(2, k) = 0;
      control::PlanRestartOptions pr;
      pr.seed = static_cast<std::uint64_t>(job.seed) * 31 + ti;
      int restarts = 0;
      Eigen::MatrixXd actions;
      double predicted = 0;
      std::string status;
      const Clock::time_point t0 = Clock::now();
      if (!me.net) {
        auto ws = km.makeWorkspace();
        const control::ActionResult p = control::planWithRestarts(
            [&](const Eigen::MatrixXd* init) {
              return control::optimizeActions(km, ws, task.start, cost, kHorizon, oo, init);
            },
            sc.robot.nq(), kHorizon, pr, &restarts);
        actions = p.actions;
        predicted = p.max_pixel_error;
        status = optim::toString(p.status);
      } else {
        const Eigen::Matrix3Xd z0 = keypointSample(task.start, me.detector->detect(start_img.rgb, start_img.depth)).z;
        const dynamics::NetworkActionResult p = control::planWithRestarts(
            [&](const Eigen::MatrixXd* init) {
              return dynamics::planWithNetwork(*me.net, task.start, z0, lo, hi, cost, kHorizon, oo, init);
            },
            sc.robot.nq(), kHorizon, pr, &restarts);
        actions = p.actions;
        predicted = p.max_pixel_error;
        status = optim::toString(p.status);
      }
      const double plan_seconds = secondsSince(t0);
      const std::vector<Eigen::VectorXd> executed = executeClamped(sc.robot, task.start, actions);
      const scene::RenderResult final_img = scene::render(sc, executed.back());
      const Eigen::Matrix3Xd judge_final = keypointSample(executed.back(), mm->detect(final_img.rgb, final_img.depth)).z;
      const Eigen::Matrix3Xd own_final =
          keypointSample(executed.back(), me.detector->detect(final_img.rgb, final_img.depth)).z;
      if (!me.net) ours_executed_actions = actions;
      tj["methods"][me.key] = {{"paper_rmse", pixelRmse(judge_final, judge_goal)},
                               {"own_detector_rmse", pixelRmse(own_final, goal)},
                               {"truth_rmse", pixelRmse(toMatrix(final_img.ground_truth.keypoints_uvd), true_goal)},
                               {"predicted_max_px", predicted}, {"status", status}, {"restarts", restarts},
                               {"plan_seconds", plan_seconds}};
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
        for (size_t t = 0; t < qs.size(); ++t)
          detected.push_back(keypointSample(qs[t], me.detector->detect(imgs[t].rgb, imgs[t].depth)).z);
        Json errs = Json::array();
        if (!me.net) {
          auto ws = km.makeWorkspace();
          for (size_t t = 1; t < qs.size(); ++t) errs.push_back(pixelRmse(km.keypoints(ws, qs[t]), detected[t]));
        } else {
          auto ws = me.net->makeWorkspace();
          const dynamics::NetworkRollout r =
              dynamics::rolloutNetwork(*me.net, ws, me.net->state(qs[0], detected[0]), U_exec);
          for (size_t t = 1; t < qs.size(); ++t) errs.push_back(pixelRmse(r.keypoints[t], detected[t]));
        }
        tj["long_horizon"][seq_name][me.key] = errs;
      }
    }
    result["tasks"].push_back(tj);
  }
  result["seconds"] = secondsSince(t_job);
  return result;
}

std::vector<JobSpec> sweep(const RunOptions& ro) {
  std::vector<JobSpec> jobs;
  const std::vector<std::string> objects = ro.full ? std::vector<std::string>{"t", "mug", "box"} : ro.objects;
  const int grasps = ro.full ? 4 : ro.grasps, seeds = ro.full ? 5 : ro.seeds;
  for (int s = 0; s < seeds; ++s)
    for (const auto& o : objects)
      for (int g = 0; g < grasps; ++g) jobs.push_back({o, g, s});
  return jobs;
}

int run(const RunOptions& ro) {
  std::filesystem::create_directories(ro.out + "/jobs");
  const std::vector<PlacingTask> tasks = placingTasks();
  const std::vector<JobSpec> jobs = sweep(ro);
  int done = 0;
  for (size_t i = static_cast<size_t>(ro.shard); i < jobs.size(); i += static_cast<size_t>(ro.shards)) {
    const std::string path = ro.out + "/jobs/" + jobs[i].id() + ".json";
    if (std::filesystem::exists(path)) {
      std::printf("%s: exists, skipped\n", jobs[i].id().c_str());
      continue;
    }
    std::printf("%s: job %zu of %zu (shard %d/%d)\n", jobs[i].id().c_str(), i + 1, jobs.size(), ro.shard, ro.shards);
    std::fflush(stdout);
    const Json r = runJob(jobs[i], ro, tasks);
    kinegrad::detail::writeFileAtomic(path, r.dump(1) + "\n", "placing_table");
    std::printf("%s: done in %.0f s -> %s\n", jobs[i].id().c_str(), r["seconds"].get<double>(), path.c_str());
    ++done;
  }
  std::printf("shard %d/%d: %d job(s) run\n", ro.shard, ro.shards, done);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Summary.

struct Stat {
  std::vector<double> v;
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? std::nan("") : s / double(v.size());
  }
  double sd() const {
    if (v.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / double(v.size() - 1));
  }
};

int summarise(const std::string& out) {
  std::vector<Json> results;
  if (std::filesystem::exists(out + "/jobs"))
    for (const auto& e : std::filesystem::directory_iterator(out + "/jobs"))
      if (e.path().extension() == ".json") {
        std::ifstream f(e.path());
        try {
          results.push_back(Json::parse(f));
        } catch (const std::exception& ex) {
          std::fprintf(stderr, "summarise: skipping %s: %s\n", e.path().c_str(), ex.what());
        }
      }
  if (results.empty()) {
    std::fprintf(stderr, "summarise: no result files in %s/jobs\n", out.c_str());
    return 1;
  }
  std::map<std::string, Stat> paper, truth, own, nmse, epochs;
  std::map<std::string, std::vector<Stat>> lh_place, lh_random;
  int ntasks = 0;
  for (const Json& r : results) {
    for (const auto& [key, n] : r["networks"].items()) {
      nmse[key].v.push_back(n["nmse"].get<double>());
      epochs[key].v.push_back(n["epochs"].get<double>());
    }
    int ti = 0;
    for (const Json& t : r["tasks"]) {
      for (const char* m : kMethods) {
        const std::string k = std::to_string(ti) + "/" + m;
        paper[k].v.push_back(t["methods"][m]["paper_rmse"].get<double>());
        truth[k].v.push_back(t["methods"][m]["truth_rmse"].get<double>());
        own[k].v.push_back(t["methods"][m]["own_detector_rmse"].get<double>());
        for (int which = 0; which < 2; ++which) {
          const Json& e = t["long_horizon"][which ? "random" : "placing"][m];
          auto& st = (which ? lh_random : lh_place)[m];
          st.resize(e.size());
          for (size_t s = 0; s < e.size(); ++s) st[s].v.push_back(e[s].get<double>());
        }
      }
      ++ti;
    }
    ntasks = std::max(ntasks, ti);
  }
  auto cell = [](const Stat& s) {
    char b[64];
    std::snprintf(b, sizeof b, "%.2f (%.2f)", s.mean(), s.sd());
    return std::string(b);
  };
  std::string md = "# Placing table (" + std::to_string(results.size()) + " job(s))\n\n";
  md += "Mean (sd) over jobs of the RMSE in pixels at 64x64. Paper's metric: keypoints detected (by the job's "
        "multimodal detector) on the final image against those on the goal image; ground truth: the object's true "
        "keypoints at the final against the goal configuration.\n\n";
  md += "| method | metric |";
  for (int t = 0; t < ntasks; ++t) md += " task " + std::to_string(t + 1) + " |";
  md += "\n|---|---|";
  for (int t = 0; t < ntasks; ++t) md += "---|";
  md += "\n";
  for (int m = 0; m < 5; ++m) {
    for (int which = 0; which < 3; ++which) {
      const char* metric = which == 0 ? "paper's" : which == 1 ? "ground truth" : "own detector";
      md += std::string("| ") + (which == 0 ? kMethodNames[m] : "") + " | " + metric + " |";
      for (int t = 0; t < ntasks; ++t) {
        const std::string k = std::to_string(t) + "/" + kMethods[m];
        md += " " + cell((which == 0 ? paper : which == 1 ? truth : own)[k]) + " |";
      }
      md += "\n";
    }
  }
  md += "| paper (simulation), ours | paper's |";
  for (int t = 0; t < ntasks && t < 3; ++t) md += " " + std::to_string(kPaperOurs[t]).substr(0, 4) + " |";
  md += "\n\nNetwork baselines, held-out NMSE at the end of training (mean over jobs) and epochs:";
  for (const auto& [k, s] : nmse) {
    char b[96];
    std::snprintf(b, sizeof b, " %s %.3f (%.0f epochs);", k.c_str(), s.mean(), epochs[k].mean());
    md += b;
  }
  md += "\n";
  kinegrad::detail::writeFileAtomic(out + "/placing_table.md", md, "placing_table summarise");
  std::printf("%s", md.c_str());

  // Long-horizon plot (gnuplot: scripts/install_deps.sh --experiments).
  {
    std::ofstream dat(out + "/long_horizon.dat");
    for (int which = 0; which < 2; ++which) {
      dat << "# " << (which ? "random" : "placing") << ": step then mean error per method (ours a b c d)\n";
      auto& lh = which ? lh_random : lh_place;
      for (size_t s = 0; s < lh["ours"].size(); ++s) {
        dat << s + 1;
        for (const char* m : kMethods) dat << " " << (s < lh[m].size() ? lh[m][s].mean() : std::nan(""));
        dat << "\n";
      }
      dat << "\n\n";
    }
  }
  const std::string gp = out + "/long_horizon.gp";
  {
    std::ofstream g(gp);
    g << "set terminal pngcairo size 1200,480 font 'sans,11'\nset output '" << out << "/long_horizon.png'\n"
      << "set multiplot layout 1,2\nset grid\nset logscale y\nset xlabel 'horizon step t'\n"
      << "set ylabel 'prediction error (RMSE px at 64x64, vs own detections)'\nset key top left\n";
    for (int which = 0; which < 2; ++which) {
      g << "set title '" << (which ? "along a random action sequence" : "along the executed placing actions") << "'\n";
      g << "plot ";
      for (int m = 0; m < 5; ++m)
        g << (m ? ", " : "") << "'" << out << "/long_horizon.dat' index " << which << " using 1:" << m + 2
          << " with linespoints lw 2 title '" << kMethodNames[m] << "'";
      g << "\n";
    }
    g << "unset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + gp + "' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "summarise: gnuplot failed or is missing (scripts/install_deps.sh --experiments); the data "
                         "is in %s/long_horizon.dat\n", out.c_str());
  else
    std::printf("wrote %s/placing_table.md and %s/long_horizon.png\n", out.c_str(), out.c_str());
  return 0;
}

[[noreturn]] void usage() {
  std::fprintf(stderr,
               "usage: placing_table tasks --out DIR\n"
               "       placing_table run --out DIR [--shard i/N] [--full] [--seeds N] [--objects t,mug,box] "
               "[--grasps N] [--detector-steps N] [--max-epochs N] [--multimodal-detector FILE]\n"
               "       placing_table summarise --out DIR\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) usage();
  const std::string cmd = argv[1];
  RunOptions ro;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage();
      return argv[++i];
    };
    if (a == "--out") {
      ro.out = value();
    } else if (a == "--shard") {
      const std::string v = value();
      if (std::sscanf(v.c_str(), "%d/%d", &ro.shard, &ro.shards) != 2 || ro.shards < 1 || ro.shard < 0 ||
          ro.shard >= ro.shards) {
        std::fprintf(stderr, "placing_table: --shard: expected i/N with 0 <= i < N, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--full") {
      ro.full = true;
    } else if (a == "--seeds") {
      ro.seeds = std::max(1, std::atoi(value().c_str()));
    } else if (a == "--grasps") {
      ro.grasps = std::clamp(std::atoi(value().c_str()), 1, 4);
    } else if (a == "--objects") {
      ro.objects.clear();
      std::string v = value();
      for (size_t s = 0, c; s <= v.size(); s = c + 1) {
        c = v.find(',', s);
        if (c == std::string::npos) c = v.size();
        ro.objects.push_back(v.substr(s, c - s));
      }
    } else if (a == "--detector-steps") {
      ro.detector_steps = std::atoi(value().c_str());
    } else if (a == "--multimodal-detector") {
      ro.multimodal_detector = value();
    } else if (a == "--max-epochs") {
      ro.max_epochs = std::max(1, std::atoi(value().c_str()));
    } else {
      usage();
    }
  }
  if (ro.out.empty()) usage();
  Eigen::setNbThreads(1);
  try {
    if (cmd == "tasks") return drawTasks(ro.out);
    if (cmd == "run") return run(ro);
    if (cmd == "summarise" || cmd == "summarize") return summarise(ro.out);
  } catch (const kinegrad::Error& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
  usage();
}
