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
#include <string>
#include <vector>

#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/scoring.hpp"
#include "kinegrad/robots/iiwa14.hpp"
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
  bad.metric_separation_distance = 0;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("metric_separation_distance positive"));
  bad = o;
  bad.network.image_size = 32;
  bad.network.feature_map_size = 8;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("the detector's image_size is 32"));
}

#endif
