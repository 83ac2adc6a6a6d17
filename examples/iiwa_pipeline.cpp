// The paper's pipeline (arXiv 2011.03882) end to end on the built-in default
// scene — the KUKA iiwa14 holding the T object — with no ground truth in the
// loop: collect data with the paper's protocol, train the multimodal keypoint
// detector, detect keypoints on the regression set, regress the virtual links
// (the extended body schema) robustly, detect the keypoints of a goal *image*,
// plan a placing motion with gradients (T = 10), execute it in the scene, detect
// the keypoints on the final image; then notice a re-grasp from the schema's
// residuals, re-learn φ from a few new frames and place again.
//
//   iiwa_pipeline [OUT_DIR] [SEED] [--detector-steps N] [--detector-feature-map N]
//                 [--detector-trainings N] [--ground-truth-keypoints]   (defaults: . 1, the detector)
//
// The default (and scripts/main.sh) is the detector mode (6000 detector steps unless
// --detector-steps N; `--detector` names it explicitly). It runs end to end in about 6
// minutes and, with today's phase-1 detector, misses its placing and re-grasp goals
// (docs/pipeline.md, issue 11): it then prints FAIL lines and exits 1.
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

// The stages live in examples/iiwa_pipeline/ (one translation unit each, see stages.hpp); this
// file parses the arguments, sequences the stages, checks the goals and prints the summary.

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "iiwa_pipeline/stages.hpp"
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/schema/grasp_change.hpp"

using namespace kinegrad;
using namespace kinegrad_examples;
using namespace kinegrad_examples::pipeline;

namespace {

struct Args {
  std::string out = ".";
  std::uint64_t seed = 1;
  bool ground_truth = false;  // --ground-truth-keypoints: the earlier variant, for comparison
  int detector_steps = 6000;  // as placing_table's (examples/placing_table/stages.hpp); 0: the library's default
  int detector_feature_map = 0;  // heat-map side of the detector; 0: the library's default (16)
  int detector_trainings = 3;    // at most, while the detector's self-check fails (perception::trainDetectorWithRestarts)
};

/// A whole non-negative decimal integer, or exit 2 naming the option (no silent 0 from atoi).
int parseCount(const char* option, const char* text, int max) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || errno != 0 || v < 0 || v > max) {
    std::fprintf(stderr, "iiwa_pipeline: %s expects an integer in 0..%d, got '%s'\n", option, max, text);
    std::exit(2);
  }
  return int(v);
}

Args parseArgs(int argc, char** argv) {
  Args a;
  int positional = 0;
  std::string detector_option;  // the first detector option given (they mean nothing with ground truth)
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    if (s.rfind("--detector", 0) == 0 && detector_option.empty()) detector_option = s;
    if (s == "--ground-truth-keypoints") {
      a.ground_truth = true;
    } else if (s == "--detector") {
      // The default mode, named.
    } else if (s == "--detector-steps" && i + 1 < argc) {
      a.detector_steps = parseCount("--detector-steps", argv[++i], 10000000);
    } else if (s == "--detector-feature-map" && i + 1 < argc) {
      a.detector_feature_map = parseCount("--detector-feature-map", argv[++i], kImageSize);
      // Checked here, before the data collection, by the detector's own rule (DetectorOptions::validate).
      if (a.detector_feature_map != 0) {
        const std::string err = detectorFeatureMapError(kImageSize, a.detector_feature_map);
        if (!err.empty()) {
          std::fprintf(stderr, "iiwa_pipeline: --detector-feature-map %d: %s (0: the library's default)\n",
                       a.detector_feature_map, err.c_str());
          std::exit(2);
        }
      }
    } else if (s == "--detector-trainings" && i + 1 < argc) {
      a.detector_trainings = parseCount("--detector-trainings", argv[++i], 100);
      if (a.detector_trainings < 1) {
        std::fprintf(stderr, "iiwa_pipeline: --detector-trainings expects an integer in 1..100, got 0\n");
        std::exit(2);
      }
    } else if (s == "--help" || s == "-h") {
      std::printf("usage: iiwa_pipeline [OUT_DIR] [SEED] [--detector-steps N] [--detector-feature-map N] "
                  "[--detector-trainings N] [--ground-truth-keypoints]\n"
                  "  keypoints from the trained detector (the default; --detector says so explicitly), or from\n"
                  "  the scene's ground truth plus noise with --ground-truth-keypoints (for comparison)\n");
      std::exit(0);
    } else if (!s.empty() && s[0] == '-') {
      std::fprintf(stderr, "iiwa_pipeline: unknown option '%s'\n", s.c_str());
      std::exit(2);
    } else if (positional == 0) {
      a.out = s;
      ++positional;
    } else if (positional == 1) {
      char* end = nullptr;
      errno = 0;
      a.seed = std::strtoull(s.c_str(), &end, 10);
      if (end == s.c_str() || *end != '\0' || errno != 0 || s[0] == '-') {
        std::fprintf(stderr, "iiwa_pipeline: SEED expects a non-negative whole number, got '%s'\n", s.c_str());
        std::exit(2);
      }
      ++positional;
    } else {
      std::fprintf(stderr, "iiwa_pipeline: unexpected argument '%s'\n", s.c_str());
      std::exit(2);
    }
  }
  if (a.ground_truth && !detector_option.empty()) {
    std::fprintf(stderr, "iiwa_pipeline: %s and --ground-truth-keypoints: the ground-truth variant trains no detector\n",
                 detector_option.c_str());
    std::exit(2);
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
    std::shared_ptr<perception::KeypointDetector> detector;
    if (!args.ground_truth) {
      std::string summary;
      detector = trainPipelineDetector(ds, sc, seed, args.detector_steps, args.detector_feature_map,
                                       args.detector_trainings, out + "/detector.kgw", summary);
      row("detector training", "%s", summary.c_str());
    }
    KeypointSource source(detector, seed);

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
    const double depth_sigma = source.usesDetector() ? 0.02 : kSigmaDepth;
    SchemaFit fit = fitSchema(sc, fit_frames, depth_sigma);
    const double t_fit = fit.seconds;
    for (int k = 0; k < K; ++k) fit.links.names.push_back("kp" + std::to_string(k));
    const std::vector<double> err = predictionErrors(sc.robot, sc.camera, fit.links, held_out);
    std::printf("\n4. virtual-link regression on %s from %zu frames: %s after %d iterations (%.3f s), rms pixel error "
                "%.3f px, %zu samples flagged as outliers\n",
                sc.eeLinkName().c_str(), fit_frames.size(), optim::toString(fit.status), fit.iterations,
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
                  run.goal(0, k), run.goal(1, k), run.predicted(0, k),
                  run.predicted(1, k), run.final_kp(0, k), run.final_kp(1, k));
    row("placing", "paper's metric %.3f px RMSE, ground truth %.3f px RMSE (64x64); predicted max %.3f px",
        run.paper_rmse, run.truth_rmse, run.max_pixel_error);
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
    SchemaFit fit_re = fitSchema(sc_re, fresh, depth_sigma, &links.phi);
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
