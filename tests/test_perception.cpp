// Tests of include/kinegrad/perception/: the keypoint detector (depth lookup, detection, file),
// and its scores. Training on the scene is test_perception_training.cpp, the detector CLI
// commands test_perception_cli.cpp, L_kin and the fused encoder's gradients
// test_perception_gradients.cpp.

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
    // A flag (use_depth, value 3) of 2, and a reserved value (35) that is not 0.
    std::vector<unsigned char> c = good;
    const float two = 2.0f;
    auto resum = [&] {
      const std::uint64_t hc = io::fnv1a64(c.data(), c.size() - 8);
      for (int i = 0; i < 8; ++i) c[c.size() - 8 + size_t(i)] = (unsigned char)(hc >> (8 * i));
    };
    std::memcpy(&c[values + 3 * 8], &two, 4);
    resum();
    CHECK_THAT(loadMessage(c), Catch::Contains("use_depth must be 0 or 1, got 2"));
    c = good;
    std::memcpy(&c[values + 35 * 8], &two, 4);
    resum();
    CHECK_THAT(loadMessage(c), Catch::Contains("configuration value 35 is reserved"));
  }
  CHECK_THROWS_AS(io::loadDetector(tempPath("does_not_exist.kgw")), FileError);
  // A device or a folder is not read (/dev/zero would be read without end).
  if (std::filesystem::exists("/dev/zero"))
    CHECK_THROWS_WITH(io::loadDetector("/dev/zero"), Catch::Contains("/dev/zero") && Catch::Contains("not a regular file"));
  CHECK_THROWS_WITH(io::loadDetector(std::filesystem::temp_directory_path().string()),
                    Catch::Contains("not a regular file (a directory)"));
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
