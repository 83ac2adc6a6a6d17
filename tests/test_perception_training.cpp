// The keypoint detector trained on the scene (include/kinegrad/perception/detector.hpp's
// trainDetector): what the kinematic map and loss do to the keypoints, seeding, and the
// training's input checks. Its own translation unit: trainDetector is the heaviest function
// the detector has to compile, and test_perception.cpp (detection, files, scores, the CLI)
// with it needed 2.5 GB of compiler memory under ASan (docs/benchmarks.md).
//
// The trainings here are tiny (32×32 images, 8 filters, 300 steps) so the file stays fast in
// Release and under the sanitizers.

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_URDF)

#include <cmath>
#include <cstdint>
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/scoring.hpp"
#include "kinegrad/perception/self_check.hpp"
#include "kinegrad/perception/train_with_restarts.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/self_render.hpp"
#include "support/scene_dataset.hpp"

using namespace kinegrad;
using namespace kinegrad::perception;

namespace {

constexpr std::uint64_t kSeed = 20201106;

TrainDetectorOptions tinyTraining(int size, bool multimodal) {
  TrainDetectorOptions o;
  o.network.image_size = size;
  o.network.feature_map_size = size / 4;
  o.network.initial_filters = 8;
  o.network.layers_per_scale = 0;
  o.network.num_keypoints = 3;
  o.multimodal = multimodal;
  o.steps = 300;
  o.batch_size = 4;
  o.learning_rate = 3e-3;
  o.clip_norm = 10;
  o.sparsity_weight = 0.01;
  o.kinematic_weight = 10.0;
  o.kinematic_depth_scale = 1.0;
  o.kinematic_radius = 0.0;  // the paper's L_kin (the hinge has its own test in test_perception_gradients.cpp)
  o.kinematic_map_share = 1.0;  // o_kin on every sample with joint angles (the library's default is 0.5)
  o.rigidity_weight = 0.0;      // the paper's losses only (the rigidity loss is checked below)
  o.seed = kSeed;
  o.progress_every = 25;
  return o;
}

DetectorScores scores(KeypointDetector& det, const Dataset& test, bool with_kinematics = false) {
  std::vector<int> all(test.samples.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = int(i);
  return scoreDetections(detectOnSamples(det, test, all, with_kinematics), test.camera());
}

}  // namespace

TEST_CASE("perception: the kinematic map and loss move keypoints onto the object where vision-only does not",
          "[perception][train]") {
  const int S = 32;
  const Dataset train = kgtest::smallSceneDataset(S, 12, 11), test = kgtest::smallSceneDataset(S, 4, 99);
  const Model<double> robot = robots::iiwa14();
  std::vector<TrainProgress> reports;
  TrainDetectorOptions vo = tinyTraining(S, false);
  vo.progress = [&](const TrainProgress& p) { reports.push_back(p); };
  TrainDetectorResult vis = trainDetector(train, vo, &robot);
  TrainDetectorResult mm = trainDetector(train, tinyTraining(S, true), &robot);
  // Progress: every 25 steps, with throughput and a shrinking ETA.
  REQUIRE(reports.size() == 12);
  CHECK(reports.back().step == 300);
  CHECK(reports.front().images_per_second > 0);
  CHECK(reports.back().eta_seconds == 0);
  CHECK(reports.front().kinematic == 0);
  CHECK(mm.history.front().kinematic > 0);
  CHECK(mm.history.back().kinematic < mm.history.front().kinematic);
  // Measured (seeded): vision-only centre line 17.4 px, rigid 11.5 px; multimodal from vision alone
  // 6.1 px and 4.7 px, with o_kin 4.3 px. A zero or sign-flipped kinematic term stays at the vision-only level.
  const DetectorScores sv = scores(vis.detector, test), sm = scores(mm.detector, test),
                       sk = scores(mm.detector, test, true);
  INFO("centre line: vision-only " << sv.centre_line_px << " px, multimodal " << sm.centre_line_px
                                   << " px, with o_kin " << sk.centre_line_px << " px");
  INFO("rigid: vision-only " << sv.rigid_rms_px << " px, multimodal " << sm.rigid_rms_px << " px");
  CHECK(sm.centre_line_px < 0.5 * sv.centre_line_px);
  CHECK(sm.rigid_rms_px < 0.6 * sv.rigid_rms_px);
  CHECK(sk.centre_line_px < 0.5 * sv.centre_line_px);
  // At test time the multimodal detector runs from vision alone: o_kin changes little.
  CHECK(std::abs(sk.centre_line_px - sm.centre_line_px) < 0.5 * sm.centre_line_px);
  // o_kin dropout: with kinematic_map_share = 0 the encoder never sees o_kin, yet L_kin still
  // applies to every sample with joint angles, so it alone must move the keypoints (measured,
  // seeded: centre line 4.1 px against the vision-only 17.7 px).
  TrainDetectorOptions nomap = tinyTraining(S, true);
  nomap.kinematic_map_share = 0.0;
  TrainDetectorResult md = trainDetector(train, nomap, &robot);
  const DetectorScores sd = scores(md.detector, test);
  INFO("kinematic_map_share 0: centre line " << sd.centre_line_px << " px");
  CHECK(md.history.front().kinematic > 0);
  CHECK(md.history.back().kinematic < md.history.front().kinematic);
  CHECK(sd.centre_line_px < 0.5 * sv.centre_line_px);
  // Seeded: the same options give the same detector.
  TrainDetectorOptions again = tinyTraining(S, true);
  again.steps = 20;
  TrainDetectorResult a = trainDetector(train, again, &robot), b = trainDetector(train, again, &robot);
  const auto& s0 = test.samples[0];
  const auto ka = a.detector.detect(s0.rgb, s0.depth), kb = b.detector.detect(s0.rgb, s0.depth);
  for (size_t k = 0; k < ka.size(); ++k) CHECK(ka[k].u == kb[k].u);
  // Arm maps (training-only decoder input, one channel per link and frame): the same seeded
  // run, a different training signal, hence a different detector of the same shape.
  again.arm_maps = true;
  TrainDetectorResult c = trainDetector(train, again, &robot);
  REQUIRE(c.status != optim::Status::NonFiniteCost);
  CHECK(c.history.back().reconstruction != a.history.back().reconstruction);
  const auto kc = c.detector.detect(s0.rgb, s0.depth);
  REQUIRE(kc.size() == ka.size());
  bool differs = false;
  for (size_t k = 0; k < ka.size(); ++k) differs = differs || kc[k].u != ka[k].u;
  CHECK(differs);
  // The rigidity loss (the library's default weight): reported, part of the total, and it
  // changes the training; a vision-only training has none.
  TrainDetectorOptions rig = tinyTraining(S, true);
  rig.steps = 20;
  rig.rigidity_weight = 2.0;
  TrainDetectorResult r = trainDetector(train, rig, &robot);
  REQUIRE(r.status != optim::Status::NonFiniteCost);
  CHECK(r.history.front().rigidity > 0);
  CHECK(r.history.back().total >= r.history.back().rigidity);
  CHECK(r.history.back().reconstruction != a.history.back().reconstruction);
  CHECK(a.history.front().rigidity == 0);
  TrainDetectorOptions rig_vo = tinyTraining(S, false);
  rig_vo.steps = 20;
  rig_vo.rigidity_weight = 2.0;
  CHECK(trainDetector(train, rig_vo, &robot).history.front().rigidity == 0);
  // Pairs across the batch: the same weight, another loss (it compares frames of different sequences).
  TrainDetectorOptions rig_batch = rig;
  rig_batch.rigidity_pairs = RigidityPairs::Batch;
  TrainDetectorResult rb = trainDetector(train, rig_batch, &robot);
  REQUIRE(rb.status != optim::Status::NonFiniteCost);
  CHECK(rb.history.front().rigidity > 0);
  CHECK(rb.history.front().rigidity != r.history.front().rigidity);
  CHECK(rb.history.back().total >= rb.history.back().rigidity);
  // A late ramp: λ_rig 0 for the first half of the steps, then 2 from 60 % on. Reports every
  // 5 of 20 steps (progress (step - 1) / 19): steps 1-10 train without it, 16-20 with it, and
  // the frames' end-effector poses are prepared although the starting weight is 0.
  TrainDetectorOptions ramp = rig;
  ramp.rigidity_weight = 0;
  ramp.rigidity_final_weight = 2.0;
  ramp.rigidity_ramp_start = 0.5;
  ramp.progress_every = 5;
  CHECK(perception::detail::rigidityWeightAt(ramp, 0.3) == 0);
  CHECK(perception::detail::rigidityWeightAt(ramp, 0.55) == Approx(1.0));
  CHECK(perception::detail::rigidityWeightAt(ramp, 0.9) == 2.0);
  CHECK(perception::detail::rigidityWeightAt(rig, 0.9) == 2.0);  // no ramp: rigidity_weight throughout
  TrainDetectorResult rr = trainDetector(train, ramp, &robot);
  REQUIRE(rr.status != optim::Status::NonFiniteCost);
  REQUIRE(rr.history.size() == 4);
  CHECK(rr.history[0].rigidity == 0);
  CHECK(rr.history[1].rigidity == 0);
  CHECK(rr.history[3].rigidity > 0);
  CHECK(rr.history[3].total >= rr.history[3].rigidity);
  // The metric separation loss (off by default): reported, part of the total, changes the training.
  CHECK(a.history.front().metric_separation == 0);
  TrainDetectorOptions msep = again;
  msep.arm_maps = false;
  msep.metric_separation_weight = 0.2;
  msep.metric_separation_distance = 0.5;  // wider than the 16-pixel scene's keypoints can spread
  TrainDetectorResult ms = trainDetector(train, msep, &robot);
  REQUIRE(ms.status != optim::Status::NonFiniteCost);
  CHECK(ms.history.front().metric_separation > 0);
  CHECK(ms.history.back().total >= ms.history.back().metric_separation);
  CHECK(ms.history.back().reconstruction != a.history.back().reconstruction);
}

TEST_CASE("perception: bad training inputs throw naming the problem", "[perception][train]") {
  const int S = 16;
  Dataset ds = kgtest::smallSceneDataset(S, 2, 5);
  const Model<double> robot = robots::iiwa14();
  TrainDetectorOptions o = tinyTraining(S, true);
  o.steps = 2;
  auto message = [&](const Dataset& d, const TrainDetectorOptions& opt, const Model<double>* r) {
    try {
      trainDetector(d, opt, r);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  CHECK(message(ds, o, &robot) == "no exception");
  Dataset empty = ds;
  empty.samples.clear();
  CHECK_THAT(message(empty, o, &robot), Catch::Contains("the data set is empty"));
  CHECK_THAT(message(ds, o, nullptr), Catch::Contains("needs the robot model"));
  Dataset nanq = ds;
  nanq.samples[3].q[2] = std::nan("");
  CHECK_THAT(message(nanq, o, &robot), Catch::Contains("sample 3") && Catch::Contains("joint angles are not finite"));
  Dataset noimg = ds;
  noimg.samples[1].depth = DepthImage();
  CHECK_THAT(message(noimg, o, &robot), Catch::Contains("sample 1") && Catch::Contains("depth image"));
  Dataset wrong = ds;
  wrong.samples[0].rgb = RgbImage(S, S + 2, 3);
  CHECK_THAT(message(wrong, o, &robot), Catch::Contains("expected 16x16"));
  Dataset single = ds;
  for (auto& s : single.samples) s.sequence = int(&s - single.samples.data());  // one frame per sequence
  CHECK_THAT(message(single, o, &robot), Catch::Contains("no sequence has two frames"));
  TrainDetectorOptions bad = o;
  bad.proprio_share = 1.5;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("proprio_share must be in [0, 1]"));
  bad = o;
  bad.kinematic_radius = -0.1;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("kinematic_radius must be >= 0"));
  bad = o;
  bad.kinematic_anneal = 1.5;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("kinematic_anneal, kinematic_map_share and kinematic_map_warmup in [0, 1]"));
  bad = o;
  bad.kinematic_map_share = -0.5;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("got 0, 1, -0.5, 0"));
  bad.kinematic_map_share = std::nan("");
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("got 0, 1, nan, 0"));
  bad = o;
  bad.kinematic_map_warmup = 2;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("got 0, 1, 1, 2"));
  bad = o;
  bad.rigidity_pairs = static_cast<RigidityPairs>(7);
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("rigidity_pairs is not a RigidityPairs value (7)"));
  bad = o;
  bad.rigidity_ramp_start = 1.5;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("rigidity_ramp_start in [0, 1], got -1, 1.5"));
  bad = o;
  bad.rigidity_final_weight = std::nan("");
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("rigidity_final_weight must be finite"));
  bad = o;
  bad.metric_separation_distance = 0;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("metric_separation_distance positive"));
  bad = o;
  bad.network.image_size = 32;
  bad.network.feature_map_size = 8;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("the detector's image_size is 32"));
}


TEST_CASE("perception: the self-check tells keypoints on the object from ones on the robot and drifting ones",
          "[perception][self_check]") {
  // Detections made from the scene's truth: keypoint 0 is the object's first true keypoint
  // (rigid to the end-effector), keypoint 1 the robot pixel nearest the end-effector (the
  // wrist: what a detector that missed the object finds), keypoint 2 a table pixel drawn at
  // random in each frame. The check sees only joint angles, depth, the robot's model and
  // visuals, and the camera.
  const int S = 64;
  const Dataset ds = kgtest::smallSceneDataset(S, 6, 7);
  const Model<double> robot = robots::iiwa14();
  const GeometryModel geometry = robots::iiwa14Geometry();
  Rng rng(kSeed);
  std::vector<SelfCheckFrame> frames;
  for (const Sample& s : ds.samples) {
    SelfCheckFrame f;
    f.q = s.q;
    f.depth = &s.depth;
    auto at = [&](int x, int y) {
      DetectedKeypoint k;
      k.u = x;
      k.v = y;
      k.depth = s.depth(x, y);
      k.valid = true;
      k.intensity = 1;
      return k;
    };
    const Eigen::Vector3d kp = s.ground_truth.keypoints_uvd[0];
    DetectedKeypoint k0 = at(int(std::lround(kp.x())), int(std::lround(kp.y())));
    k0.u = kp.x();
    k0.v = kp.y();
    k0.depth = kp.z();
    f.keypoints.push_back(k0);
    const Eigen::Vector3d ee = s.ground_truth.ee_uvd;
    int bx = -1, by = -1, tx = -1, ty = -1;
    double best = 1e30;
    std::vector<std::pair<int, int>> table;
    for (int y = 0; y < S; ++y)
      for (int x = 0; x < S; ++x) {
        const auto label = s.labels(x, y);
        if (scene::isRobotLabel(label)) {
          const double d = std::hypot(x - ee.x(), y - ee.y());
          if (d < best) best = d, bx = x, by = y;
        } else if (label == scene::kLabelTable) {
          table.emplace_back(x, y);
        }
      }
    REQUIRE(bx >= 0);
    REQUIRE(!table.empty());
    f.keypoints.push_back(at(bx, by));
    std::tie(tx, ty) = table[std::min(table.size() - 1, size_t(rng.uniform() * double(table.size())))];
    f.keypoints.push_back(at(tx, ty));
    frames.push_back(std::move(f));
  }
  const SelfRenderer self = scene::selfRenderer(robot, geometry, ds.ee_link, ds.camera(), ds.far_plane);
  const SelfCheckReport r = selfCheckDetections(frames, robot, ds.ee_link, ds.camera(), ds.far_plane, self);
  REQUIRE(r.keypoints.size() == 3);
  CHECK(r.frames == int(ds.samples.size()));
  CHECK(r.keypoints[0].passed());
  CHECK(r.keypoints[0].on_robot_fraction < 0.2);
  CHECK(r.keypoints[0].rigid_rms_px < 1.0);
  CHECK((r.keypoints[0].fixed_point_in_ee - ds.keypoints_in_ee[0]).norm() < 0.01);
  CHECK(r.keypoints[1].on_robot);
  CHECK(r.keypoints[1].on_robot_fraction > 0.9);
  CHECK(!r.keypoints[2].on_robot);
  CHECK(r.keypoints[2].on_robot_fraction < 0.1);
  CHECK(r.keypoints[2].drifting);
  CHECK(r.keypoints[2].rigid_rms_px > 10.0);
  CHECK(r.failures() == 2);
  CHECK(!r.passed());
  CHECK_THAT(r.summary(), Catch::Contains("keypoint 1 on the robot") && Catch::Contains("keypoint 2 not rigid"));
  // Only the object's keypoint: passes.
  std::vector<SelfCheckFrame> only0 = frames;
  for (auto& f : only0) f.keypoints.resize(1);
  CHECK(selfCheckDetections(only0, robot, ds.ee_link, ds.camera(), ds.far_plane, self).passed());
  CHECK(selfCheckDetections(only0, robot, ds.ee_link, ds.camera(), ds.far_plane, self).summary() == "passed");
  CHECK(r.frames_showing_robot == r.frames);
  // A robot described by meshes alone has no self-rendering: the wrist keypoint then passes
  // (on the robot in no frame) and the report says why.
  GeometryModel meshes = geometry;
  for (auto& v : meshes.visuals) v.shape = Visual::Shape::Mesh;
  const SelfRenderer mesh_self = scene::selfRenderer(robot, meshes, ds.ee_link, ds.camera(), ds.far_plane);
  const SelfCheckReport m = selfCheckDetections(frames, robot, ds.ee_link, ds.camera(), ds.far_plane, mesh_self);
  CHECK(m.frames_showing_robot == 0);
  CHECK(m.keypoints[1].on_robot_fraction == 0.0);
  CHECK_THAT(selfCheckDetections(only0, robot, ds.ee_link, ds.camera(), ds.far_plane, mesh_self).summary(),
             Catch::Contains("passed (the robot's self-rendering is empty"));

  // Bad input names the problem.
  auto message = [&](const std::vector<SelfCheckFrame>& fr, const SelfCheckOptions& o = {}) {
    try {
      selfCheckDetections(fr, robot, ds.ee_link, ds.camera(), ds.far_plane, self, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(message({}), Catch::Contains("no frames"));
  std::vector<SelfCheckFrame> bad = frames;
  bad[3].keypoints.pop_back();
  CHECK_THAT(message(bad), Catch::Contains("frame 3: expected 3 keypoints, got 2"));
  bad = frames;
  bad[2].q.resize(3);
  CHECK_THAT(message(bad), Catch::Contains("frame 2: expected 7 joint angles, got 3"));
  bad = frames;
  bad[1].q[0] = std::nan("");
  CHECK_THAT(message(bad), Catch::Contains("frame 1: joint angles are not finite"));
  bad = frames;
  bad[0].depth = nullptr;
  CHECK_THAT(message(bad), Catch::Contains("frame 0 has no depth image"));
  SelfCheckOptions o;
  o.max_on_robot_fraction = 1.5;
  CHECK_THAT(message(frames, o), Catch::Contains("max_on_robot_fraction must be in [0, 1]"));
  CHECK_THROWS_AS(selfCheckDetections(frames, robot, "no_such_link", ds.camera(), ds.far_plane, self), LookupError);
  CHECK_THAT(message(frames, SelfCheckOptions{}) , Catch::Contains("no error"));
  CHECK_THROWS_AS(selfCheckDetections(frames, robot, ds.ee_link, ds.camera(), ds.far_plane, SelfRenderer{}), ValueError);
  // A self-rendering of the wrong size is named.
  const SelfRenderer small = scene::selfRenderer(robot, geometry, ds.ee_link, scene::withImageSize(ds.camera(), 32, 32),
                                                 ds.far_plane);
  CHECK_THROWS_AS(selfCheckDetections(frames, robot, ds.ee_link, ds.camera(), ds.far_plane, small), SizeError);
}

TEST_CASE("perception: detectOnSamples detects in batches exactly as frame by frame, in the order asked",
          "[perception][scoring]") {
  const int S = 32;
  const Dataset ds = kgtest::smallSceneDataset(S, 5, 7);  // 50 frames: batches of 32 and 18
  DetectorOptions o = tinyTraining(S, true).network;
  o.kinematic_branch = true;
  KeypointDetector det(o, ds.camera(), kSeed);
  std::vector<int> idx;
  for (int i = int(ds.samples.size()) - 1; i >= 0; i -= 1) idx.push_back(i);  // reversed
  REQUIRE(idx.size() > 32);
  const PinholeCamera cam = ds.camera();
  for (bool with_kinematics : {false, true}) {
    INFO("with o_kin " << with_kinematics);
    const std::vector<ScoringFrame> frames = detectOnSamples(det, ds, idx, with_kinematics);
    REQUIRE(frames.size() == idx.size());
    for (size_t j = 0; j < idx.size(); ++j) {
      const Sample& s = ds.samples[size_t(idx[j])];
      const Projection<double> p = cam.project(Eigen::Vector3d(s.ground_truth.world_T_ee.t));
      const EndEffectorPixel ee{p.uvd.x(), p.uvd.y(), p.uvd.z()};
      const auto one = det.detect(s.rgb, s.depth, with_kinematics ? &ee : nullptr);
      REQUIRE(frames[j].keypoints.size() == one.size());
      CHECK(frames[j].world_T_ee.t.isApprox(s.ground_truth.world_T_ee.t));
      for (size_t k = 0; k < one.size(); ++k) {
        CHECK(frames[j].keypoints[k].u == Approx(one[k].u).margin(1e-4));
        CHECK(frames[j].keypoints[k].v == Approx(one[k].v).margin(1e-4));
      }
    }
  }
  CHECK_THROWS_AS(detectOnSamples(det, ds, {0, int(ds.samples.size())}, false), LookupError);
  CHECK_THROWS_AS(detectOnSamples(det, ds, {-1}, false), LookupError);
}

TEST_CASE("perception: training with restarts retrains from the next seed while the self-check fails",
          "[perception][train][self_check]") {
  const int S = 32;
  const Dataset train = kgtest::smallSceneDataset(S, 6, 11);
  const Model<double> robot = robots::iiwa14();
  const SelfRenderer self =
      scene::selfRenderer(robot, robots::iiwa14Geometry(), train.ee_link, train.camera(), train.far_plane);
  TrainDetectorOptions o = tinyTraining(S, true);
  o.steps = 40;
  RestartOptions never;  // a check no detector passes: every attempt runs
  never.max_attempts = 2;
  never.check.max_rigid_px = 1e-9;
  std::vector<std::uint64_t> reported;
  never.on_check = [&](int, std::uint64_t seed, const SelfCheckReport& r) {
    reported.push_back(seed);
    CHECK(!r.passed());
  };
  const RestartResult a = trainDetectorWithRestarts(train, o, robot, self, never);
  REQUIRE(a.checks.size() == 2);
  CHECK(a.seeds == std::vector<std::uint64_t>{kSeed, kSeed + 1000});
  CHECK(reported == a.seeds);
  CHECK(!a.passed());
  // The chosen attempt is the one with fewer failing keypoints, then the lower rigid RMS.
  const SelfCheckReport& c = a.checks[size_t(a.chosen)];
  const SelfCheckReport& other = a.checks[size_t(1 - a.chosen)];
  CHECK((c.failures() < other.failures() ||
         (c.failures() == other.failures() && c.rigid_rms_px <= other.rigid_rms_px)));
  // Attempt 0 is exactly trainDetector with the given seed; a lenient check stops after it.
  RestartOptions lenient;
  lenient.check.max_rigid_px = 1e9;
  lenient.check.max_on_robot_fraction = 1.0;
  lenient.check.min_valid_fraction = 0.0;
  RestartResult b = trainDetectorWithRestarts(train, o, robot, self, lenient);
  CHECK(b.checks.size() == 1);
  CHECK(b.passed());
  TrainDetectorResult plain = trainDetector(train, o, &robot);
  const auto& s0 = train.samples[0];
  const auto d1 = b.training.detector.detect(s0.rgb, s0.depth), d2 = plain.detector.detect(s0.rgb, s0.depth);
  for (size_t k = 0; k < d1.size(); ++k) {
    CHECK(d1[k].u == d2[k].u);
    CHECK(d1[k].v == d2[k].v);
  }
  RestartOptions zero;
  zero.max_attempts = 0;
  CHECK_THROWS_AS(trainDetectorWithRestarts(train, o, robot, self, zero), ValueError);
  RestartOptions same_seed;  // every attempt would train from the same seed
  same_seed.seed_stride = 0;
  CHECK_THROWS_AS(trainDetectorWithRestarts(train, o, robot, self, same_seed), ValueError);
  CHECK_THROWS_AS(trainDetectorWithRestarts(train, o, robot, SelfRenderer{}, lenient), ValueError);
}

#endif
