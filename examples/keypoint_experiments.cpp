// The detector experiments of issue 10 (arXiv 2011.03882, Sec. V-A): does
// proprioception help, how much of it is needed, and a contact sheet of
// detections. Every training is one job; jobs write one JSON result file each
// (atomically), and `summarise` builds tables and plots from whatever exists.
//
//   keypoint_experiments single [--object t|mug|box] [--keypoints K] [--multimodal]
//                               [--fusion feature-add|input-concat] [--proprio-share P]
//                               [--steps N] [--filters F] [--seed S] [--threads N] [--save FILE]
//                               [--kin-radius R] [--kin-anneal A] [--kin-map-share S] [--kin-map-warmup W]
//                               [--spatial-separation L] [--spatial-sigma S] [--sparsity L] [--arm-maps]
//                               [--rigidity W] [--rigidity-scale S] [--rigidity-pairs sequence|batch]
//                               [--rigidity-final W] [--rigidity-ramp-start F]
//                               [--metric-separation W]
//                               [--metric-separation-distance D] [--feature-map N] [--layers L] [--json FILE]
//   keypoint_experiments run --out DIR [--full] [--only A,B,...] [--shard i/N] [--steps N] [--threads N]
//                            [--trainings N]
//   keypoint_experiments summarise --out DIR [--markdown FILE] [--figures DIR]
//   keypoint_experiments sheet --out DIR [--object t] [--figures DIR] [SETTINGS]
//
// `run` without --full is the reduced sweep (11 jobs, K = 3, one seed); --full is
// K = 2, 3, 4 × T, mug, box × 5 seeds × {vision, multimodal} plus the fusion and
// proprioception-share jobs. --only A,B keeps the jobs whose id contains every one of
// the substrings (ids look like proprio_helps_t_K3_mm_feature-add_p100_s2), e.g.
// --full --only proprio_helps,_K3_ is the goal's K = 3 study over 5 seeds.
// --shard i/N then runs the kept jobs j with j mod N = i (0-based), e.g.
//   parallel keypoint_experiments run --out res --full --shard {}/4 ::: 0 1 2 3
// Jobs whose result file exists are skipped, so an interrupted sweep resumes.
// Every job self-checks its detector on its training frames without labels
// (perception::selfCheck: a keypoint on the robot, drifting, or without depth fails);
// --trainings N retrains a failed multimodal one from seed + 1000, seed + 2000, ... (N
// trainings at most; the vision-only baseline has no robot model, so it is trained once).

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/scoring.hpp"
#include "kinegrad/perception/self_check.hpp"
#include "kinegrad/perception/train_with_restarts.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/self_render.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/robots/iiwa14.hpp"

using namespace kinegrad;
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

struct Job {
  std::string experiment;  // "proprio_helps", "fusion", "proprio_share"
  std::string object = "t";
  int keypoints = 3;
  bool multimodal = false;
  perception::FusionVariant fusion = perception::FusionVariant::FeatureAdd;
  double proprio_share = 1.0;
  int seed = 1;

  std::string id() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s_%s_K%d_%s_%s_p%03d_s%d", experiment.c_str(), object.c_str(), keypoints,
                  multimodal ? "mm" : "vis", perception::toString(fusion), int(std::lround(100 * proprio_share)), seed);
    return buf;
  }
};

/// Defaults: the library's (perception::TrainDetectorOptions).
struct Settings {
  int steps = perception::TrainDetectorOptions{}.steps;
  int filters = perception::DetectorOptions{}.initial_filters;
  int layers_per_scale = perception::DetectorOptions{}.layers_per_scale;
  int feature_map_size = perception::DetectorOptions{}.feature_map_size;
  int batch_size = perception::TrainDetectorOptions{}.batch_size;
  double learning_rate = perception::TrainDetectorOptions{}.learning_rate;
  double sparsity = perception::TrainDetectorOptions{}.sparsity_weight;
  double separation = perception::TrainDetectorOptions{}.separation_weight;
  double spatial_separation = perception::TrainDetectorOptions{}.spatial_separation_weight;
  double spatial_sigma = perception::TrainDetectorOptions{}.spatial_separation_sigma;
  double kinematic = perception::TrainDetectorOptions{}.kinematic_weight;
  double kinematic_radius = perception::TrainDetectorOptions{}.kinematic_radius;
  double kinematic_anneal = perception::TrainDetectorOptions{}.kinematic_anneal;
  double kinematic_map_share = perception::TrainDetectorOptions{}.kinematic_map_share;
  double kinematic_map_warmup = perception::TrainDetectorOptions{}.kinematic_map_warmup;
  double rigidity = perception::TrainDetectorOptions{}.rigidity_weight;
  double rigidity_scale = perception::TrainDetectorOptions{}.rigidity_scale;
  perception::RigidityPairs rigidity_pairs = perception::TrainDetectorOptions{}.rigidity_pairs;
  double rigidity_final = perception::TrainDetectorOptions{}.rigidity_final_weight;
  double rigidity_ramp_start = perception::TrainDetectorOptions{}.rigidity_ramp_start;
  double metric_separation = perception::TrainDetectorOptions{}.metric_separation_weight;
  double metric_separation_distance = perception::TrainDetectorOptions{}.metric_separation_distance;
  bool arm_maps = perception::TrainDetectorOptions{}.arm_maps;
  int threads = 0;
  /// Trainings per job at most (--trainings): > 1 retrains from seed + 1000 a while the detector fails its
  /// self-check on the training frames (perception::trainDetectorWithRestarts). 1: train once.
  int trainings = 1;
  int train_sequences = 40;
  int test_sequences = 10;  // 10 × 25 = 250 held-out frames
};

std::vector<Job> jobList(bool full) {
  std::vector<Job> jobs;
  const std::vector<std::string> objects = {"t", "mug", "box"};
  const std::vector<int> ks = full ? std::vector<int>{2, 3, 4} : std::vector<int>{3};
  const int seeds = full ? 5 : 1;
  for (int K : ks)
    for (const auto& o : objects)
      for (int s = 1; s <= seeds; ++s)
        for (bool mm : {false, true}) {
          Job j;
          j.experiment = "proprio_helps";
          j.object = o;
          j.keypoints = K;
          j.multimodal = mm;
          j.seed = s;
          jobs.push_back(j);
        }
  for (int s = 1; s <= (full ? 3 : 1); ++s) {
    Job j;
    j.experiment = "fusion";
    j.multimodal = true;
    j.fusion = perception::FusionVariant::InputConcat;
    j.seed = s;
    jobs.push_back(j);
  }
  for (int s = 1; s <= (full ? 3 : 1); ++s)
    for (double p : {0.0, 0.25, 0.5, 0.75}) {  // 1.0 is the multimodal proprio_helps job
      Job j;
      j.experiment = "proprio_share";
      j.multimodal = true;
      j.proprio_share = p;
      j.seed = s;
      jobs.push_back(j);
    }
  return jobs;
}

scene::Scene objectScene(const std::string& object) { return scene::defaultIiwaScene(64, scene::makeObject(object)); }

/// Train and test sets of one object (cached per process).
const std::pair<Dataset, Dataset>& datasets(const std::string& object, const Settings& st) {
  static std::map<std::string, std::pair<Dataset, Dataset>> cache;
  auto it = cache.find(object);
  if (it != cache.end()) return it->second;
  const scene::Scene sc = objectScene(object);
  scene::CollectionOptions train;
  train.num_sequences = st.train_sequences;
  train.seed = 1000;
  train.render.noise_seed = 1;
  scene::CollectionOptions test = train;
  test.num_sequences = st.test_sequences;
  test.seed = 2000;  // held out: other start configurations
  test.render.noise_seed = 2;
  return cache.emplace(object, std::make_pair(scene::collectDataset(sc, train), scene::collectDataset(sc, test)))
      .first->second;
}

Json scoresJson(const perception::DetectorScores& s) {
  Json phi = Json::array();
  for (const auto& p : s.fixed_points_in_ee) phi.push_back({p.x(), p.y(), p.z()});
  return Json{{"on_object", s.on_object},         {"rigid_rms_px", s.rigid_rms_px},
              {"distinct_m", s.distinct_m},       {"centre_line_px", s.centre_line_px},
              {"centre_line_px_sd", s.centre_line_px_sd}, {"valid_depth", s.valid_depth},
              {"rigid_rms_px_per_keypoint", s.rigid_rms_px_per_keypoint}, {"fixed_points_in_ee", phi}};
}

perception::TrainDetectorOptions trainOptions(const Job& j, const Settings& st) {
  perception::TrainDetectorOptions o;
  o.network.num_keypoints = j.keypoints;
  o.network.initial_filters = st.filters;
  o.network.layers_per_scale = st.layers_per_scale;
  o.network.feature_map_size = st.feature_map_size;
  o.batch_size = st.batch_size;
  o.learning_rate = st.learning_rate;
  o.sparsity_weight = st.sparsity;
  o.separation_weight = st.separation;
  o.spatial_separation_weight = st.spatial_separation;
  o.spatial_separation_sigma = st.spatial_sigma;
  o.kinematic_weight = st.kinematic;
  o.kinematic_radius = st.kinematic_radius;
  o.kinematic_anneal = st.kinematic_anneal;
  o.kinematic_map_share = st.kinematic_map_share;
  o.kinematic_map_warmup = st.kinematic_map_warmup;
  o.rigidity_weight = j.multimodal ? st.rigidity : 0.0;
  o.rigidity_scale = st.rigidity_scale;
  o.rigidity_pairs = st.rigidity_pairs;
  o.rigidity_final_weight = j.multimodal ? st.rigidity_final : -1.0;
  o.rigidity_ramp_start = st.rigidity_ramp_start;
  o.metric_separation_weight = j.multimodal ? st.metric_separation : 0.0;
  o.metric_separation_distance = st.metric_separation_distance;
  o.arm_maps = st.arm_maps && j.multimodal;
  o.network.fusion = j.fusion;
  o.multimodal = j.multimodal;
  o.proprio_share = j.proprio_share;
  o.steps = st.steps;
  o.seed = std::uint64_t(j.seed);
  o.threads = st.threads;
  return o;
}

/// Trains and scores one job; returns its result document.
Json runJob(const Job& j, const Settings& st, const std::string& save_detector, bool verbose) {
  const auto& [train, test] = datasets(j.object, st);
  const Model<double> robot = robots::iiwa14();
  perception::TrainDetectorOptions o = trainOptions(j, st);
  if (verbose)
    o.progress = [](const perception::TrainProgress& p) {
      std::fprintf(stderr, "\rstep %d/%d  loss %.4f (rec %.4f spa %.4f sep %.4f kin %.4f rig %.4f)  %.1f img/s  ETA %.0f s   ",
                   p.step, p.steps, p.total, p.reconstruction, p.sparsity, p.separation, p.kinematic, p.rigidity,
                   p.images_per_second, p.eta_seconds);
      if (p.step == p.steps) std::fprintf(stderr, "\n");
    };
  const scene::Scene sc = objectScene(j.object);
  const perception::SelfRenderer self_render =
      scene::selfRenderer(sc.robot, sc.geometry, train.ee_link, train.camera(), train.far_plane);
  // Restarts for the multimodal detector only: the check uses the robot's model and visuals,
  // which the vision-only baseline (Minderer et al.) does not have. Its check is recorded.
  perception::RestartOptions ro;
  ro.max_attempts = j.multimodal ? st.trainings : 1;
  ro.on_check = [&](int a, std::uint64_t seed, const perception::SelfCheckReport& rep) {
    if (verbose || ro.max_attempts > 1)
      std::fprintf(stderr, "%s: attempt %d (seed %llu): self-check %s\n", j.id().c_str(), a + 1,
                   static_cast<unsigned long long>(seed), rep.summary().c_str());
  };
  perception::RestartResult rr = perception::trainDetectorWithRestarts(train, o, robot, self_render, ro);
  perception::TrainDetectorResult& r = rr.training;
  double seconds = 0;
  for (double t : rr.seconds) seconds += t;
  if (!save_detector.empty()) io::saveDetector(save_detector, r.detector);
  std::vector<int> all(test.samples.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = int(i);
  const PinholeCamera cam = test.camera();
  Json res{{"job", j.id()},
           {"experiment", j.experiment},
           {"object", j.object},
           {"keypoints", j.keypoints},
           {"multimodal", j.multimodal},
           {"fusion", perception::toString(j.fusion)},
           {"proprio_share", j.proprio_share},
           {"seed", j.seed},
           {"steps", o.steps},
           {"filters", o.network.initial_filters},
           {"layers_per_scale", o.network.layers_per_scale},
           {"feature_map_size", o.network.feature_map_size},
           {"learning_rate", o.learning_rate},
           {"loss_weights", {{"sparsity", o.sparsity_weight}, {"separation", o.separation_weight},
                              {"spatial_separation", o.spatial_separation_weight},
                              {"spatial_separation_sigma", o.spatial_separation_sigma},
                             {"kinematic", o.kinematic_weight},
                             {"kinematic_radius", o.kinematic_radius},
                             {"kinematic_anneal", o.kinematic_anneal},
                             {"kinematic_map_share", o.kinematic_map_share},
                             {"kinematic_map_warmup", o.kinematic_map_warmup},
                             {"rigidity", o.rigidity_weight},
                             {"rigidity_scale", o.rigidity_scale},
                             {"rigidity_pairs", perception::toString(o.rigidity_pairs)},
                             {"rigidity_final", o.rigidity_final_weight},
                             {"rigidity_ramp_start", o.rigidity_ramp_start},
                             {"metric_separation", o.metric_separation_weight},
                             {"metric_separation_distance", o.metric_separation_distance}}},
           {"arm_maps", o.arm_maps},
           {"batch_size", o.batch_size},
           {"train_frames", train.samples.size()},
           {"test_frames", test.samples.size()},
           {"seconds", seconds},
           {"status", optim::toString(r.status)},
           {"converged", r.converged()},
           {"message", r.message}};
  res["test_vision"] = scoresJson(perception::scoreDetections(perception::detectOnSamples(r.detector, test, all), cam));
  // The same scores on every 4th training frame. Of them, rigid and distinct need no labels
  // (joint angles, depth and the detections only): a user without ground truth can compute
  // them, e.g. to choose between detectors trained from several seeds.
  std::vector<int> some;
  for (size_t i = 0; i < train.samples.size(); i += 4) some.push_back(int(i));
  res["train_vision"] =
      scoresJson(perception::scoreDetections(perception::detectOnSamples(r.detector, train, some), train.camera()));
  // The label-free self-check of every attempt (the last one chosen unless none passed).
  Json attempts = Json::array();
  for (size_t a = 0; a < rr.checks.size(); ++a) {
    const perception::SelfCheckReport& c = rr.checks[a];
    Json on = Json::array(), rig = Json::array(), phi = Json::array(), failed = Json::array();
    for (const auto& k : c.keypoints) {
      failed.push_back({{"on_robot", k.on_robot}, {"drifting", k.drifting}, {"no_depth", k.no_depth}});
      on.push_back(k.on_robot_fraction);
      rig.push_back(k.rigid_rms_px);
      phi.push_back({k.fixed_point_in_ee.x(), k.fixed_point_in_ee.y(), k.fixed_point_in_ee.z()});
    }
    attempts.push_back({{"seed", rr.seeds[a]}, {"seconds", rr.seconds[a]}, {"passed", c.passed()},
                        {"summary", c.summary()}, {"on_robot_fraction", on}, {"rigid_rms_px", rig},
                        {"fixed_points_in_ee", phi}, {"failed", failed}});
  }
  res["self_check"] = {{"max_attempts", ro.max_attempts}, {"chosen", rr.chosen}, {"passed", rr.passed()},
                       {"attempts", attempts}};
  if (j.multimodal)
    res["test_with_kinematics"] =
        scoresJson(perception::scoreDetections(perception::detectOnSamples(r.detector, test, all, true), cam));
  Json curve = Json::array();
  for (const auto& p : r.history)
    curve.push_back({{"step", p.step}, {"total", p.total}, {"reconstruction", p.reconstruction},
                     {"sparsity", p.sparsity}, {"separation", p.separation}, {"kinematic", p.kinematic}});
  res["loss_curve"] = curve;
  return res;
}

// Command-line parsing (--help prints kUsage). Every command checks its arguments before any work (checkOptions): an
// option it does not know, a missing value or a stray word is a usage error (exit 2) naming it, so a
// misspelt option cannot silently run a 5-minute job with the default. Numbers must be the whole
// token ("6k" is not 6) and finite.
const char* const kUsage =
    "usage:\n"
    "  keypoint_experiments single [--object t|mug|box] [--keypoints K] [--multimodal]\n"
    "      [--fusion feature-add|input-concat] [--proprio-share P] [--seed S] [--save FILE] [--json FILE] [SETTINGS]\n"
    "  keypoint_experiments run --out DIR [--full] [--only A,B,...] [--shard i/N] [SETTINGS]\n"
    "  keypoint_experiments summarise --out DIR [--markdown FILE] [--figures DIR]\n"
    "  keypoint_experiments sheet --out DIR [--object t|mug|box] [--figures DIR] [SETTINGS]\n"
    "SETTINGS (the library's defaults otherwise): --steps N --filters F --threads N --layers L --feature-map N\n"
    "  --batch B --lr X --sparsity X --separation X --spatial-separation X --spatial-sigma X --kin-weight X\n"
    "  --kin-radius R --kin-anneal A --kin-map-share S --kin-map-warmup W --rigidity W --rigidity-scale S\n"
    "  --rigidity-pairs sequence|batch --rigidity-final W --rigidity-ramp-start F --metric-separation W\n"
    "  --metric-separation-distance D --arm-maps\n"
    "  --trainings N --train-sequences N\n"
    "Exit status: 0 ok, 1 a failed job or bad input, 2 bad usage (checked before any work).\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The options of each command: name, and whether it takes a value.
const std::vector<std::pair<std::string, bool>>& knownOptions(const std::string& cmd) {
  static const std::vector<std::pair<std::string, bool>> settings = {
      {"--steps", true},         {"--filters", true},        {"--threads", true},
      {"--layers", true},        {"--feature-map", true},    {"--batch", true},
      {"--lr", true},            {"--sparsity", true},       {"--separation", true},
      {"--spatial-separation", true}, {"--spatial-sigma", true}, {"--kin-weight", true},
      {"--kin-radius", true},    {"--kin-anneal", true},     {"--kin-map-share", true},
      {"--kin-map-warmup", true}, {"--rigidity", true},      {"--rigidity-scale", true},
      {"--rigidity-pairs", true}, {"--rigidity-final", true}, {"--rigidity-ramp-start", true},
      {"--metric-separation", true}, {"--metric-separation-distance", true}, {"--arm-maps", false},
      {"--trainings", true},     {"--train-sequences", true}};
  static const auto with = [](std::vector<std::pair<std::string, bool>> extra) {
    extra.insert(extra.end(), settings.begin(), settings.end());
    return extra;
  };
  static const std::map<std::string, std::vector<std::pair<std::string, bool>>> table = {
      {"single", with({{"--object", true},
                       {"--keypoints", true},
                       {"--multimodal", false},
                       {"--fusion", true},
                       {"--proprio-share", true},
                       {"--seed", true},
                       {"--save", true},
                       {"--json", true}})},
      {"run", with({{"--out", true}, {"--full", false}, {"--only", true}, {"--shard", true}})},
      {"summarise", {{"--out", true}, {"--markdown", true}, {"--figures", true}}},
      {"sheet", with({{"--out", true}, {"--object", true}, {"--figures", true}})}};  // the sheet rebuilds the data set
  return table.at(cmd);
}

void checkOptions(const std::vector<std::string>& a) {
  const auto& known = knownOptions(a[0]);
  for (size_t i = 1; i < a.size(); ++i) {
    const auto it = std::find_if(known.begin(), known.end(), [&](const auto& o) { return o.first == a[i]; });
    if (it == known.end())
      throw UsageError(a[i].rfind("--", 0) == 0 ? a[0] + ": unknown option " + a[i]
                                               : a[0] + ": unexpected argument '" + a[i] + "'");
    if (it->second) {
      if (i + 1 >= a.size()) throw UsageError(a[0] + ": " + a[i] + " needs a value");
      ++i;
    }
  }
}

std::string arg(const std::vector<std::string>& a, const std::string& name, const std::string& def = "") {
  for (size_t i = 0; i + 1 < a.size(); ++i)
    if (a[i] == name) return a[i + 1];
  return def;
}
bool flag(const std::vector<std::string>& a, const std::string& name) {
  return std::find(a.begin(), a.end(), name) != a.end();
}
// The value of option `name` as a number, `def` when it is absent: the whole token, finite, and for
// whole-number options within +-1e9.
double numberArg(const std::vector<std::string>& a, const std::string& name, double def, bool whole) {
  const auto it = std::find(a.begin(), a.end(), name);
  if (it == a.end() || it + 1 == a.end()) return def;
  const std::string& s = *(it + 1);
  char* end = nullptr;
  errno = 0;
  const double x = whole ? static_cast<double>(std::strtol(s.c_str(), &end, 10)) : std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(x) ||
      (whole && std::abs(x) > 1e9))
    throw UsageError(name + ": '" + s + "' is not a " + (whole ? "whole" : "finite") + " number");
  return x;
}
double realArg(const std::vector<std::string>& a, const std::string& name, double def) {
  return numberArg(a, name, def, false);
}
int intArg(const std::vector<std::string>& a, const std::string& name, int def) {
  return static_cast<int>(numberArg(a, name, def, true));
}

Settings settings(const std::vector<std::string>& a) {
  Settings st;
  st.steps = intArg(a, "--steps", st.steps);
  st.filters = intArg(a, "--filters", st.filters);
  st.threads = intArg(a, "--threads", 0);
  st.layers_per_scale = intArg(a, "--layers", st.layers_per_scale);
  st.feature_map_size = intArg(a, "--feature-map", st.feature_map_size);
  st.batch_size = intArg(a, "--batch", st.batch_size);
  st.learning_rate = realArg(a, "--lr", st.learning_rate);
  st.sparsity = realArg(a, "--sparsity", st.sparsity);
  st.separation = realArg(a, "--separation", st.separation);
  st.spatial_separation = realArg(a, "--spatial-separation", st.spatial_separation);
  st.spatial_sigma = realArg(a, "--spatial-sigma", st.spatial_sigma);
  st.kinematic = realArg(a, "--kin-weight", st.kinematic);
  st.kinematic_radius = realArg(a, "--kin-radius", st.kinematic_radius);
  st.kinematic_anneal = realArg(a, "--kin-anneal", st.kinematic_anneal);
  st.kinematic_map_share = realArg(a, "--kin-map-share", st.kinematic_map_share);
  st.kinematic_map_warmup = realArg(a, "--kin-map-warmup", st.kinematic_map_warmup);
  st.rigidity = realArg(a, "--rigidity", st.rigidity);
  st.rigidity_scale = realArg(a, "--rigidity-scale", st.rigidity_scale);
  if (const std::string p = arg(a, "--rigidity-pairs", perception::toString(st.rigidity_pairs)); p == "batch")
    st.rigidity_pairs = perception::RigidityPairs::Batch;
  else if (p == "sequence")
    st.rigidity_pairs = perception::RigidityPairs::Sequence;
  else
    throw UsageError("--rigidity-pairs: expected sequence or batch, got '" + p + "'");
  st.rigidity_final = realArg(a, "--rigidity-final", st.rigidity_final);
  st.rigidity_ramp_start = realArg(a, "--rigidity-ramp-start", st.rigidity_ramp_start);
  st.metric_separation = realArg(a, "--metric-separation", st.metric_separation);
  st.metric_separation_distance =
      realArg(a, "--metric-separation-distance", st.metric_separation_distance);
  if (flag(a, "--arm-maps")) st.arm_maps = true;
  st.trainings = intArg(a, "--trainings", st.trainings);
  if (st.trainings < 1) throw UsageError("--trainings must be >= 1, got " + std::to_string(st.trainings));
  st.train_sequences = intArg(a, "--train-sequences", st.train_sequences);
  return st;
}

void printScores(const char* what, const Json& s) {
  std::printf("  %-22s on object %5.1f %%  rigid %.2f px  distinct %.3f m  centre line %.2f ± %.2f px  valid depth %.0f %%\n",
              what, 100 * s["on_object"].get<double>(), s["rigid_rms_px"].get<double>(),
              s["distinct_m"].get<double>(), s["centre_line_px"].get<double>(), s["centre_line_px_sd"].get<double>(),
              100 * s["valid_depth"].get<double>());
}

int cmdSingle(const std::vector<std::string>& a) {
  Job j;
  j.experiment = "single";
  j.object = arg(a, "--object", "t");
  j.keypoints = intArg(a, "--keypoints", 3);
  j.multimodal = flag(a, "--multimodal");
  const std::string fusion = arg(a, "--fusion", "feature-add");
  if (fusion != "feature-add" && fusion != "input-concat")
    throw UsageError("single: --fusion: expected feature-add or input-concat, got '" + fusion + "'");
  j.fusion = fusion == "input-concat" ? perception::FusionVariant::InputConcat : perception::FusionVariant::FeatureAdd;
  j.proprio_share = realArg(a, "--proprio-share", 1.0);
  j.seed = intArg(a, "--seed", 1);
  const Settings st = settings(a);
  const auto t0 = std::chrono::steady_clock::now();
  datasets(j.object, st);
  const double tdata = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Json r = runJob(j, st, arg(a, "--save"), true);
  std::printf("%s: data %.1f s, training %.1f s (%s: %s)\n", j.id().c_str(), tdata, r["seconds"].get<double>(),
              r["status"].get<std::string>().c_str(), r["message"].get<std::string>().c_str());
  printScores("vision only:", r["test_vision"]);
  if (r.contains("test_with_kinematics")) printScores("with o_kin:", r["test_with_kinematics"]);
  if (!arg(a, "--json").empty()) kinegrad::detail::writeFileAtomic(arg(a, "--json"), r.dump(1) + "\n");
  return 0;
}

int cmdRun(const std::vector<std::string>& a) {
  const std::string out = arg(a, "--out");
  if (out.empty()) throw UsageError("run: --out DIR is required");
  int shard = 0, shards = 1;
  const std::string sh = arg(a, "--shard", "0/1");
  int used = 0;
  if (std::sscanf(sh.c_str(), "%d/%d%n", &shard, &shards, &used) != 2 || used != int(sh.size()) || shards < 1 ||
      shard < 0 || shard >= shards)
    throw UsageError("run: --shard expects i/N with 0 <= i < N, got '" + sh + "'");
  const Settings st = settings(a);
  fs::create_directories(fs::path(out) / "results");
  fs::create_directories(fs::path(out) / "detectors");
  std::vector<Job> jobs = jobList(flag(a, "--full"));
  const std::string only = arg(a, "--only");
  if (!only.empty()) {
    std::vector<std::string> parts;
    std::stringstream ss(only);
    for (std::string p; std::getline(ss, p, ',');)
      if (!p.empty()) parts.push_back(p);
    jobs.erase(std::remove_if(jobs.begin(), jobs.end(),
                              [&](const Job& j) {
                                const std::string id = j.id();
                                for (const auto& p : parts)
                                  if (id.find(p) == std::string::npos) return true;
                                return false;
                              }),
               jobs.end());
    if (jobs.empty()) throw UsageError("run: --only '" + only + "' matches no job of this sweep");
  }
  for (size_t i = size_t(shard); i < jobs.size(); i += size_t(shards)) {
    const Job& j = jobs[i];
    const fs::path file = fs::path(out) / "results" / (j.id() + ".json");
    if (fs::exists(file)) {
      std::fprintf(stderr, "[%zu/%zu] %s: done before, skipped\n", i + 1, jobs.size(), j.id().c_str());
      continue;
    }
    std::fprintf(stderr, "[%zu/%zu] %s\n", i + 1, jobs.size(), j.id().c_str());
    const Json r = runJob(j, st, (fs::path(out) / "detectors" / (j.id() + ".kgw")).string(), true);
    kinegrad::detail::writeFileAtomic(file.string(), r.dump(1) + "\n");
  }
  return 0;
}

// ---------------------------------------------------------------------------
// summarise

struct Stat {
  double mean = 0, sd = 0;
  int n = 0;
};
Stat stat(const std::vector<double>& v) {
  Stat s;
  s.n = int(v.size());
  if (v.empty()) return s;
  for (double x : v) s.mean += x / v.size();
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(s.sd / (v.size() - 1)) : 0.0;
  return s;
}
std::string pm(const Stat& s, const char* fmt = "%.2f") {
  if (s.n == 0) return "–";
  char a[64], b[64];
  std::snprintf(a, sizeof a, fmt, s.mean);
  std::snprintf(b, sizeof b, fmt, s.sd);
  return std::string(a) + " ± " + b;
}

/// The four scores of one test block, collected over seeds.
struct Metrics {
  std::vector<double> on, rig, dis, cl;
  void add(const Json& s) {
    on.push_back(100 * s["on_object"].get<double>());
    rig.push_back(s["rigid_rms_px"].get<double>());
    dis.push_back(100 * s["distinct_m"].get<double>());
    cl.push_back(s["centre_line_px"].get<double>());
  }
  /// "| on | rigid | distinct | centre line |" cells.
  std::string cells() const {
    return pm(stat(on), "%.1f") + " | " + pm(stat(rig)) + " | " + pm(stat(dis), "%.1f") + " | " + pm(stat(cl));
  }
};

std::vector<Json> loadResults(const std::string& out) {
  std::vector<Json> rs;
  const fs::path dir = fs::path(out) / "results";
  if (!fs::exists(dir)) return rs;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f);
    try {
      rs.push_back(Json::parse(in));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "summarise: skipping %s: %s\n", f.string().c_str(), e.what());
    }
  }
  return rs;
}

bool runGnuplot(const std::string& script) {
  const std::string path = (fs::temp_directory_path() / ("kg_plot_" + std::to_string(std::rand()) + ".gp")).string();
  {
    std::ofstream f(path);
    f << script;
  }
  const int rc = std::system(("gnuplot " + path + " 2>&1").c_str());
  fs::remove(path);
  return rc == 0;
}

int cmdSummarise(const std::vector<std::string>& a) {
  const std::string out = arg(a, "--out");
  if (out.empty()) throw UsageError("summarise: --out DIR is required");
  const std::string markdown = arg(a, "--markdown", (fs::path(out) / "experiments_detector.md").string());
  const std::string figures = arg(a, "--figures", (fs::path(out) / "figures").string());
  fs::create_directories(figures);
  const std::vector<Json> rs = loadResults(out);
  std::ostringstream md;
  md << "<!-- generated by `keypoint_experiments summarise --out " << out << "` from " << rs.size()
     << " result files -->\n\n";

  // Table 1: vision-only vs multimodal per (object, K), mean ± sd over seeds, vision-only test.
  md << "### Does proprioception help? (held-out frames, detection from vision alone)\n\n"
        "| object | K | detector | seeds | on object (%) | rigid (px) | distinct (cm) | centre line (px) | train (s) |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream bar_data;
  const std::string kMissing = " NaN NaN NaN NaN NaN NaN NaN NaN";
  for (const std::string obj : {"t", "mug", "box"})
    for (int K : {2, 3, 4}) {
      std::string row[2];
      bool have_row = false;
      for (bool mm : {false, true}) {
        Metrics v;
        std::vector<double> sec;
        for (const Json& r : rs) {
          if (r["experiment"] != "proprio_helps" || r["object"] != obj || r["keypoints"] != K || r["multimodal"] != mm)
            continue;
          v.add(r["test_vision"]);
          sec.push_back(r["seconds"].get<double>());
        }
        if (v.on.empty()) continue;
        md << "| " << obj << " | " << K << " | " << (mm ? "multimodal" : "vision-only") << " | " << v.on.size()
           << " | " << v.cells() << " | " << pm(stat(sec), "%.0f") << " |\n";
        for (const std::vector<double>* m : {&v.on, &v.rig, &v.dis, &v.cl}) {
          row[mm ? 1 : 0] += " " + std::to_string(stat(*m).mean) + " " + std::to_string(stat(*m).sd);
        }
        have_row = true;
      }
      if (have_row)  // label, then (mean, sd) of on/rigid/distinct/centre line for vision-only, then multimodal
        bar_data << "\"" << obj << " K=" << K << "\"" << (row[0].empty() ? kMissing : row[0])
                 << (row[1].empty() ? kMissing : row[1]) << "\n";
    }

  // Tables 2 and 3 compare like with like: the multimodal proprio_helps jobs stand in for the
  // feature-add fusion and the 100 % share only on the seeds the fusion and share jobs were run with.
  auto seedsOf = [&](const std::string& experiment) {
    std::set<int> seeds;
    for (const Json& r : rs)
      if (r["experiment"] == experiment) seeds.insert(r["seed"].get<int>());
    return seeds;
  };
  const std::set<int> fusion_seeds = seedsOf("fusion"), share_seeds = seedsOf("proprio_share");
  auto pairedWith = [](const Json& r, const std::set<int>& seeds) {
    return r["experiment"] != "proprio_helps" || seeds.empty() || seeds.count(r["seed"].get<int>()) > 0;
  };

  // Table 2: fusion variants (multimodal, T, K = 3).
  md << "\n### Fusion of o_kin: feature-map addition vs input concatenation (T, K = 3, multimodal)\n\n"
        "| fusion | seeds | on object (%) | rigid (px) | distinct (cm) | centre line (px) | on object with o_kin (%) |\n"
        "|---|---|---|---|---|---|---|\n";
  for (const std::string fu : {"feature-add", "input-concat"}) {
    Metrics v;
    std::vector<double> onk;
    for (const Json& r : rs) {
      if (!r["multimodal"].get<bool>() || r["object"] != "t" || r["keypoints"] != 3 || r["fusion"] != fu ||
          r["proprio_share"].get<double>() != 1.0 || !pairedWith(r, fusion_seeds))
        continue;
      v.add(r["test_vision"]);
      onk.push_back(100 * r["test_with_kinematics"]["on_object"].get<double>());
    }
    if (v.on.empty()) continue;
    md << "| " << fu << " | " << v.on.size() << " | " << v.cells() << " | " << pm(stat(onk), "%.1f") << " |\n";
  }

  // Table 3: proprioception share, tested without and with o_kin.
  md << "\n### How much proprioception is needed? (T, K = 3, feature-add; tested without / with o_kin)\n\n"
        "| share (%) | seeds | on object (%) | rigid (px) | distinct (cm) | centre line (px) | with o_kin: on object (%) | with o_kin: rigid (px) | with o_kin: centre line (px) |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream share_data;
  for (double p : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    Metrics v, k;
    for (const Json& r : rs) {
      if (!r["multimodal"].get<bool>() || r["object"] != "t" || r["keypoints"] != 3 || r["fusion"] != "feature-add" ||
          std::abs(r["proprio_share"].get<double>() - p) > 1e-9 || !pairedWith(r, share_seeds))
        continue;
      v.add(r["test_vision"]);
      k.add(r["test_with_kinematics"]);
    }
    if (v.on.empty()) continue;
    md << "| " << int(std::lround(100 * p)) << " | " << v.on.size() << " | " << v.cells() << " | "
       << pm(stat(k.on), "%.1f") << " | " << pm(stat(k.rig)) << " | " << pm(stat(k.cl)) << " |\n";
    const std::vector<double>&on = v.on, &onk = k.on, &cl = v.cl, &clk = k.cl;
    share_data << 100 * p << " " << stat(on).mean << " " << stat(on).sd << " " << stat(onk).mean << " "
               << stat(onk).sd << " " << stat(cl).mean << " " << stat(cl).sd << " " << stat(clk).mean << " "
               << stat(clk).sd << "\n";
  }

  // Table 4: choosing among seeds without labels. Of m detectors trained from different seeds,
  // keep the one whose keypoints are most rigid on (every 4th) training frame: rigid needs the
  // joint angles, the depth and the detections, no labels. Expected held-out scores of that
  // choice, averaged over every m-subset of the seeds run (m = 1: the plain mean over seeds).
  std::ostringstream sel;
  for (const std::string obj : {"t", "mug", "box"})
    for (int K : {2, 3, 4})
      for (bool mm : {false, true}) {
        std::vector<const Json*> g;
        for (const Json& r : rs)
          if (r["experiment"] == "proprio_helps" && r["object"] == obj && r["keypoints"] == K &&
              r["multimodal"] == mm && r.contains("train_vision"))
            g.push_back(&r);
        const int n = int(g.size());
        if (n < 2) continue;
        for (int m = 1; m <= std::min(n, 3); ++m) {
          Metrics v;
          std::vector<int> idx(static_cast<size_t>(m));
          for (int i = 0; i < m; ++i) idx[size_t(i)] = i;
          while (true) {  // every m-subset of the n seeds, in lexicographic order
            const Json* best = g[size_t(idx[0])];
            for (int i : idx)
              if ((*g[size_t(i)])["train_vision"]["rigid_rms_px"].get<double>() <
                  (*best)["train_vision"]["rigid_rms_px"].get<double>())
                best = g[size_t(i)];
            v.add((*best)["test_vision"]);
            int i = m - 1;
            while (i >= 0 && idx[size_t(i)] == n - m + i) --i;
            if (i < 0) break;
            ++idx[size_t(i)];
            for (int j = i + 1; j < m; ++j) idx[size_t(j)] = idx[size_t(j - 1)] + 1;
          }
          sel << "| " << obj << " | " << K << " | " << (mm ? "multimodal" : "vision-only") << " | " << n << " | "
              << (m == 1 ? std::string("1 (no choice)") : std::to_string(m)) << " | " << v.on.size() << " | "
              << v.cells() << " |\n";
        }
      }
  if (!sel.str().empty())
    md << "\n### Choosing among seeds without labels (keep the detector most rigid on training frames)\n\n"
          "Of m detectors trained from different seeds, the one with the lowest rigid score on every 4th training "
          "frame is kept (no labels needed). Held-out scores of that choice, mean ± sd over every m-subset of the "
          "seeds run.\n\n"
          "| object | K | detector | seeds run | m | subsets | on object (%) | rigid (px) | distinct (cm) | "
          "centre line (px) |\n|---|---|---|---|---|---|---|---|---|---|\n"
       << sel.str();

  // Table 5: the label-free self-check (perception::selfCheck on the training frames) and, with
  // --trainings N, how many trainings it took.
  std::ostringstream chk;
  for (const std::string obj : {"t", "mug", "box"})
    for (int K : {2, 3, 4})
      for (bool mm : {false, true}) {
        int jobs = 0, first_passed = 0, chosen_passed = 0, trainings = 0, on_robot = 0, drifting = 0, no_depth = 0;
        int max_attempts = 1;
        for (const Json& r : rs) {
          if (r["experiment"] != "proprio_helps" || r["object"] != obj || r["keypoints"] != K ||
              r["multimodal"] != mm || !r.contains("self_check"))
            continue;
          const Json& c = r["self_check"];
          ++jobs;
          max_attempts = std::max(max_attempts, c["max_attempts"].get<int>());
          first_passed += c["attempts"][0]["passed"].get<bool>() ? 1 : 0;
          chosen_passed += c["passed"].get<bool>() ? 1 : 0;
          trainings += int(c["attempts"].size());
          for (const Json& a : c["attempts"]) {
            if (a.contains("failed")) {  // per keypoint: on_robot, drifting, no_depth
              for (const Json& k : a["failed"]) {
                on_robot += k["on_robot"].get<bool>() ? 1 : 0;
                drifting += k["drifting"].get<bool>() ? 1 : 0;
                no_depth += k["no_depth"].get<bool>() ? 1 : 0;
              }
              continue;
            }
            // Result files of session 23 have only SelfCheckReport::summary(), which names each
            // failing keypoint once per reason.
            auto count = [](const std::string& text, const std::string& what) {
              int n = 0;
              for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
              return n;
            };
            const std::string sm = a["summary"].get<std::string>();
            on_robot += count(sm, "on the robot");
            drifting += count(sm, "not rigid");
            no_depth += count(sm, "without depth");
          }
        }
        if (jobs == 0) continue;
        chk << "| " << obj << " | " << K << " | " << (mm ? "multimodal" : "vision-only") << " | " << jobs << " | "
            << max_attempts << " | " << first_passed << " / " << jobs << " | " << trainings << " | "
            << chosen_passed << " / " << jobs << " | " << on_robot << " / " << drifting << " / " << no_depth
            << " |\n";
      }
  if (!chk.str().empty())
    md << "\n### The self-check on the training frames (no labels), and restarts\n\n"
          "perception::selfCheck on every 4th training frame: a keypoint fails when its pixel shows the robot "
          "itself (its self-rendering at the frame's joint angles) on most frames, when it is not rigid to the "
          "end-effector, or when it has no depth. With --trainings N a failed multimodal detector is retrained "
          "from seed + 1000, + 2000, ... (N trainings at most); the held-out tables above score the detector "
          "kept.\n\n"
          "| object | K | detector | jobs | trainings allowed | first training passed | trainings run | kept "
          "detector passed | failing keypoints seen: on the robot / drifting / no depth |\n"
          "|---|---|---|---|---|---|---|---|---|\n"
       << chk.str();

  // Plots (gnuplot pngcairo).
  const std::string bars_file = (fs::path(figures) / "detector_bars.dat").string();
  const std::string share_file = (fs::path(figures) / "detector_share.dat").string();
  const std::string curves_file = (fs::path(figures) / "detector_curves.dat").string();
  kinegrad::detail::writeFileAtomic(bars_file, bar_data.str());
  kinegrad::detail::writeFileAtomic(share_file, share_data.str());
  std::ostringstream curves;
  int curve_blocks = 0;
  std::string curve_titles;
  for (const Json& r : rs) {
    if (r["experiment"] != "proprio_helps" || r["keypoints"] != 3 || r["seed"] != 1) continue;
    for (const Json& p : r["loss_curve"]) curves << p["step"].get<int>() << " " << p["total"].get<double>() << "\n";
    curves << "\n\n";
    curve_titles += (curve_titles.empty() ? "" : " ") + r["object"].get<std::string>() +
                    (r["multimodal"].get<bool>() ? "-multimodal" : "-vision");
    ++curve_blocks;
  }
  kinegrad::detail::writeFileAtomic(curves_file, curves.str());
  const std::string common = "set terminal pngcairo size 1100,420 font 'DejaVu Sans,11'\nset grid ytics\n"
                             "set style data histogram\nset style histogram errorbars gap 1 lw 1\n"
                             "set style fill solid 0.8 border -1\nset key top left\n";
  bool ok = true;
  // Columns: 2..9 vision-only (mean, sd) × 4 metrics, 10..17 multimodal.
  const char* metrics[4][3] = {{"on_object", "keypoints on the object (%)", "2"},
                               {"rigid", "rigid: RMS reprojection of the fixed point (px)", "4"},
                               {"distinct", "distinct: min distance between fixed points (cm)", "6"},
                               {"centre_line", "distance to the centre line (px)", "8"}};
  for (const auto& m : metrics) {
    std::ostringstream gp;
    gp << common << "set output '" << (fs::path(figures) / (std::string("detector_") + m[0] + ".png")).string()
       << "'\nset ylabel '" << m[1] << "'\nset title '" << m[1]
       << ": vision-only vs multimodal, mean ± sd over seeds (held-out frames)'\nset yrange [0:*]\n"
       << "plot '" << bars_file << "' using " << m[2] << ":" << (std::stoi(m[2]) + 1)
       << ":xtic(1) title 'vision-only' lc rgb '#888888', '' using " << (std::stoi(m[2]) + 8) << ":"
       << (std::stoi(m[2]) + 9) << " title 'multimodal' lc rgb '#d95f02'\n";
    ok = runGnuplot(gp.str()) && ok;
  }
  if (!share_data.str().empty()) {
    std::ostringstream gp;
    gp << "set terminal pngcairo size 1100,420 font 'DejaVu Sans,11'\nset grid\nset output '"
       << (fs::path(figures) / "detector_share.png").string()
       << "'\nset multiplot layout 1,2 title 'How much proprioception is needed? (T, K = 3)'\n"
          "set xlabel 'training samples with joint angles (%)'\nset xrange [-5:105]\nset key bottom right\n"
          "set ylabel 'keypoints on the object (%)'\nset yrange [0:105]\n"
          "plot '"
       << share_file << "' using 1:2:3 with yerrorlines lw 2 title 'tested without o_kin', '' using 1:4:5 with "
       << "yerrorlines lw 2 dt 2 title 'tested with o_kin'\nset ylabel 'distance to the centre line (px)'\n"
       << "set yrange [0:*]\nset key top right\nplot '" << share_file
       << "' using 1:6:7 with yerrorlines lw 2 title 'tested without o_kin', '' using 1:8:9 with yerrorlines lw 2 "
          "dt 2 title 'tested with o_kin'\nunset multiplot\n";
    ok = runGnuplot(gp.str()) && ok;
  }
  if (curve_blocks > 0) {
    std::ostringstream gp;
    gp << "set terminal pngcairo size 1100,420 font 'DejaVu Sans,11'\nset grid\nset output '"
       << (fs::path(figures) / "detector_loss.png").string()
       << "'\nset title 'training loss (K = 3, seed 1; mean per report period)'\nset xlabel 'Adam step'\n"
          "set ylabel 'total loss'\nset logscale y\nset key top right\ntitles = '"
       << curve_titles << "'\nplot for [i=0:" << curve_blocks - 1 << "] '" << curves_file
       << "' index i using 1:2 with lines lw 2 title word(titles, i+1)\n";
    ok = runGnuplot(gp.str()) && ok;
  }
  kinegrad::detail::writeFileAtomic(markdown, md.str());
  std::printf("%s\nwrote %s and plots in %s%s\n", md.str().c_str(), markdown.c_str(), figures.c_str(),
              ok ? "" : " (gnuplot failed or missing: scripts/install_deps.sh --experiments)");
  return 0;
}

// ---------------------------------------------------------------------------
// sheet: multimodal top row, vision-only bottom row, on test frames

RgbImage drawDetections(const Sample& s, const std::vector<perception::DetectedKeypoint>& kps, int f) {
  static const scene::Rgb colours[4] = {{255, 40, 40}, {40, 120, 255}, {255, 230, 0}, {0, 230, 120}};
  RgbImage img = scene::upscale(s.rgb, f);
  auto px = [f](double u) { return (u + 0.5) * f - 0.5; };
  for (size_t k = 0; k < kps.size(); ++k) scene::drawMarker(img, px(kps[k].u), px(kps[k].v), f + 1, colours[k % 4]);
  return img;
}

int cmdSheet(const std::vector<std::string>& a) {
  const std::string out = arg(a, "--out");
  if (out.empty()) throw UsageError("sheet: --out DIR is required");
  const std::string object = arg(a, "--object", "t");
  const std::string figures = arg(a, "--figures", (fs::path(out) / "figures").string());
  fs::create_directories(figures);
  Job mm, vis;
  mm.experiment = vis.experiment = "proprio_helps";
  mm.object = vis.object = object;
  mm.multimodal = true;
  const fs::path dm = fs::path(out) / "detectors" / (mm.id() + ".kgw"), dv = fs::path(out) / "detectors" / (vis.id() + ".kgw");
  if (!fs::exists(dm) || !fs::exists(dv))
    throw std::runtime_error("sheet: run the jobs " + mm.id() + " and " + vis.id() + " first (keypoint_experiments run)");
  perception::KeypointDetector det_mm = io::loadDetector(dm.string());
  perception::KeypointDetector det_vis = io::loadDetector(dv.string());
  const Settings st = settings(a);
  const Dataset& test = datasets(object, st).second;
  std::vector<RgbImage> top, bottom;
  for (int seq = 0; seq < 8 && seq < test.numSequences(); ++seq) {
    const Sample& s = test.samples[size_t(seq * 25 + 12)];
    top.push_back(drawDetections(s, det_mm.detect(s.rgb, s.depth), 3));
    bottom.push_back(drawDetections(s, det_vis.detect(s.rgb, s.depth), 3));
  }
  std::vector<RgbImage> tiles = top;
  tiles.insert(tiles.end(), bottom.begin(), bottom.end());
  const std::string file = (fs::path(figures) / ("detector_sheet_" + object + ".png")).string();
  io::writePng(file, scene::contactSheet(tiles, int(top.size())));
  std::printf("wrote %s (top: multimodal, bottom: vision-only; held-out frames)\n", file.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv + 1, argv + argc);
  const std::string cmd = a.empty() ? "" : a[0];
  const bool help = std::find(a.begin(), a.end(), "--help") != a.end() || std::find(a.begin(), a.end(), "-h") != a.end();
  const bool known = cmd == "single" || cmd == "run" || cmd == "summarise" || cmd == "sheet";
  if (help || !known) {
    std::fprintf(help ? stdout : stderr, "%s", kUsage);
    return help ? 0 : 2;
  }
  try {
    checkOptions(a);
    if (cmd == "single") return cmdSingle(a);
    if (cmd == "run") return cmdRun(a);
    if (cmd == "summarise") return cmdSummarise(a);
    return cmdSheet(a);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "keypoint_experiments %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keypoint_experiments: %s\n", e.what());
    return 1;
  }
}
