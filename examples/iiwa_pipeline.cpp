// The paper's pipeline (arXiv 2011.03882) on the built-in default scene — the
// KUKA iiwa14 holding the T object — with no robot: collect a data set with the
// paper's protocol, regress the virtual links (the extended body schema) from
// keypoint observations, plan a placing motion with gradients, execute it in
// the scene and measure the achieved keypoints, then re-grasp and re-learn.
//
//   iiwa_pipeline [OUT_DIR] [SEED]        (defaults: . 1)
//
// Keypoint observations are NOT from the keypoint network (nn/ is not wired in
// yet): they are the scene's ground-truth object keypoints per frame plus seeded
// noise (σ = 1 px in u, v at 64×64, σ = 5 mm in depth), a few gross bad
// detections and a few missed ones.
//
// Writes OUT_DIR/dataset/ (docs/dataset_format.md), OUT_DIR/virtual_links.txt,
// OUT_DIR/virtual_links_regrasped.txt, OUT_DIR/pipeline_dataset.png,
// OUT_DIR/pipeline_placing.png and OUT_DIR/pipeline_regrasp.png. Exits non-zero
// with a FAIL line if the regression error exceeds 5 mm, the re-grasp fit
// fails, or the executed placing error exceeds 1 px (256×256 image); prints OK otherwise.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/schema/regression.hpp"

using namespace kinegrad;

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr double kSigmaPx = 1.0;       // keypoint pixel noise at 64×64
constexpr double kSigmaDepth = 0.005;  // keypoint depth noise, m
constexpr double kMaxFitErrorM = 0.005;
constexpr double kMaxPlacingErrorPx = 1.0;  // at 256×256

const scene::Rgb kGoalColour{255, 230, 0};      // goal keypoints: yellow "+"
const scene::Rgb kAchievedColour{0, 255, 255};  // achieved (ground truth): cyan square
const scene::Rgb kBadColour{255, 40, 40};       // simulated bad detection: red square

Eigen::Matrix3Xd toMatrix(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(points.size()));
  for (size_t k = 0; k < points.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = points[k];
  return m;
}

/// Simulated detections for a data set: ground truth + noise, some gross errors, some misses.
struct Observations {
  schema::KeypointDataset data;
  std::set<int> corrupted;  // samples with a simulated bad detection
  int missed = 0;
};

Observations observe(const kinegrad::Dataset& ds, std::uint64_t seed, double bad_fraction, double miss_fraction) {
  Observations obs;
  kinegrad::Rng rng(seed);
  const int K = static_cast<int>(ds.keypoints_in_ee.size());
  for (size_t t = 0; t < ds.samples.size(); ++t) {
    const kinegrad::Sample& s = ds.samples[t];
    schema::KeypointSample ks;
    ks.q = s.q;
    ks.z = toMatrix(s.ground_truth.keypoints_uvd);
    for (int k = 0; k < K; ++k)
      ks.z.col(k) += Eigen::Vector3d(kSigmaPx * rng.normal(), kSigmaPx * rng.normal(), kSigmaDepth * rng.normal());
    const double r = rng.uniform();
    const int k = static_cast<int>(rng.uniform(0.0, double(K) - 1e-9));
    if (r < bad_fraction) {
      // A gross error: half the time the detector confuses two keypoints, otherwise it lands 6–15 px away.
      if (rng.uniform() < 0.5) {
        ks.z.col(k).head<2>() = ks.z.col((k + 1) % K).head<2>();
      } else {
        const double a = rng.uniform(0.0, 2.0 * kinegrad::kPi), d = rng.uniform(6.0, 15.0);
        ks.z(0, k) += d * std::cos(a);
        ks.z(1, k) += d * std::sin(a);
      }
      obs.corrupted.insert(static_cast<int>(t));
    } else if (r < bad_fraction + miss_fraction) {
      ks.visible.assign(static_cast<size_t>(K), true);
      ks.visible[static_cast<size_t>(k)] = false;
      ks.z.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
      ++obs.missed;
    }
    obs.data.push_back(std::move(ks));
  }
  return obs;
}

void printPhiTable(const schema::RegressionResult& fit, const Eigen::Matrix3Xd& truth) {
  const Eigen::Matrix3Xd sd = fit.links.stddev();
  std::printf("  %-12s %-40s %-25s %s\n", "point", "phi [m] (+- 1 sd [mm])", "true phi [m]", "error [mm]");
  for (int k = 0; k < fit.links.size(); ++k) {
    const Eigen::Vector3d p = fit.links.phi.col(k);
    std::printf("  %-12s % .4f(%.2f) % .4f(%.2f) % .4f(%.2f)   % .4f % .4f % .4f   %.2f\n", fit.links.name(k).c_str(),
                p.x(), 1e3 * sd(0, k), p.y(), 1e3 * sd(1, k), p.z(), 1e3 * sd(2, k), truth(0, k), truth(1, k),
                truth(2, k), 1e3 * (p - truth.col(k)).norm());
  }
}

double maxPointError(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) { return (a - b).colwise().norm().maxCoeff(); }

/// Pixel distance per keypoint between ground-truth (u, v) and a goal.
Eigen::VectorXd pixelErrors(const kinegrad::GroundTruth& gt, const Eigen::Matrix3Xd& goal) {
  Eigen::VectorXd e(goal.cols());
  for (Eigen::Index k = 0; k < goal.cols(); ++k)
    e[k] = (gt.keypoints_uvd[static_cast<size_t>(k)].head<2>() - goal.col(k).head<2>()).norm();
  return e;
}

/// Joint limits less a margin.
void limits(const Model<double>& model, double margin, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  lo = model.lowerLimits().array() + margin;
  hi = model.upperLimits().array() - margin;
}

/// A seeded reachable goal: a configuration near `home`, within the limits, every keypoint
/// well inside the image, the object visible in the render and moved visibly from home.
Eigen::VectorXd pickGoal(const scene::Scene& sc, const Eigen::VectorXd& home, std::uint64_t seed, int& attempts) {
  kinegrad::Rng rng(seed);
  Eigen::VectorXd lo, hi;
  limits(sc.robot, 0.1, lo, hi);
  scene::CollectionOptions accept;
  accept.image_margin = 0.1 * sc.camera.width();
  const kinegrad::GroundTruth gt_home = scene::computeGroundTruth(sc, home);
  Data<double> data(sc.robot);
  for (attempts = 1; attempts <= 10000; ++attempts) {
    Eigen::VectorXd q = home;
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] = std::min(hi[i], std::max(lo[i], q[i] + rng.uniform(-0.6, 0.6)));
    forwardKinematics(sc.robot, data, q);
    const kinegrad::GroundTruth gt = scene::computeGroundTruth(sc, data);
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

/// Plans with the schema `links` from `home` to the ground-truth goal keypoints, executes the
/// plan feedforward in the scene (perfect joint tracking, clamped to the limits) and measures
/// the achieved keypoints from the scene's ground truth.
///
/// Planning is control::placeObject's problem (final-step pixel cost, T = 10, gradient descent
/// from u = 0). A first-order method can stall in a local minimum (against a joint limit, say),
/// so when the *predicted* error stays above kReplanPx it restarts from seeded random actions
/// and keeps the plan with the lowest predicted cost — judged by the model only, never by the
/// scene's ground truth.
struct PlacingRun {
  control::ActionResult plan;
  int restarts = 0;
  std::vector<Eigen::VectorXd> executed;
  kinegrad::GroundTruth achieved;
  Eigen::VectorXd actual_error;  // px per keypoint, from the scene
  double seconds = 0;
};

constexpr double kReplanPx = 0.1;
constexpr int kMaxRestarts = 8;

PlacingRun place(const scene::Scene& sc, const schema::VirtualLinks& links, const Eigen::VectorXd& home,
                 const Eigen::Matrix3Xd& goal, std::uint64_t seed) {
  PlacingRun run;
  const Clock::time_point t0 = Clock::now();
  const control::KeypointModel km(sc.robot, sc.camera, links);
  control::PlacingOptions opt;
  opt.horizon = 10;
  run.plan = control::placeObject(km, home, goal, opt);
  control::HorizonCost cost;  // the cost placeObject minimises
  cost.goal = goal;
  auto ws = km.makeWorkspace();
  kinegrad::Rng rng(seed);
  const int nq = sc.robot.nq();
  while (!(run.plan.max_pixel_error <= kReplanPx) && run.restarts < kMaxRestarts) {
    ++run.restarts;
    Eigen::MatrixXd init(nq, opt.horizon);
    for (int i = 0; i < nq; ++i) init.row(i).setConstant(rng.uniform(-0.8, 0.8) / opt.horizon);
    control::ActionResult p = control::optimizeActions(km, ws, home, cost, opt.horizon, opt.optimization, &init);
    if (p.final_cost < run.plan.final_cost) run.plan = std::move(p);
  }
  Eigen::VectorXd lo, hi;
  limits(sc.robot, 0.0, lo, hi);
  run.executed = control::executeFeedforward(home, run.plan.actions, [&](const Eigen::VectorXd& q, const Eigen::VectorXd& u) {
    return Eigen::VectorXd((q + u).cwiseMax(lo).cwiseMin(hi));
  });
  run.achieved = scene::computeGroundTruth(sc, run.executed.back());
  run.actual_error = pixelErrors(run.achieved, goal);
  run.seconds = secondsSince(t0);
  return run;
}

void printPlacing(const PlacingRun& run, const Eigen::Matrix3Xd& goal, const schema::VirtualLinks& links) {
  const control::ActionResult& p = run.plan;
  std::printf("  planner: gradient descent, T = %d, from u = 0%s: %s after %d iterations, cost %.3g -> %.3g px^2 "
              "(%.2f s)\n",
              int(p.actions.cols()),
              run.restarts ? (" + " + std::to_string(run.restarts) + " restart(s) from random actions").c_str() : "",
              optim::toString(p.status), p.iterations, p.initial_cost, p.final_cost,
              run.seconds);
  const Eigen::Matrix3Xd& zp = p.predicted.keypoints.back();
  std::printf("  %-12s %-20s %-20s %-20s %s\n", "point", "goal (u, v) px", "predicted", "achieved (scene)",
              "error predicted / achieved [px]");
  for (int k = 0; k < links.size(); ++k) {
    const Eigen::Vector3d& a = run.achieved.keypoints_uvd[static_cast<size_t>(k)];
    std::printf("  %-12s (%7.2f, %7.2f)   (%7.2f, %7.2f)   (%7.2f, %7.2f)   %.4f / %.4f\n", links.name(k).c_str(),
                goal(0, k), goal(1, k), zp(0, k), zp(1, k), a.x(), a.y(), p.final_pixel_error[k], run.actual_error[k]);
  }
}

/// A frame with goal keypoints ("+") and achieved keypoints (squares) drawn.
kinegrad::RgbImage annotated(const scene::Scene& sc, const Eigen::VectorXd& q, const Eigen::Matrix3Xd* goal,
                          bool draw_achieved) {
  scene::RenderOptions ro;
  ro.supersample = 3;
  scene::RenderResult r = scene::render(sc, q, ro);
  if (draw_achieved)
    for (const auto& k : r.ground_truth.keypoints_uvd) scene::drawBox(r.rgb, k.x(), k.y(), 9, kAchievedColour);
  if (goal)
    for (Eigen::Index k = 0; k < goal->cols(); ++k) scene::drawMarker(r.rgb, (*goal)(0, k), (*goal)(1, k), 6, kGoalColour);
  return std::move(r.rgb);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : ".";
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1u;
  const Clock::time_point t_start = Clock::now();
  bool ok = true;
  // The products in the regression are tall and thin (13 452 x 9); Eigen's OpenMP threads
  // only contend for the cores there (8 s instead of 0.06 s for the LM fit on a loaded machine).
  Eigen::setNbThreads(1);
  try {
    std::printf("iiwa_pipeline: seed %llu, output in %s\n", static_cast<unsigned long long>(seed), out.c_str());
    std::printf("NOTE: the keypoint network (nn/) is not wired into this pipeline yet. The keypoint observations\n"
                "      are the scene's GROUND-TRUTH object keypoints per frame plus seeded noise (1 px, 5 mm),\n"
                "      about 1%% simulated gross bad detections and 1%% missed detections.\n");

    // 1. Data collection with the paper's protocol (defaults: 60 sequences x 25 frames at 5 Hz), 64x64.
    const scene::Scene sc = scene::defaultIiwaScene(64);
    Clock::time_point t0 = Clock::now();
    const kinegrad::Dataset ds = scene::collectDataset(sc);
    const double t_collect = secondsSince(t0);
    t0 = Clock::now();
    io::writeDataset(out + "/dataset", ds);
    const double t_write = secondsSince(t0);
    std::printf("\n1. data collection (paper protocol, %dx%d, seed 0): %d sequences x %d frames = %zu frames "
                "in %.2f s; written to %s/dataset in %.2f s\n",
                sc.camera.width(), sc.camera.height(), ds.numSequences(),
                ds.numSequences() ? int(ds.samples.size()) / ds.numSequences() : 0, ds.samples.size(), t_collect,
                out.c_str(), t_write);

    // 2. Keypoint observations (simulated detector, see NOTE).
    const Observations obs = observe(ds, seed, 0.01, 0.01);
    const int K = static_cast<int>(ds.keypoints_in_ee.size());
    std::printf("\n2. keypoint observations: %zu samples x %d keypoints, noise sigma %.1f px / %.0f mm, "
                "%zu samples with a simulated bad detection, %d missed detections\n",
                obs.data.size(), K, kSigmaPx, 1e3 * kSigmaDepth, obs.corrupted.size(), obs.missed);

    // 3. Virtual-link regression: LM (+ Cauchy loss), then gradient descent as in the paper.
    const Eigen::Matrix3Xd phi_true = toMatrix(sc.object.keypointsInEe());
    schema::RegressionOptions fo;
    fo.parent_link = sc.eeLinkName();
    fo.sigma = Eigen::Vector3d(kSigmaPx, kSigmaPx, kSigmaDepth);
    fo.loss = optim::RobustLoss::cauchy(3.0);
    fo.true_phi = phi_true;
    const PinholeCamera cam64 = ds.camera();
    t0 = Clock::now();
    schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, cam64, obs.data, fo);
    const double t_lm = secondsSince(t0);
    fit.links.names = {"kp_bar_left", "kp_bar_right", "kp_stem"};
    std::printf("\n3. virtual-link regression on %s (%d residuals)\n", fo.parent_link.c_str(), fit.num_residuals);
    std::printf("  LM + Cauchy loss: %s after %d iterations (%.3f s), rms pixel error %.3f px, reduced chi-square %.3f\n",
                optim::toString(fit.status), fit.iterations, t_lm, fit.rms_pixel_error,
                fit.reduced_chi_square);
    printPhiTable(fit, phi_true);
    int caught = 0;
    for (int t : fit.outlier_samples) caught += obs.corrupted.count(t) ? 1 : 0;
    std::printf("  flagged outlier samples: %zu (%d of the %zu corrupted, %zu false flags):", fit.outlier_samples.size(),
                caught, obs.corrupted.size(), fit.outlier_samples.size() - size_t(caught));
    for (size_t i = 0; i < fit.outlier_samples.size() && i < 24; ++i) std::printf(" %d", fit.outlier_samples[i]);
    std::printf("%s\n", fit.outlier_samples.size() > 24 ? " ..." : "");
    const double lm_error = maxPointError(fit.links.phi, phi_true);
    if (!fit.converged() || !(lm_error <= kMaxFitErrorM)) {
      std::printf("FAIL: LM regression error %.2f mm > %.0f mm (or not converged: %s)\n", 1e3 * lm_error,
                  1e3 * kMaxFitErrorM, optim::toString(fit.status));
      ok = false;
    }
    io::saveVirtualLinks(out + "/virtual_links.txt", fit.links);
    std::printf("  saved the schema to %s/virtual_links.txt\n", out.c_str());

    // Gradient descent (the paper's method), from phi = 0, same data and loss.
    schema::RegressionOptions go = fo;
    go.method = schema::RegressionMethod::GradientDescent;
    go.gradient_descent.function_tolerance = 1e-12;  // stop at the noise floor (relative cost change)
    std::vector<double> dist_to_lm;
    const Eigen::VectorXd x_lm = Eigen::Map<const Eigen::VectorXd>(fit.links.phi.data(), 3 * K);
    go.gradient_descent.callback = [&](const optim::IterationInfo& info) {
      dist_to_lm.push_back((*info.x - x_lm).cwiseAbs().maxCoeff());
      return true;
    };
    t0 = Clock::now();
    const schema::RegressionResult gd = schema::fitVirtualLinks(sc.robot, cam64, obs.data, go);
    const double t_gd = secondsSince(t0);
    std::printf("  gradient descent (Armijo, first step 1/lambda_max): %s after %d steps (%.3f s)\n",
                optim::toString(gd.status), gd.iterations, t_gd);
    std::printf("    MSE to true phi [m^2] per step:");
    for (size_t i : {0, 1, 2, 3, 5, 10, 20, 30, 50, 100, 200, 500, 1000})
      if (i < gd.mse_to_truth.size()) std::printf(" %zu:%.2e", i, gd.mse_to_truth[i]);
    std::printf(" final(%zu):%.2e (LM: %.2e)\n", gd.mse_to_truth.size() - 1, gd.mse_to_truth.back(),
                fit.mse_to_truth.back());
    auto firstBelow = [](const std::vector<double>& v, double thr) {
      for (size_t i = 0; i < v.size(); ++i)
        if (v[i] <= thr) return int(i);
      return -1;
    };
    const double floor = gd.mse_to_truth.back();
    std::printf("    steps to converge: MSE within 1%% of its final value (the noise floor) after %d steps; "
                "MSE < 1e-6 m^2 (1 mm rms) after %d; |phi_GD - phi_LM| < 0.1 mm after %d\n",
                firstBelow(gd.mse_to_truth, 1.01 * floor), firstBelow(gd.mse_to_truth, 1e-6),
                firstBelow(dist_to_lm, 1e-4) < 0 ? -1 : firstBelow(dist_to_lm, 1e-4) + 1);
    const double gd_error = maxPointError(gd.links.phi, phi_true);
    std::printf("    GD max point error %.2f mm (LM %.2f mm)\n", 1e3 * gd_error, 1e3 * lm_error);
    if (!(gd_error <= kMaxFitErrorM)) {
      std::printf("FAIL: gradient-descent regression error %.2f mm > %.0f mm\n", 1e3 * gd_error, 1e3 * kMaxFitErrorM);
      ok = false;
    }
    // The paper's noise-free setting: exact keypoints, plain least squares.
    {
      schema::KeypointDataset clean;
      for (const kinegrad::Sample& s : ds.samples) clean.push_back({s.q, toMatrix(s.ground_truth.keypoints_uvd), {}});
      schema::RegressionOptions co = go;
      co.loss = optim::RobustLoss();
      co.gradient_descent.callback = nullptr;
      const schema::RegressionResult cg = schema::fitVirtualLinks(sc.robot, cam64, clean, co);
      std::printf("    noise-free keypoints (the paper's check): %s after %d steps, MSE < 1e-10 m^2 after %d steps, "
                  "< 1e-20 after %d, final %.1e\n",
                  optim::toString(cg.status), cg.iterations, firstBelow(cg.mse_to_truth, 1e-10),
                  firstBelow(cg.mse_to_truth, 1e-20), cg.mse_to_truth.back());
    }

    // 4. Placing, planned at 256x256 (the learned phi is metric, the camera only changes scale).
    const scene::Scene sc256 = scene::defaultIiwaScene(256);
    const Eigen::VectorXd home = scene::defaultIiwaConfiguration();
    int attempts = 0;
    const Eigen::VectorXd q_goal = pickGoal(sc256, home, seed * 7919 + 17, attempts);
    const kinegrad::GroundTruth gt_goal = scene::computeGroundTruth(sc256, q_goal);
    const Eigen::Matrix3Xd goal = toMatrix(gt_goal.keypoints_uvd);  // the goal image's true keypoints
    const schema::VirtualLinks links = io::loadVirtualLinks(out + "/virtual_links.txt");
    std::printf("\n4. placing (256x256 image) from the home configuration to a seeded goal configuration "
                "(attempt %d)\n  q_home = (%s)\n  q_goal = (", attempts, "0.3, 1.2, 0, 0.6, 0, -0.5, 0.6");
    for (Eigen::Index i = 0; i < q_goal.size(); ++i) std::printf("%s%.3f", i ? ", " : "", q_goal[i]);
    std::printf("); goal keypoints projected from the scene's true object there\n");
    const PlacingRun run = place(sc256, links, home, goal, seed + 2);
    printPlacing(run, goal, links);
    const double placing_error = run.actual_error.maxCoeff();
    double world_error = 0;
    for (size_t k = 0; k < gt_goal.keypoints_world.size(); ++k)
      world_error = std::max(world_error, (run.achieved.keypoints_world[k] - gt_goal.keypoints_world[k]).norm());
    std::printf("  executed (feedforward) in the scene: max achieved error %.4f px at 256x256 (%.4f px at 64x64), "
                "object keypoints within %.2f mm of the goal in 3-D\n",
                placing_error, placing_error / 4.0, 1e3 * world_error);
    if (!(placing_error <= kMaxPlacingErrorPx)) {
      std::printf("FAIL: executed placing error %.3f px > %.1f px\n", placing_error, kMaxPlacingErrorPx);
      ok = false;
    }
    {
      const kinegrad::RgbImage strip = scene::contactSheet(
          {annotated(sc256, home, &goal, true), annotated(sc256, q_goal, &goal, false),
           annotated(sc256, run.executed.back(), &goal, true)},
          3, 4);
      io::writePng(out + "/pipeline_placing.png", strip);
    }

    // Re-grasping: the object slips to a new grasp; recollect a smaller data set, refit.
    const RigidTransform<double> new_grasp = scene::flangeGrasp(0.05, 0.6, 0.35);
    scene::Scene sc_re = scene::defaultIiwaScene(64, sc.object.regrasped(new_grasp));
    scene::CollectionOptions re_opt;
    re_opt.num_sequences = 12;
    re_opt.seed = 1;
    t0 = Clock::now();
    const kinegrad::Dataset ds_re = scene::collectDataset(sc_re, re_opt);
    const double t_re_collect = secondsSince(t0);
    const Observations obs_re = observe(ds_re, seed + 1000, 0.01, 0.01);
    const Eigen::Matrix3Xd phi_re_true = toMatrix(sc_re.object.keypointsInEe());
    schema::RegressionOptions ro = fo;
    ro.true_phi = phi_re_true;
    ro.initial_phi = fit.links.phi;  // start from the old schema
    t0 = Clock::now();
    schema::RegressionResult fit_re = schema::fitVirtualLinks(sc_re.robot, ds_re.camera(), obs_re.data, ro);
    const double t_re_fit = secondsSince(t0);
    fit_re.links.names = fit.links.names;
    std::printf("\n4b. re-grasp: flangeGrasp(offset 0.05 m, roll 0.6, pitch 0.35); recollected %d x %d = %zu frames "
                "in %.2f s (%zu bad, %d missed detections)\n",
                ds_re.numSequences(), re_opt.frames_per_sequence, ds_re.samples.size(), t_re_collect,
                obs_re.corrupted.size(), obs_re.missed);
    std::printf("  LM + Cauchy loss from the old phi: %s after %d iterations (%.3f s), rms pixel error %.3f px\n",
                optim::toString(fit_re.status), fit_re.iterations, t_re_fit, fit_re.rms_pixel_error);
    printPhiTable(fit_re, phi_re_true);
    std::printf("  phi moved by");
    for (int k = 0; k < K; ++k) std::printf(" %.1f", 1e3 * (fit_re.links.phi.col(k) - fit.links.phi.col(k)).norm());
    std::printf(" mm (true change");
    for (int k = 0; k < K; ++k) std::printf(" %.1f", 1e3 * (phi_re_true.col(k) - phi_true.col(k)).norm());
    std::printf(" mm)\n");
    const double re_error = maxPointError(fit_re.links.phi, phi_re_true);
    if (!fit_re.converged() || !(re_error <= kMaxFitErrorM)) {
      std::printf("FAIL: re-grasp fit error %.2f mm > %.0f mm (or not converged: %s)\n", 1e3 * re_error,
                  1e3 * kMaxFitErrorM, optim::toString(fit_re.status));
      ok = false;
    }
    io::saveVirtualLinks(out + "/virtual_links_regrasped.txt", fit_re.links);

    // Placing with the re-grasped object: the stale schema versus the re-learned one.
    const scene::Scene sc_re256 = scene::defaultIiwaScene(256, sc_re.object);
    const kinegrad::GroundTruth gt_goal_re = scene::computeGroundTruth(sc_re256, q_goal);
    const Eigen::Matrix3Xd goal_re = toMatrix(gt_goal_re.keypoints_uvd);
    const PlacingRun stale = place(sc_re256, fit.links, home, goal_re, seed + 3);
    const PlacingRun fresh = place(sc_re256, fit_re.links, home, goal_re, seed + 4);
    std::printf("  placing the re-grasped object at the same goal configuration: achieved max error with the "
                "stale schema %.2f px, with the re-learned schema %.4f px (predicted %.4f px)\n",
                stale.actual_error.maxCoeff(), fresh.actual_error.maxCoeff(), fresh.plan.max_pixel_error);
    if (!(fresh.actual_error.maxCoeff() <= kMaxPlacingErrorPx)) {
      std::printf("FAIL: re-grasped placing error %.3f px > %.1f px\n", fresh.actual_error.maxCoeff(),
                  kMaxPlacingErrorPx);
      ok = false;
    }
    io::writePng(out + "/pipeline_regrasp.png",
                 scene::contactSheet({annotated(sc_re256, q_goal, &goal_re, false),
                                      annotated(sc_re256, stale.executed.back(), &goal_re, true),
                                      annotated(sc_re256, fresh.executed.back(), &goal_re, true)},
                                     3, 4));

    // 5. Contact sheet of collected frames: 8 sequence starts and 4 frames with a bad detection.
    {
      const int f = 4;
      auto px = [f](double u) { return (u + 0.5) * f - 0.5; };
      std::vector<size_t> picks;
      for (size_t i = 0; i < ds.samples.size() && picks.size() < 8; ++i)
        if (ds.samples[i].frame == 0) picks.push_back(i);
      for (int t : obs.corrupted)
        if (picks.size() < 12) picks.push_back(static_cast<size_t>(t));
      std::vector<kinegrad::RgbImage> tiles;
      for (size_t i : picks) {
        const kinegrad::Sample& s = ds.samples[i];
        kinegrad::RgbImage img = scene::upscale(s.rgb, f);
        const schema::KeypointSample& o = obs.data[i];
        std::vector<int> bad;
        for (int k = 0; k < K; ++k) {
          const Eigen::Vector3d& g = s.ground_truth.keypoints_uvd[static_cast<size_t>(k)];
          scene::drawMarker(img, px(g.x()), px(g.y()), 5, kGoalColour);
          if (!o.isVisible(k)) continue;
          if (obs.corrupted.count(static_cast<int>(i)) && (o.z.col(k).head<2>() - g.head<2>()).norm() > 4.0)
            bad.push_back(k);
          else
            scene::drawBox(img, px(o.z(0, k)), px(o.z(1, k)), 4, kAchievedColour);
        }
        for (int k : bad) {  // on top, and larger
          scene::drawBox(img, px(o.z(0, k)), px(o.z(1, k)), 7, kBadColour);
          scene::drawBox(img, px(o.z(0, k)), px(o.z(1, k)), 8, kBadColour);
        }
        tiles.push_back(std::move(img));
      }
      io::writePng(out + "/pipeline_dataset.png", scene::contactSheet(tiles, 4, 3));
    }
    std::printf("\n5. pictures: %s/pipeline_placing.png (start | goal | final, 256x256; yellow + goal keypoints, cyan "
                "squares achieved keypoints), %s/pipeline_regrasp.png (goal | stale schema | re-learned schema), "
                "%s/pipeline_dataset.png (collected frames: yellow + ground truth, cyan/red squares observed/bad)\n",
                out.c_str(), out.c_str(), out.c_str());
  } catch (const kinegrad::Error& e) {
    std::printf("FAIL: %s\n", e.what());
    return EXIT_FAILURE;
  }
  std::printf("\ntotal time %.2f s\n%s\n", secondsSince(t_start), ok ? "OK" : "FAILED");
  return ok ? EXIT_SUCCESS : EXIT_FAILURE;
}
