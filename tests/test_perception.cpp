// Tests of include/kinegrad/perception/: the keypoint detector (depth lookup, detection, file,
// training), its scores and the detector CLI commands. L_kin and the fused encoder's gradients
// are test_perception_gradients.cpp.
//
// The trainings here are tiny (32×32 images, 4 filters, a few hundred steps) so
// the file stays fast in Release and under the sanitizers.

#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/detector_network.hpp"
#include "kinegrad/perception/scoring.hpp"
#include "kinegrad/random.hpp"
#include "support/files.hpp"
#include "support/gradient_check.hpp"
#if defined(KINEGRAD_TEST_CLI)
#include "support/cli.hpp"
#endif

#if defined(KINEGRAD_TEST_HAVE_URDF)
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#endif
#if defined(KINEGRAD_TEST_HAVE_IO) && defined(KINEGRAD_TEST_HAVE_URDF)
#include <nlohmann/json.hpp>
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/image.hpp"
#endif

using namespace kinegrad;
using namespace kinegrad::perception;

namespace {

constexpr std::uint64_t kSeed = 20201106;


std::string tempPath(const std::string& name) { return std::string(KINEGRAD_BINARY_DIR) + "/test_perception_" + name; }

std::vector<unsigned char> readBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(f), {});
}
void writeBytes(const std::string& path, const std::vector<unsigned char>& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

PinholeCamera testCamera(int size) {
  return PinholeCamera::lookAt(Intrinsics::fromFieldOfView(0.9, size, size), Eigen::Vector3d(2, 0, 1),
                               Eigen::Vector3d(0, 0, 0.5));
}

DetectorOptions tinyOptions(int size = 16) {
  DetectorOptions o;
  o.image_size = size;
  o.num_keypoints = 3;
  o.initial_filters = 2;
  o.feature_map_size = size / 4;
  o.layers_per_scale = 0;
  return o;
}

/// A frame with a bright square on a dark background, at depth 2 m (background at the far plane).
void syntheticFrame(int size, int x0, int y0, RgbImage& rgb, DepthImage& depth) {
  rgb = RgbImage(size, size, 3, 20);
  depth = DepthImage(size, size, 1, 10.0f);
  for (int y = y0; y < y0 + 4 && y < size; ++y)
    for (int x = x0; x < x0 + 4 && x < size; ++x) {
      rgb(x, y, 0) = 250;
      rgb(x, y, 1) = 200;
      depth(x, y) = 2.0f + 0.01f * float(x);
    }
}

}  // namespace

// ---------------------------------------------------------------------------
// Depth lookup

TEST_CASE("perception: depth lookup ignores holes and background, never returns the far plane", "[perception]") {
  DepthImage d(5, 5, 1, 10.0f);  // all background
  CHECK(std::isnan(lookupDepth(d, 2, 2, 1, 10.0)));
  d(2, 2) = 0.0f;  // a hole
  d(1, 2) = std::numeric_limits<float>::quiet_NaN();
  CHECK(std::isnan(lookupDepth(d, 2, 2, 1, 10.0)));
  d(3, 3) = 2.0f;
  d(3, 2) = 2.2f;
  d(1, 1) = 2.1f;
  // Median of {2.0, 2.2, 2.1} (holes, NaN and background left out).
  CHECK(lookupDepth(d, 2, 2, 1, 10.0) == Approx(2.1).epsilon(1e-6));
  // Rounded to the nearest pixel; radius 0 reads that pixel only.
  CHECK(lookupDepth(d, 3.2, 2.9, 0, 10.0) == Approx(2.0).epsilon(1e-6));
  CHECK(std::isnan(lookupDepth(d, 2.4, 2.4, 0, 10.0)));
  // Off the image: only the pixels inside count; far away: none.
  CHECK(lookupDepth(d, 4.4, 3.4, 1, 10.0) == Approx(2.0).epsilon(1e-6));
  CHECK(std::isnan(lookupDepth(d, 40, 40, 1, 10.0)));
  CHECK(std::isnan(lookupDepth(d, std::nan(""), 2, 1, 10.0)));
  // An even count takes the lower middle value (a measured depth, not an average).
  d(1, 1) = 10.0f;
  CHECK(lookupDepth(d, 2, 2, 1, 10.0) == Approx(2.0).epsilon(1e-6));
  CHECK_THROWS_AS(lookupDepth(DepthImage(3, 3, 2), 1, 1, 1, 10.0), SizeError);
}

// ---------------------------------------------------------------------------
// Detector: inputs, file

TEST_CASE("perception: detect returns K keypoints in pixels with robust depth", "[perception]") {
  const int S = 16;
  KeypointDetector det(tinyOptions(S), testCamera(S), kSeed);
  RgbImage rgb;
  DepthImage depth;
  syntheticFrame(S, 6, 6, rgb, depth);
  const auto kps = det.detect(rgb, depth);
  REQUIRE(kps.size() == 3);
  for (const auto& k : kps) {
    CHECK(k.u >= 0);
    CHECK(k.u <= S - 1);
    CHECK(k.v >= 0);
    CHECK(k.v <= S - 1);
    CHECK(k.intensity > 0);
    CHECK(k.intensity <= 1.0 + 1e-6);
    if (k.valid) {
      CHECK(k.depth == Approx(lookupDepth(depth, k.u, k.v, 1, 10.0)));
      CHECK(k.depth < 3.0);
    } else {
      CHECK(std::isnan(k.depth));
    }
  }
  // Background everywhere: no keypoint gets a depth, none gets 10 m.
  DepthImage far(S, S, 1, 10.0f);
  for (const auto& k : det.detect(rgb, far)) {
    CHECK_FALSE(k.valid);
    CHECK(std::isnan(k.depth));
  }
}

TEST_CASE("perception: bad detector inputs throw naming the problem", "[perception]") {
  const int S = 16;
  KeypointDetector det(tinyOptions(S), testCamera(S), kSeed);
  RgbImage rgb;
  DepthImage depth;
  syntheticFrame(S, 6, 6, rgb, depth);
  auto message = [&](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  CHECK_THAT(message([&] { det.detect(RgbImage(S + 1, S, 3), depth); }),
             Catch::Contains("RGB image: expected 16x16") && Catch::Contains("got 17x16"));
  CHECK_THAT(message([&] { det.detect(RgbImage(S, S, 4), depth); }),
             Catch::Contains("RGB image: expected 3 channels, got 4"));
  CHECK_THAT(message([&] { det.detect(rgb, DepthImage(S, S, 3)); }),
             Catch::Contains("depth image: expected 1 channel, got 3"));
  CHECK_THAT(message([&] { det.detect(rgb, DepthImage(8, 8, 1)); }), Catch::Contains("depth image: expected 16x16"));
  CHECK_THAT(message([&] { det.detect(RgbImage(), depth); }), Catch::Contains("no image"));
  // A vision-only detector has no kinematic input.
  const EndEffectorPixel ee{8, 8, 2};
  CHECK_THAT(message([&] { det.detect(rgb, depth, &ee); }), Catch::Contains("trained vision-only"));
  DetectorOptions mo = tinyOptions(S);
  mo.kinematic_branch = true;
  KeypointDetector mm(mo, testCamera(S), kSeed);
  const EndEffectorPixel nan_ee{std::nan(""), 8, 2};
  CHECK_THAT(message([&] { mm.detect(rgb, depth, &nan_ee); }), Catch::Contains("end-effector pixel 0 is not finite"));
  CHECK_NOTHROW(mm.detect(rgb, depth, &ee));
  // Options and camera.
  DetectorOptions bad = tinyOptions(S);
  bad.feature_map_size = 5;
  CHECK_THAT(message([&] { KeypointDetector(bad, testCamera(S)); }), Catch::Contains("power of two"));
  CHECK_THAT(message([&] { KeypointDetector(tinyOptions(S), testCamera(32)); }), Catch::Contains("camera is 32x32"));
}

TEST_CASE("perception: detector save/load round trip is bit-identical, corrupt files are FileErrors",
          "[perception][file]") {
  const int S = 16;
  for (bool multimodal : {false, true}) {
    DetectorOptions o = tinyOptions(S);
    o.kinematic_branch = multimodal;
    o.fusion = FusionVariant::InputConcat;
    o.depth_window_radius = 2;
    KeypointDetector det(o, testCamera(S), kSeed + 1);
    const std::string path = tempPath(multimodal ? "mm.kgw" : "vis.kgw");
    io::saveDetector(path, det);
    KeypointDetector back = io::loadDetector(path);
    CHECK(back.options().kinematic_branch == multimodal);
    CHECK(back.options().fusion == FusionVariant::InputConcat);
    CHECK(back.options().depth_window_radius == 2);
    CHECK(back.camera().intrinsics().fx == Approx(det.camera().intrinsics().fx).epsilon(1e-12));
    CHECK((back.camera().world_T_camera().t - det.camera().world_T_camera().t).norm() < 1e-12);
    RgbImage rgb;
    DepthImage depth;
    syntheticFrame(S, 3, 9, rgb, depth);
    const auto a = det.detect(rgb, depth), b = back.detect(rgb, depth);
    REQUIRE(a.size() == b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      CHECK(a[k].u == b[k].u);
      CHECK(a[k].v == b[k].v);
      CHECK(a[k].intensity == b[k].intensity);
      CHECK((a[k].depth == b[k].depth || (std::isnan(a[k].depth) && std::isnan(b[k].depth))));
    }
  }
  const std::string path = tempPath("vis.kgw");
  const std::vector<unsigned char> good = readBytes(path);
  auto loadMessage = [&](const std::vector<unsigned char>& bytes) {
    const std::string p = tempPath("corrupt.kgw");
    writeBytes(p, bytes);
    try {
      io::loadDetector(p);
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no FileError");
  };
  std::vector<unsigned char> flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  CHECK_THAT(loadMessage(flipped), Catch::Contains("checksum mismatch") && Catch::Contains("corrupt.kgw"));
  CHECK_THAT(loadMessage(std::vector<unsigned char>(good.begin(), good.begin() + long(good.size()) - 100)),
             Catch::Contains("checksum mismatch"));
  CHECK_THAT(loadMessage({'h', 'e', 'l', 'l', 'o'}), Catch::Contains("not a kinegrad detector file"));
  CHECK_THAT(loadMessage({}), Catch::Contains("not a kinegrad detector file"));
  // A plain weight file (no configuration tensor).
  {
    nn::Parameter<float> w("w", {2}, true);
    io::saveWeights(tempPath("plain.kgw"), nn::ParameterList<float>{&w});
    CHECK_THAT(loadMessage(readBytes(tempPath("plain.kgw"))), Catch::Contains("not 'detector/config'"));
  }
  // A configuration that does not match the tensors (K changed, checksum recomputed).
  {
    std::vector<unsigned char> b = good;
    // The config tensor starts after magic (8), version (4), count (4), name length (4), name (15), rank (4), dims (8).
    const size_t values = 8 + 4 + 4 + 4 + 15 + 4 + 8;
    const float k5 = 5.0f;
    std::memcpy(&b[values + 2 * 8], &k5, 4);  // value 2 (num_keypoints), hi part
    const std::uint64_t h = io::fnv1a64(b.data(), b.size() - 8);
    for (int i = 0; i < 8; ++i) b[b.size() - 8 + size_t(i)] = (unsigned char)(h >> (8 * i));
    CHECK_THAT(loadMessage(b), Catch::Contains("keypoint_encoder/heatmaps") && Catch::Contains("shape in file"));
    const float half = 2.5f;
    std::memcpy(&b[values + 2 * 8], &half, 4);
    const std::uint64_t h2 = io::fnv1a64(b.data(), b.size() - 8);
    for (int i = 0; i < 8; ++i) b[b.size() - 8 + size_t(i)] = (unsigned char)(h2 >> (8 * i));
    CHECK_THAT(loadMessage(b), Catch::Contains("num_keypoints must be an integer"));
  }
  CHECK_THROWS_AS(io::loadDetector(tempPath("does_not_exist.kgw")), FileError);
}

// ---------------------------------------------------------------------------
// Scoring

TEST_CASE("perception: scores of exact and perturbed detections", "[perception][scoring]") {
  const int S = 64;
  const PinholeCamera cam = testCamera(S);
  const std::vector<Eigen::Vector3d> phi = {{0.1, 0, 0.2}, {-0.1, 0, 0.2}, {0, 0.05, 0.05}};
  std::vector<ScoringFrame> frames;
  LabelImage labels(S, S, 1, 0);
  Rng rng(kSeed);
  for (int f = 0; f < 12; ++f) {
    ScoringFrame fr;
    const Eigen::Vector3d axis = Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized();
    fr.world_T_ee = RigidTransform<double>(Eigen::AngleAxisd(rng.uniform(0, 1), axis).toRotationMatrix(),
                                           Eigen::Vector3d(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.5));
    for (const auto& p : phi) {
      const Eigen::Vector3d uvd = cam.projectOrThrow(Eigen::Vector3d(fr.world_T_ee * p));
      DetectedKeypoint k;
      k.u = uvd.x();
      k.v = uvd.y();
      k.depth = uvd.z();
      k.valid = true;
      k.intensity = 1;
      fr.keypoints.push_back(k);
    }
    // Label the first keypoint's pixel as object; the centre line through the first two keypoints.
    labels(int(std::lround(fr.keypoints[0].u)), int(std::lround(fr.keypoints[0].v))) = 2;
    fr.centre_line_uv = {Eigen::Vector2d(fr.keypoints[0].u, fr.keypoints[0].v),
                         Eigen::Vector2d(fr.keypoints[1].u, fr.keypoints[1].v)};
    fr.has_centre_line = true;
    frames.push_back(fr);
  }
  for (auto& fr : frames) fr.labels = &labels;
  const DetectorScores s = scoreDetections(frames, cam);
  CHECK(s.rigid_rms_px < 1e-6);
  for (int k = 0; k < 3; ++k) CHECK((s.fixed_points_in_ee[size_t(k)] - phi[size_t(k)]).norm() < 1e-6);
  CHECK(s.distinct_m == Approx((phi[0] - phi[2]).norm()).epsilon(1e-6));
  CHECK(s.on_object >= 1.0 / 3 - 1e-12);
  CHECK(s.valid_depth == 1.0);
  // Without depth the fixed point still comes from reprojection (started at the ee origin).
  std::vector<ScoringFrame> noisy = frames;
  for (auto& fr : noisy)
    for (auto& k : fr.keypoints) {
      k.u += rng.uniform(-2, 2);
      k.v += rng.uniform(-2, 2);
    }
  const DetectorScores n = scoreDetections(noisy, cam);
  CHECK(n.rigid_rms_px > 0.3);
  CHECK(n.rigid_rms_px < 2.0);
  // A keypoint that wanders around the image is not rigid.
  std::vector<ScoringFrame> wander = frames;
  for (auto& fr : wander) {
    fr.keypoints[2].u = rng.uniform(0, S - 1);
    fr.keypoints[2].v = rng.uniform(0, S - 1);
  }
  CHECK(scoreDetections(wander, cam).rigid_rms_px_per_keypoint[2] > 5.0);
  CHECK_THROWS_AS(scoreDetections({}, cam), ValueError);
  wander[3].keypoints.pop_back();
  CHECK_THROWS_AS(scoreDetections(wander, cam), SizeError);
}

#if defined(KINEGRAD_TEST_HAVE_URDF)
// ---------------------------------------------------------------------------
// Training on the scene

namespace {

Dataset smallDataset(int size, int sequences, std::uint64_t seed) {
  const scene::Scene sc = scene::defaultIiwaScene(size, scene::makeTObject());
  scene::CollectionOptions co;
  co.num_sequences = sequences;
  co.frames_per_sequence = 10;
  co.seed = seed;
  return scene::collectDataset(sc, co);
}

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
  o.kinematic_radius = 0.0;  // the paper's L_kin (the hinge has its own test above)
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
  const Dataset train = smallDataset(S, 12, 11), test = smallDataset(S, 4, 99);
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
}

TEST_CASE("perception: bad training inputs throw naming the problem", "[perception][train]") {
  const int S = 16;
  Dataset ds = smallDataset(S, 2, 5);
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
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("kinematic_anneal in [0, 1]"));
  bad = o;
  bad.network.image_size = 32;
  bad.network.feature_map_size = 8;
  CHECK_THAT(message(ds, bad, &robot), Catch::Contains("the detector's image_size is 32"));
}
#endif

#if defined(KINEGRAD_TEST_HAVE_IO) && defined(KINEGRAD_TEST_HAVE_URDF) && defined(KINEGRAD_TEST_CLI)
// ---------------------------------------------------------------------------
// The detector CLI commands (the binary the CLI tests use: tests/support/cli.hpp)

namespace {

bool exists(const std::string& p) { return kgtest::fileExists(p); }

int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST_CASE("perception CLI: train-keypoints and keypoints, and their errors", "[perception][cli]") {
  const int S = 16;
  const std::string dir = tempPath("dataset");
  const Dataset ds = smallDataset(S, 2, 7);
  io::writeDataset(dir, ds);
  const std::string det = tempPath("cli.kgw");
  std::remove(det.c_str());
  kgtest::CliResult r = kgtest::runCli("train-keypoints " + dir + " --out " + det + " --steps 4 --keypoints 2 --multimodal --seed 3");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.err, Catch::Contains("step 4/4") && Catch::Contains("img/s") && Catch::Contains("ETA"));
  const auto summary = nlohmann::json::parse(r.out);
  CHECK(summary["keypoints"] == 2);
  CHECK(summary["multimodal"] == true);
  REQUIRE(exists(det));

  const std::string rgb = tempPath("rgb.png"), depth = tempPath("depth.png"), depth_pfm = tempPath("depth.pfm");
  io::writePng(rgb, ds.samples[0].rgb);
  io::writeDepthPng16(depth, ds.samples[0].depth);
  io::writeDepthPfm(depth_pfm, ds.samples[0].depth);
  r = kgtest::runCli("keypoints " + det + " " + rgb + " " + depth + " --json");
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["keypoints"].size() == 2);
  // The same numbers as the library on the same (millimetre-quantised) depth.
  KeypointDetector loaded = io::loadDetector(det);
  const auto kps = loaded.detect(ds.samples[0].rgb, io::readDepthPng16(depth));
  for (size_t k = 0; k < 2; ++k) {
    const auto& e = j["keypoints"][k];
    CHECK(e["u"].get<double>() == Approx(kps[k].u).epsilon(1e-12));
    CHECK(e["v"].get<double>() == Approx(kps[k].v).epsilon(1e-12));
    CHECK(e["intensity"].get<double>() == Approx(kps[k].intensity).epsilon(1e-12));
    CHECK(e["valid"].get<bool>() == kps[k].valid);
    if (kps[k].valid)
      CHECK(e["depth"].get<double>() == Approx(kps[k].depth).epsilon(1e-12));
    else
      CHECK(e["depth"].is_null());
  }
  CHECK(kgtest::runCli("keypoints " + det + " " + rgb + " " + depth_pfm).code == 0);

  // Bad inputs: one line on stderr naming the file and the problem, non-zero exit, nothing on stdout.
  auto bad = [&](const std::string& args, int code, const std::string& a, const std::string& b) {
    const kgtest::CliResult e = kgtest::runCli(args);
    INFO(args << "\n" << e.err);
    CHECK(e.code == code);
    CHECK(lines(e.err) == 1);
    CHECK(e.out.empty());
    CHECK_THAT(e.err, Catch::Contains(a) && Catch::Contains(b));
  };
  bad("keypoints " + det + " " + rgb + " " + rgb, 1, rgb, "expected a 16-bit greyscale PNG, got 8-bit");
  bad("keypoints " + det + " " + depth + " " + depth, 1, depth, "expected an RGB image (3 channels), got 1");
  RgbImage big(S + 4, S + 4, 3, 7);
  io::writePng(tempPath("big.png"), big);
  bad("keypoints " + det + " " + tempPath("big.png") + " " + depth, 1, "big.png", "image is 20x20, the detector expects 16x16");
  io::writePng(tempPath("rgba.png"), RgbImage(S, S, 4, 9));
  bad("keypoints " + det + " " + tempPath("rgba.png") + " " + depth, 1, "rgba.png", "expected an RGB image (3 channels), got 4");
  std::vector<unsigned char> bytes = readBytes(det);
  bytes[bytes.size() / 3] ^= 0x11;
  writeBytes(tempPath("corrupt_cli.kgw"), bytes);
  bad("keypoints " + tempPath("corrupt_cli.kgw") + " " + rgb + " " + depth, 1, "corrupt_cli.kgw", "checksum mismatch");
  bad("keypoints " + det + " " + rgb, 2, "keypoints", "expected DETECTOR.kgw RGB.png DEPTH.png");
  // Bad data-set folders: nothing is written.
  const std::string never = tempPath("never.kgw");
  std::remove(never.c_str());
  bad("train-keypoints " + tempPath("no_such_dir") + " --out " + never, 1, "no_such_dir", "index.json");
  {
    const std::string broken = tempPath("dataset_broken");
    io::writeDataset(broken, ds);
    // Images are named by content (s0001_f0003.<hash>.png, docs/dataset_format.md): overwrite that file.
    std::string frame_png;
    for (const auto& entry : std::filesystem::directory_iterator(broken + "/rgb"))
      if (entry.path().filename().string().rfind("s0001_f0003.", 0) == 0) frame_png = entry.path().string();
    REQUIRE_FALSE(frame_png.empty());
    io::writePng(frame_png, big);
    bad("train-keypoints " + broken + " --out " + never + " --steps 2", 1, "s0001_f0003.", "20x20");
  }
  CHECK_FALSE(exists(never));
  CHECK_FALSE(exists(never + ".tmp"));
  bad("train-keypoints " + dir, 2, "train-keypoints", "missing --out");
  bad("train-keypoints " + dir + " --out " + never + " --proprio-share 2 --multimodal", 2, "--proprio-share", "[0, 1]");
}
#endif
