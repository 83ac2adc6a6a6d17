// The paper's pipeline (arXiv 2011.03882) end to end on the built-in default
// scene — the KUKA iiwa14 holding the T object — with no ground truth in the
// loop: collect data with the paper's protocol, train the multimodal keypoint
// detector, detect keypoints on the regression set, regress the virtual links
// (the extended body schema) robustly, detect the keypoints of a goal *image*,
// plan a placing motion with gradients (T = 10), execute it in the scene, detect
// the keypoints on the final image; then notice a re-grasp from the schema's
// residuals, re-learn φ from a few new frames and place again.
//
//   iiwa_pipeline [OUT_DIR] [SEED] [--detector [--detector-steps N]] [--ground-truth-keypoints]
//                                                 (defaults: . 1, ground-truth mode)
//
// The default (and scripts/main.sh) is still the ground-truth-keypoint variant:
// the detector mode (--detector) runs end to end but misses its placing and
// re-grasp goals and its 10-minute budget today (docs/pipeline.md, issue 11), so
// it is opt-in until the phase-1 detector meets its goals.
//
// The scene's ground truth only scores: the paper's metric (RMSE in pixels between
// the keypoints detected on the final and on the goal image) and the ground-truth
// metric (RMSE between the object's true keypoints at the final and at the goal
// configuration), both at 64×64, the detector's input size.
//
// --ground-truth-keypoints: the earlier variant, for comparison — no detector; the
// "detections" are the scene's true object keypoints plus seeded noise (σ = 1 px,
// 5 mm), ~1 % gross errors and ~1 % misses, and the goal and final keypoints are the
// true ones.
//
// Writes OUT_DIR/dataset/, OUT_DIR/detector.kgw (detector mode), OUT_DIR/virtual_links.txt,
// OUT_DIR/virtual_links_regrasped.txt and the pictures pipeline_placing.png,
// pipeline_regrasp.png, pipeline_dataset.png. Exits non-zero with a FAIL line when a
// step fails (see docs/pipeline.md for the thresholds); prints OK otherwise.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/placing.hpp"
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/schema/grasp_change.hpp"
#include "kinegrad/schema/regression.hpp"
#include "kinegrad/io/virtual_links_file.hpp"

#include "pipeline_support.hpp"

using namespace kinegrad;
using namespace kinegrad_examples;

namespace {

constexpr int kImageSize = 64;           // the detector's input, the data set's images
constexpr double kSigmaPx = 1.0;         // simulated keypoint noise (ground-truth mode), px at 64×64
constexpr double kSigmaDepth = 0.005;    // m
constexpr double kMaxHeldOutMedianPx = 2.0;  // schema vs held-out detections, median |error|
constexpr double kMaxPlacingRmsePx = 2.0;    // the paper's metric and the ground-truth one, at 64×64
constexpr double kMaxGtFitErrorM = 0.005;    // ground-truth mode: |φ − φ̄|
constexpr int kMaxFramesToNotice = 5;

const scene::Rgb kGoalColour{255, 230, 0};      // goal keypoints: yellow "+"
const scene::Rgb kAchievedColour{0, 255, 255};  // detected / achieved keypoints: cyan square
const scene::Rgb kBadColour{255, 40, 40};       // outlier-flagged detections: red square

/// Where keypoints come from: the trained detector, or (ground-truth mode) the scene's truth.
class KeypointSource {
 public:
  KeypointSource(perception::KeypointDetector* detector, std::uint64_t noise_seed)
      : detector_(detector), rng_(noise_seed) {}
  bool usesDetector() const { return detector_ != nullptr; }

  /// One keypoint sample per frame. Detector: (u, v, depth), a keypoint without valid depth
  /// is marked missing. Ground truth: truth + noise, `bad_fraction` gross errors, `miss_fraction` misses.
  schema::KeypointDataset observe(const std::vector<const Sample*>& frames, double bad_fraction = 0.01,
                                  double miss_fraction = 0.01) {
    if (detector_) return detectFrames(*detector_, frames);
    schema::KeypointDataset out;
    for (const Sample* s : frames) {
      schema::KeypointSample ks;
      ks.q = s->q;
      ks.z = toMatrix(s->ground_truth.keypoints_uvd);
      const int K = static_cast<int>(ks.z.cols());
      for (int k = 0; k < K; ++k)
        ks.z.col(k) += Eigen::Vector3d(kSigmaPx * rng_.normal(), kSigmaPx * rng_.normal(), kSigmaDepth * rng_.normal());
      const double r = rng_.uniform();
      const int k = static_cast<int>(rng_.uniform(0.0, double(K) - 1e-9));
      if (r < bad_fraction) {
        // A gross error: half the time two keypoints are confused, otherwise one lands 6–15 px away.
        if (rng_.uniform() < 0.5) {
          ks.z.col(k).head<2>() = ks.z.col((k + 1) % K).head<2>();
        } else {
          const double a = rng_.uniform(0.0, 2.0 * kPi), d = rng_.uniform(6.0, 15.0);
          ks.z(0, k) += d * std::cos(a);
          ks.z(1, k) += d * std::sin(a);
        }
      } else if (r < bad_fraction + miss_fraction) {
        ks.visible.assign(static_cast<size_t>(K), true);
        ks.visible[static_cast<size_t>(k)] = false;
        ks.z.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      out.push_back(std::move(ks));
    }
    return out;
  }

  /// The keypoints of one image (a goal or a final image): detected, or the exact truth.
  Eigen::Matrix3Xd keypointsOf(const scene::RenderResult& r, const Eigen::VectorXd& q) {
    if (!detector_) return toMatrix(r.ground_truth.keypoints_uvd);
    return keypointSample(q, detector_->detect(r.rgb, r.depth)).z;
  }

 private:
  perception::KeypointDetector* detector_;
  Rng rng_;
};

/// A seeded reachable goal: near `home`, within the limits less 0.1 rad, keypoints at least 10 % of the
/// width inside the image, arm and object above the table, the object covering >= 1 % of the image, and
/// some keypoint moved by >= 15 % of the width from home.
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

/// One placing run: goal image → goal keypoints → plan (schema, T = 10, restarts) → feedforward
/// execution in the scene → final image → final keypoints; scored by both metrics.
struct PlacingRun {
  Eigen::Matrix3Xd goal;        // keypoints of the goal image (detected, or true in ground-truth mode)
  Eigen::Matrix3Xd final_kp;    // keypoints of the final image
  control::ActionResult plan;
  int restarts = 0;
  std::vector<Eigen::VectorXd> executed;
  double paper_rmse = 0;        // px, detections final vs goal
  double truth_rmse = 0;        // px, the object's true keypoints final vs goal
  double seconds = 0;
};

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
  run.plan = control::planWithRestarts(
      [&](const Eigen::MatrixXd* init) { return control::optimizeActions(km, ws, home, cost, T, oo, init); },
      sc.robot.nq(), T, ro, &run.restarts);
  run.executed = executeClamped(sc.robot, home, run.plan.actions);
  const scene::RenderResult final_image = scene::render(sc, run.executed.back());
  run.final_kp = source.keypointsOf(final_image, run.executed.back());
  run.paper_rmse = pixelRmse(run.final_kp, run.goal);
  run.truth_rmse = pixelRmse(toMatrix(final_image.ground_truth.keypoints_uvd), toMatrix(goal_image.ground_truth.keypoints_uvd));
  run.seconds = secondsSince(t0);
  return run;
}

void printPlacing(const char* what, const PlacingRun& run) {
  const control::ActionResult& p = run.plan;
  std::printf("  %s: planner %s after %d iterations%s, predicted max error %.3f px; paper's metric (detections "
              "final vs goal) %.3f px RMSE, ground truth (object keypoints) %.3f px RMSE (%.2f s)\n",
              what, optim::toString(p.status), p.iterations,
              run.restarts ? (" + " + std::to_string(run.restarts) + " restart(s)").c_str() : "", p.max_pixel_error,
              run.paper_rmse, run.truth_rmse, run.seconds);
}

/// A 256×256 render (3×3 supersampled) with 64×64 keypoints drawn: goal "+", others squares.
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

struct Args {
  std::string out = ".";
  std::uint64_t seed = 1;
  bool ground_truth = true;  // --detector switches to the trained detector
  int detector_steps = 0;  // 0: the detector's default (the fast configuration)
};

Args parseArgs(int argc, char** argv) {
  Args a;
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    if (s == "--ground-truth-keypoints") {
      a.ground_truth = true;
    } else if (s == "--detector") {
      a.ground_truth = false;
    } else if (s == "--detector-steps" && i + 1 < argc) {
      a.detector_steps = std::atoi(argv[++i]);
    } else if (s == "--help" || s == "-h") {
      std::printf("usage: iiwa_pipeline [OUT_DIR] [SEED] [--detector [--detector-steps N]] [--ground-truth-keypoints]\n");
      std::exit(0);
    } else if (!s.empty() && s[0] == '-') {
      std::fprintf(stderr, "iiwa_pipeline: unknown option '%s'\n", s.c_str());
      std::exit(2);
    } else if (positional == 0) {
      a.out = s;
      ++positional;
    } else if (positional == 1) {
      a.seed = std::strtoull(s.c_str(), nullptr, 10);
      ++positional;
    } else {
      std::fprintf(stderr, "iiwa_pipeline: unexpected argument '%s'\n", s.c_str());
      std::exit(2);
    }
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  const std::string& out = args.out;
  const std::uint64_t seed = args.seed;
  const Clock::time_point t_start = Clock::now();
  bool ok = true;
  auto fail = [&](const std::string& msg) {
    std::printf("FAIL: %s\n", msg.c_str());
    ok = false;
  };
  // The regression's products are tall and thin; Eigen's own threads only contend for the cores there.
  Eigen::setNbThreads(1);
  std::vector<std::pair<std::string, std::string>> table;  // the summary
  auto row = [&](const std::string& step, const char* fmt, auto... v) {
    char buf[512];
    std::snprintf(buf, sizeof buf, fmt, v...);
    table.emplace_back(step, buf);
  };
  try {
    std::printf("iiwa_pipeline: seed %llu, output in %s, keypoints from %s\n", static_cast<unsigned long long>(seed),
                out.c_str(), args.ground_truth ? "the GROUND TRUTH plus noise (--ground-truth-keypoints)" : "the trained detector");

    // 1. Data collection with the paper's protocol (60 sequences x 25 frames at 5 Hz), 64x64.
    const scene::Scene sc = scene::defaultIiwaScene(kImageSize);
    Clock::time_point t0 = Clock::now();
    const Dataset ds = scene::collectDataset(sc);
    const double t_collect = secondsSince(t0);
    t0 = Clock::now();
    io::writeDataset(out + "/dataset", ds);
    std::printf("\n1. data collection: %d sequences x 25 frames = %zu frames (%dx%d) in %.2f s; written to "
                "%s/dataset in %.2f s\n",
                ds.numSequences(), ds.samples.size(), kImageSize, kImageSize, t_collect, out.c_str(), secondsSince(t0));
    row("data collection", "%zu frames (%d x 25, %dx%d) in %.1f s", ds.samples.size(), ds.numSequences(), kImageSize,
        kImageSize, t_collect);

    // 2. The multimodal detector (helper P's fast configuration: the TrainDetectorOptions defaults).
    std::unique_ptr<perception::KeypointDetector> detector;
    if (!args.ground_truth) {
      perception::TrainDetectorOptions to;
      to.multimodal = true;
      to.seed = seed;
      if (args.detector_steps > 0) to.steps = args.detector_steps;
      to.progress = [](const perception::TrainProgress& p) {
        std::fprintf(stderr, "\r  detector step %d/%d loss %.4f (rec %.4f, kin %.4f) %.0f img/s ETA %.0f s   ", p.step,
                     p.steps, p.total, p.reconstruction, p.kinematic, p.images_per_second, p.eta_seconds);
        if (p.step == p.steps) std::fprintf(stderr, "\n");
      };
      perception::TrainDetectorResult tr = perception::trainDetector(ds, to, &sc.robot);
      std::printf("\n2. multimodal detector: %d steps, batch %d, K = %d, %s (%s) in %.1f s; loss %.4f -> %.4f\n",
                  to.steps, to.batch_size, tr.detector.numKeypoints(), optim::toString(tr.status), tr.message.c_str(),
                  tr.seconds, tr.history.empty() ? 0.0 : tr.history.front().total,
                  tr.history.empty() ? 0.0 : tr.history.back().total);
      row("detector training", "%d steps in %.0f s, %s, loss %.4f -> %.4f", to.steps, tr.seconds,
          optim::toString(tr.status), tr.history.empty() ? 0.0 : tr.history.front().total,
          tr.history.empty() ? 0.0 : tr.history.back().total);
      detector = std::make_unique<perception::KeypointDetector>(std::move(tr.detector));
      io::saveDetector(out + "/detector.kgw", *detector);
      std::printf("  saved to %s/detector.kgw\n", out.c_str());
    }
    KeypointSource source(detector.get(), seed);

    // 3. Keypoints on the regression set: sequences 0-47 fit, 48-59 held out (the paper fits 15
    //    configurations; more frames average the detector's noise down).
    t0 = Clock::now();
    const schema::KeypointDataset fit_frames = source.observe(framesOf(ds, 0, 48));
    const schema::KeypointDataset held_out = source.observe(framesOf(ds, 48, 60));
    const double t_detect = secondsSince(t0);
    const int K = static_cast<int>(fit_frames.front().z.cols());
    int missing = 0;
    for (const auto& f : fit_frames)
      for (int k = 0; k < K; ++k) missing += f.isVisible(k) ? 0 : 1;
    std::printf("\n3. keypoints on %zu + %zu frames (%s) in %.2f s; %d of %zu keypoints without valid depth (missing)\n",
                fit_frames.size(), held_out.size(), source.usesDetector() ? "detected" : "truth + noise", t_detect,
                missing, fit_frames.size() * size_t(K));

    // 4. Virtual-link regression: LM + Cauchy loss on the detections.
    schema::RegressionOptions fo;
    fo.parent_link = sc.eeLinkName();
    fo.sigma = Eigen::Vector3d(kSigmaPx, kSigmaPx, source.usesDetector() ? 0.02 : kSigmaDepth);
    fo.loss = optim::RobustLoss::cauchy(3.0);
    t0 = Clock::now();
    schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, sc.camera, fit_frames, fo);
    const double t_fit = secondsSince(t0);
    for (int k = 0; k < K; ++k) fit.links.names.push_back("kp" + std::to_string(k));
    const std::vector<double> err = predictionErrors(sc.robot, sc.camera, fit.links, held_out);
    std::printf("\n4. virtual-link regression on %s from %zu frames: %s after %d iterations (%.3f s), rms pixel error "
                "%.3f px, %zu samples flagged as outliers\n",
                fo.parent_link.c_str(), fit_frames.size(), optim::toString(fit.status), fit.iterations,
                t_fit, fit.rms_pixel_error, fit.outlier_samples.size());
    const Eigen::Matrix3Xd sd = fit.links.stddev();
    for (int k = 0; k < K; ++k)
      std::printf("  %s: phi = (% .4f, % .4f, % .4f) m, 1 sd (%.2f, %.2f, %.2f) mm\n", fit.links.name(k).c_str(),
                  fit.links.phi(0, k), fit.links.phi(1, k), fit.links.phi(2, k), 1e3 * sd(0, k), 1e3 * sd(1, k),
                  1e3 * sd(2, k));
    std::printf("  held-out prediction (%zu keypoints on %zu frames, sequences 48-59): median %.3f px, 90 %% %.3f px, "
                "rms %.3f px\n",
                err.size(), held_out.size(), quantile(err, 0.5), quantile(err, 0.9), rms(err));
    row("schema (LM + Cauchy)", "%s, %d it.; held-out |h_phi - detection| median %.2f px, 90%% %.2f px, rms %.2f px",
        optim::toString(fit.status), fit.iterations, quantile(err, 0.5), quantile(err, 0.9), rms(err));
    if (!fit.converged()) fail(std::string("regression did not converge: ") + fit.message);
    if (!(quantile(err, 0.5) <= kMaxHeldOutMedianPx))
      fail("the schema predicts held-out keypoints with a median error of " + std::to_string(quantile(err, 0.5)) +
           " px > " + std::to_string(kMaxHeldOutMedianPx) + " px");
    if (!source.usesDetector()) {
      // The simulated detections are of the T's own keypoints: φ̄ is known.
      const double e = (fit.links.phi - toMatrix(sc.object.keypointsInEe())).colwise().norm().maxCoeff();
      std::printf("  ground-truth mode: max |phi - phi_true| = %.2f mm\n", 1e3 * e);
      if (!(e <= kMaxGtFitErrorM)) fail("regression error " + std::to_string(1e3 * e) + " mm > 5 mm");
    }
    io::saveVirtualLinks(out + "/virtual_links.txt", fit.links);
    const schema::VirtualLinks links = io::loadVirtualLinks(out + "/virtual_links.txt");
    std::printf("  saved the schema to %s/virtual_links.txt (placing reloads it)\n", out.c_str());

    // 5. Placing: goal image at a seeded goal configuration, its keypoints, plan, execute, final image.
    const Eigen::VectorXd home = scene::defaultIiwaConfiguration();
    int attempts = 0;
    const Eigen::VectorXd q_goal = pickGoal(sc, home, seed * 7919 + 17, attempts);
    std::printf("\n5. placing from home to the goal image at q_goal = (");
    for (Eigen::Index i = 0; i < q_goal.size(); ++i) std::printf("%s%.3f", i ? ", " : "", q_goal[i]);
    std::printf(") (attempt %d)\n", attempts);
    const PlacingRun run = place(sc, source, links, home, q_goal, seed + 2);
    printPlacing("learned schema", run);
    for (int k = 0; k < K; ++k)
      std::printf("    keypoint %d: goal (%6.2f, %6.2f), predicted (%6.2f, %6.2f), final image (%6.2f, %6.2f)\n", k,
                  run.goal(0, k), run.goal(1, k), run.plan.predicted.keypoints.back()(0, k),
                  run.plan.predicted.keypoints.back()(1, k), run.final_kp(0, k), run.final_kp(1, k));
    row("placing", "paper's metric %.3f px RMSE, ground truth %.3f px RMSE (64x64); predicted max %.3f px",
        run.paper_rmse, run.truth_rmse, run.plan.max_pixel_error);
    if (!(run.paper_rmse <= kMaxPlacingRmsePx) || !(run.truth_rmse <= kMaxPlacingRmsePx))
      fail("placing RMSE (paper's metric " + std::to_string(run.paper_rmse) + " px, ground truth " +
           std::to_string(run.truth_rmse) + " px) above " + std::to_string(kMaxPlacingRmsePx) + " px");
    io::writePng(out + "/pipeline_placing.png",
                 scene::contactSheet({annotated(sc, home, &run.goal, nullptr), annotated(sc, q_goal, &run.goal, nullptr),
                                      annotated(sc, run.executed.back(), &run.goal, &run.final_kp)},
                                     3, 4));

    // 6. Re-grasp, noticed from the schema's residuals. Calibrate on the held-out frames (same grasp).
    schema::GraspChangeMonitor monitor(sc.robot, sc.camera, links);
    monitor.calibrate(held_out);
    std::printf("\n6. grasp-change monitor: sigma %.3f px, threshold %.2f, window %d, alarm at >= %d exceeding "
                "(false-alarm probability %.1e per frame)\n",
                monitor.sigmaPixels(), monitor.threshold(), monitor.options().window, monitor.options().min_exceeding,
                monitor.falseAlarmProbability());
    scene::CollectionOptions quiet_opt;
    quiet_opt.num_sequences = 40;  // 1000 frames without a re-grasp
    quiet_opt.seed = 2;
    t0 = Clock::now();
    const Dataset quiet_ds = scene::collectDataset(sc, quiet_opt);
    const schema::KeypointDataset quiet = source.observe(framesOf(quiet_ds, 0, quiet_opt.num_sequences));
    int false_alarms = 0;
    for (const auto& f : quiet) false_alarms += monitor.update(f).alarm ? 1 : 0;
    std::printf("  %zu frames without a re-grasp: %d false alarm(s) (%.1f s)\n", quiet.size(), false_alarms,
                secondsSince(t0));
    if (false_alarms != 0) fail(std::to_string(false_alarms) + " false re-grasp alarm(s) in " +
                                std::to_string(quiet.size()) + " frames without a re-grasp");

    const RigidTransform<double> new_grasp = scene::flangeGrasp(0.05, 0.6, 0.35);
    const scene::Scene sc_re = scene::defaultIiwaScene(kImageSize, sc.object.regrasped(new_grasp));
    scene::CollectionOptions re_opt;
    re_opt.num_sequences = 12;
    re_opt.seed = 1;
    const Dataset ds_re = scene::collectDataset(sc_re, re_opt);
    const schema::KeypointDataset stream = source.observe(framesOf(ds_re, 0, re_opt.num_sequences));
    monitor.reset();
    int noticed = -1;
    for (size_t t = 0; t < stream.size() && noticed < 0; ++t)
      if (monitor.update(stream[t]).alarm) noticed = static_cast<int>(t) + 1;
    std::printf("  re-grasp flangeGrasp(0.05 m, roll 0.6, pitch 0.35): noticed after %d frame(s)\n", noticed);
    if (noticed < 0 || noticed > kMaxFramesToNotice)
      fail("the re-grasp was " + (noticed < 0 ? std::string("not noticed") : "noticed only after " + std::to_string(noticed) +
                                                                               " frames") +
           " (goal: within " + std::to_string(kMaxFramesToNotice) + ")");
    const int relearn_frames = 50;
    const size_t from = static_cast<size_t>(std::max(noticed, 0));
    const schema::KeypointDataset fresh(stream.begin() + long(from),
                                        stream.begin() + long(std::min(stream.size(), from + relearn_frames)));
    const schema::KeypointDataset after(stream.begin() + long(std::min(stream.size(), from + relearn_frames)), stream.end());
    schema::RegressionOptions ro = fo;
    ro.initial_phi = links.phi;
    schema::RegressionResult fit_re = schema::fitVirtualLinks(sc_re.robot, sc_re.camera, fresh, ro);
    fit_re.links.names = fit.links.names;
    const std::vector<double> err_stale = predictionErrors(sc.robot, sc.camera, links, after);
    const std::vector<double> err_fresh = predictionErrors(sc.robot, sc.camera, fit_re.links, after);
    std::printf("  re-learned phi from the %zu frames after the alarm: %s after %d iterations; on the %zu later frames "
                "median error %.3f px (stale schema %.3f px)\n",
                fresh.size(), optim::toString(fit_re.status), fit_re.iterations, after.size(),
                quantile(err_fresh, 0.5), quantile(err_stale, 0.5));
    monitor.setLinks(fit_re.links);
    int alarms_after = 0;
    for (const auto& f : after) alarms_after += monitor.update(f).alarm ? 1 : 0;
    std::printf("  alarms on the later frames with the re-learned schema: %d\n", alarms_after);
    row("re-grasp noticed", "after %d frames; %d false alarms in %zu frames without re-grasp", noticed, false_alarms,
        quiet.size());
    row("re-learned schema", "%zu frames; later frames median %.2f px (stale %.2f px); %d alarms after", fresh.size(),
        quantile(err_fresh, 0.5), quantile(err_stale, 0.5), alarms_after);
    if (!fit_re.converged()) fail("re-grasp regression did not converge: " + fit_re.message);
    if (!(quantile(err_fresh, 0.5) <= kMaxHeldOutMedianPx))
      fail("the re-learned schema predicts later keypoints with a median error of " +
           std::to_string(quantile(err_fresh, 0.5)) + " px");
    if (!source.usesDetector()) {
      const double e = (fit_re.links.phi - toMatrix(sc_re.object.keypointsInEe())).colwise().norm().maxCoeff();
      std::printf("  ground-truth mode: max |phi - phi_true| after the re-grasp = %.2f mm\n", 1e3 * e);
      if (!(e <= kMaxGtFitErrorM)) fail("re-grasp regression error " + std::to_string(1e3 * e) + " mm > 5 mm");
    }
    io::saveVirtualLinks(out + "/virtual_links_regrasped.txt", fit_re.links);

    const PlacingRun stale = place(sc_re, source, links, home, q_goal, seed + 3);
    const PlacingRun relearned = place(sc_re, source, fit_re.links, home, q_goal, seed + 4);
    printPlacing("re-grasped, stale schema", stale);
    printPlacing("re-grasped, re-learned schema", relearned);
    row("re-grasped placing", "re-learned: paper %.3f px, truth %.3f px; stale: paper %.3f px, truth %.3f px",
        relearned.paper_rmse, relearned.truth_rmse, stale.paper_rmse, stale.truth_rmse);
    if (!(relearned.paper_rmse <= kMaxPlacingRmsePx) || !(relearned.truth_rmse <= kMaxPlacingRmsePx))
      fail("re-grasped placing RMSE (paper's metric " + std::to_string(relearned.paper_rmse) + " px, ground truth " +
           std::to_string(relearned.truth_rmse) + " px) above " + std::to_string(kMaxPlacingRmsePx) + " px");
    io::writePng(out + "/pipeline_regrasp.png",
                 scene::contactSheet({annotated(sc_re, q_goal, &relearned.goal, nullptr),
                                      annotated(sc_re, stale.executed.back(), &stale.goal, &stale.final_kp),
                                      annotated(sc_re, relearned.executed.back(), &relearned.goal, &relearned.final_kp)},
                                     3, 4));

    // 7. Contact sheet: 12 collected frames with their keypoints (outlier-flagged ones in red).
    {
      const int f = 4;
      auto px = [f](double u) { return (u + 0.5) * f - 0.5; };
      std::set<int> flagged(fit.outlier_samples.begin(), fit.outlier_samples.end());
      std::vector<size_t> picks;
      for (size_t i = 0; i < fit_frames.size() && picks.size() < 8; ++i)
        if (ds.samples[i].frame == 0) picks.push_back(i);
      for (int t : fit.outlier_samples)
        if (picks.size() < 12) picks.push_back(static_cast<size_t>(t));
      std::vector<RgbImage> tiles;
      for (size_t i : picks) {
        RgbImage img = scene::upscale(ds.samples[i].rgb, f);
        const schema::KeypointSample& o = fit_frames[i];
        for (int k = 0; k < K; ++k) {
          if (!std::isfinite(o.z(0, k))) continue;
          scene::drawBox(img, px(o.z(0, k)), px(o.z(1, k)), 4, flagged.count(int(i)) ? kBadColour : kAchievedColour);
        }
        tiles.push_back(std::move(img));
      }
      io::writePng(out + "/pipeline_dataset.png", scene::contactSheet(tiles, 4, 3));
    }
    std::printf("\n7. pictures: %s/pipeline_placing.png (start | goal | final, 256x256 renders; yellow + goal "
                "keypoints, cyan squares final keypoints), %s/pipeline_regrasp.png (goal | stale | re-learned), "
                "%s/pipeline_dataset.png (collected frames with their keypoints; red: outlier-flagged samples)\n",
                out.c_str(), out.c_str(), out.c_str());
  } catch (const kinegrad::Error& e) {
    std::printf("FAIL: %s\n", e.what());
    return EXIT_FAILURE;
  }
  row("total time", "%.1f s", secondsSince(t_start));
  std::printf("\nsummary (%s)\n", args.ground_truth ? "ground-truth keypoints + noise" : "detected keypoints");
  for (const auto& r : table) std::printf("  %-22s %s\n", r.first.c_str(), r.second.c_str());
  std::printf("%s\n", ok ? "OK" : "FAILED");
  return ok ? EXIT_SUCCESS : EXIT_FAILURE;
}
