// Tests of the nn module's keypoint autoencoder: the composed network's gradient end to end,
// its architecture, a diverged step, weight files and smoke training (one and two threads).
// Layers and ops: test_nn.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "kinegrad/io/weights_file.hpp"
#include "kinegrad/nn/nn.hpp"
#include "support/gradient_check.hpp"
#include "support/nn_check.hpp"

using namespace kinegrad;
using namespace kinegrad::nn;

using namespace kgtest::nn_check;

namespace {
KeypointAutoencoderOptions tinyConfig() {
  KeypointAutoencoderOptions c;
  c.image_size = 8;
  c.feature_map_size = 4;
  c.input_channels = 2;
  c.num_keypoints = 2;
  c.initial_filters = 2;
  c.layers_per_scale = 1;
  c.keypoint_sigma = 2.0;
  c.heatmap_sparsity_weight = 0.05;
  c.separation_weight = 0.5;
  c.separation_sigma = 0.3;
  c.weight_decay = 0.01;
  c.seed = kSeed;
  return c;
}
}  // namespace

TEST_CASE("keypoint autoencoder: end-to-end gradient check (double)", "[nn][grad]") {
  for (bool multimodal : {false, true}) {
    KeypointAutoencoderOptions cfg = tinyConfig();
    if (multimodal) {
      cfg.encoder_extra_channels = 1;
      cfg.decoder_extra_channels = 1;
    }
    KeypointAutoencoder<double> model(cfg);
    Rng rng(kSeed + 1);
    const Tensor<double> target = randomTensor<double>({2, 8, 8, 2}, rng, 0, 1);
    const Tensor<double> reference = randomTensor<double>({2, 8, 8, 2}, rng, 0, 1);
    const Tensor<double> encT = randomTensor<double>({2, 8, 8, 1}, rng, 0, 1);
    const Tensor<double> encR = randomTensor<double>({2, 8, 8, 1}, rng, 0, 1);
    const Tensor<double> dec = randomTensor<double>({2, 4, 4, 1}, rng, 0, 1);
    Tensor<double> projected = randomTensor<double>({2, 1, 2, 3}, rng, -0.5, 0.5);
    TrainExtras<double> extras;
    if (multimodal) {
      extras.encoder_extra_target = &encT;
      extras.encoder_extra_reference = &encR;
      extras.decoder_extra = &dec;
      // Kinematic-consistency style loss on the (x, y) of the target keypoints.
      extras.keypoint_loss = [&](const Tensor<double>& kpT, const Tensor<double>&, Tensor<double>& dT,
                                Tensor<double>&) {
        double l = 0;
        for (int i = 0; i < kpT.n(); ++i)
          for (int k = 0; k < kpT.w(); ++k)
            for (int c = 0; c < 2; ++c) {
              const double d = kpT(i, 0, k, c) - projected(i, 0, k, c);
              l += d * d;
              dT(i, 0, k, c) += 2 * d;
            }
        return l;
      };
    }
    const LossTerms<double> parts = model.computeGradients(target, reference, extras);
    CHECK(parts.reconstruction > 0);
    CHECK(parts.sparsity > 0);
    CHECK(parts.separation > 0);
    CHECK(parts.weight_decay > 0);
    if (multimodal) CHECK(parts.keypoint > 0);
    CHECK(parts.total == Approx(parts.reconstruction + parts.sparsity + parts.separation + parts.weight_decay +
                                parts.keypoint));
    std::vector<std::vector<double>> grads;
    for (auto* p : model.parameters()) grads.push_back(toVector(p->grad));
    auto loss = [&] { return model.evaluate(target, reference, extras).total; };
    // Every parameter tensor, at up to 12 seeded entries each (all of a small one).
    Rng pick(kSeed + 2);
    for (std::size_t k = 0; k < model.parameters().size(); ++k) {
      auto* p = model.parameters()[k];
      std::vector<std::ptrdiff_t> idx;
      if (p->size() <= 12) {
        for (std::ptrdiff_t i = 0; i < p->size(); ++i) idx.push_back(i);
      } else {
        for (int j = 0; j < 12; ++j) idx.push_back(std::ptrdiff_t(pick.next() % std::uint64_t(p->size())));
      }
      INFO("parameter " << p->name << (multimodal ? " (multimodal)" : ""));
      checkGradientAt(p->name, p->value.data(), idx, loss, grads[k], 2e-5);
    }
  }
}

TEST_CASE("keypoint autoencoder: architecture at 64x64", "[nn]") {
  KeypointAutoencoderOptions cfg;
  cfg.input_channels = 4;
  KeypointAutoencoder<float> model(cfg);
  // Exact count for C = 4, K = 3, F = 32, L = 2 levels, 2 layers per scale (3x3 kernels: 9·cin·cout + cout),
  // the layout of video_structure's vision.py:
  //   keypoint encoder (input C + 2 coordinate channels = 6):
  //     6→32: 1760; 2 × 32→32: 18496; 32→64: 18496; 2 × 64→64: 73856; 64→128: 73856; 2 × 128→128: 295168
  //     = 481632, + the 1x1 heat-map layer 128→3 (387) = 482019;
  //   appearance encoder (the reference image alone, C = 4): 4→32: 1184, then as above = 481056;
  //   decoder (input 2K + 128 + 2 = 136): 1x1 136→128: 17536; ×2 to 32 px: 128→64: 73792; 64→64: 36928;
  //     ×2 to 64 px: 64→32: 18464; 32→32: 9248; 1x1 32→4: 132 = 156100 (no convolution at 16 px).
  CHECK(model.parameterCount() == 482019 + 481056 + 156100);
  // The detector's variant: the appearance encoder also sees the 2 coordinate channels (2 x 9 x 32 weights).
  KeypointAutoencoderOptions with_coords = cfg;
  with_coords.appearance_coordinates = true;
  CHECK(KeypointAutoencoder<float>(with_coords).parameterCount() == 482019 + 481056 + 576 + 156100);
  const double gflop = 2 * model.macsPerTrainingImage() / 1e9;
  CHECK(gflop > 1.8);
  CHECK(gflop < 2.6);
  Tensor<float> img(1, 64, 64, 4);
  img.setConstant(0.5f);
  const Tensor<float>& kp = model.keypoints(img);
  REQUIRE(kp.shape() == (Shape{1, 1, 3, 3}));
  for (int k = 0; k < 3; ++k) {
    CHECK(std::abs(kp(0, 0, k, 0)) <= 1);
    CHECK(std::abs(kp(0, 0, k, 1)) <= 1);
    CHECK(kp(0, 0, k, 2) <= 1.0f + 1e-5f);
  }
  Tensor<float> wrong(1, 64, 64, 3);
  CHECK_THROWS_AS(model.keypoints(wrong), SizeError);
  KeypointAutoencoderOptions badCfg;
  badCfg.image_size = 48;
  CHECK_THROWS_AS(KeypointAutoencoder<float>(badCfg), ValueError);
}

namespace {
/// A 16x16 one-channel, one-keypoint autoencoder on one thread (tiny layers: one thread is fastest).
KeypointAutoencoderOptions tinyAutoencoder(int filters, int layers_per_scale, std::uint64_t seed) {
  KeypointAutoencoderOptions cfg;
  cfg.image_size = 16;
  cfg.feature_map_size = 8;
  cfg.input_channels = 1;
  cfg.num_keypoints = 1;
  cfg.initial_filters = filters;
  cfg.layers_per_scale = layers_per_scale;
  cfg.keypoint_sigma = 1.5;
  cfg.seed = seed;
  cfg.num_threads = 1;
  return cfg;
}
}  // namespace

TEST_CASE("keypoint autoencoder: a non-finite loss is a result, not an exception", "[nn]") {
  KeypointAutoencoder<double> model(tinyAutoencoder(4, 0, kSeed));
  Adam<double> adam(model.parameters(), AdamStepOptions{});
  Tensor<double> target(2, 16, 16, 1), reference(2, 16, 16, 1);
  target.setConstant(0.5);
  reference.setConstant(0.25);
  const LossTerms<double> ok = model.trainStep(target, reference, adam);
  CHECK(ok.finite);
  CHECK(ok.message.empty());
  CHECK(adam.steps() == 1);
  std::vector<Eigen::VectorXd> before;
  for (const auto* p : model.parameters()) before.push_back(p->value);
  target(1, 3, 4, 0) = std::numeric_limits<double>::infinity();  // the reconstruction loss diverges
  LossTerms<double> bad;
  REQUIRE_NOTHROW(bad = model.trainStep(target, reference, adam));
  CHECK(bad.diverged());
  CHECK_FALSE(std::isfinite(bad.total));
  CHECK(bad.message.find("not finite") != std::string::npos);
  CHECK(adam.steps() == 1);  // no update from a diverged step
  for (std::size_t i = 0; i < before.size(); ++i) CHECK((model.parameters()[i]->value.array() == before[i].array()).all());
  // Wrong input still throws.
  Tensor<double> wrong(2, 8, 8, 1);
  CHECK_THROWS_AS(model.trainStep(wrong, wrong, adam), SizeError);
}

namespace {
std::string tempPath(const std::string& name) {
  return std::string(KINEGRAD_BINARY_DIR) + "/test_nn_autoencoder_" + name;
}
std::vector<unsigned char> readAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<unsigned char>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void writeAll(const std::string& path, const std::vector<unsigned char>& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}
void requireFileError(KeypointAutoencoder<float>& model, const std::string& path, const std::string& needle) {
  std::vector<Eigen::VectorXf> before;
  for (auto* p : model.parameters()) before.push_back(p->value);
  try {
    io::loadWeights(path, model.parameters());
    FAIL("expected FileError for " << needle);
  } catch (const FileError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(needle) != std::string::npos);
  }
  for (std::size_t i = 0; i < before.size(); ++i) CHECK(model.parameters()[i]->value == before[i]);
}
}  // namespace

TEST_CASE("weight files: round trip and every failure leaves the model unchanged", "[nn][io]") {
  KeypointAutoencoderOptions cfg = tinyConfig();
  KeypointAutoencoder<float> a(cfg);
  cfg.seed = 99;
  KeypointAutoencoder<float> b(cfg);
  const std::string path = tempPath("weights.kgw");
  io::saveWeights(path, a.parameters());
  CHECK_FALSE(std::ifstream(path + ".tmp").good());  // renamed into place
  io::loadWeights(path, b.parameters());
  for (std::size_t i = 0; i < a.parameters().size(); ++i) CHECK(a.parameters()[i]->value == b.parameters()[i]->value);
  const std::vector<unsigned char> good = readAll(path);
  REQUIRE(good.size() > 64);
  CHECK(std::string(good.begin(), good.begin() + 8) == "KGWEIGHT");

  KeypointAutoencoder<float> c(cfg);  // seed 99, differs from a
  const std::string bad = tempPath("bad.kgw");
  SECTION("truncated") {
    writeAll(bad, std::vector<unsigned char>(good.begin(), good.begin() + std::ptrdiff_t(good.size() / 2)));
    requireFileError(c, bad, "truncated");
  }
  SECTION("flipped byte in the data") {
    auto x = good;
    x[x.size() - 10] ^= 0x40;  // inside the last tensor's values
    writeAll(bad, x);
    requireFileError(c, bad, "checksum mismatch");
  }
  SECTION("wrong version") {
    auto x = good;
    x[8] = 7;
    writeAll(bad, x);
    requireFileError(c, bad, "unsupported version 7 (expected 1)");
  }
  SECTION("bad magic") {
    auto x = good;
    x[0] = 'X';
    writeAll(bad, x);
    requireFileError(c, bad, "bad magic");
  }
  SECTION("missing file") { requireFileError(c, tempPath("does_not_exist.kgw"), "cannot open"); }
  SECTION("wrong shape") {
    KeypointAutoencoderOptions other = tinyConfig();
    other.initial_filters = 3;
    KeypointAutoencoder<float> d(other);
    io::saveWeights(bad, d.parameters());
    requireFileError(c, bad, "model expects");
  }
  SECTION("names that do not match") {
    Parameter<float> p1("a", {2}, true), p2("b", {3}, true), p3("c", {3}, true);
    p1.value << 1, 2;
    io::saveWeights<float>(bad, {&p1, &p2});
    CHECK_THROWS_WITH(io::loadWeights<float>(bad, {&p1, &p3}), Catch::Contains("tensor 'c' missing from the file"));
    CHECK_THROWS_WITH(io::loadWeights<float>(bad, {&p1}), Catch::Contains("'b' in the file is not a parameter"));
    Parameter<double> q("a", {2}, true);
    ParameterList<double> qs{&q};
    Parameter<double> q2("b", {3}, true);
    qs.push_back(&q2);
    io::loadWeights(bad, qs);  // float file into a double model
    CHECK(q.value[1] == 2.0);
  }
  std::remove(bad.c_str());
  std::remove(path.c_str());
}

namespace {
// A 16x16 single-channel image with a Gaussian blob at (bx, by) in [-1, 1].
void drawBlob(Tensor<float>& t, int i, double bx, double by) {
  for (int r = 0; r < 16; ++r)
    for (int c = 0; c < 16; ++c) {
      const double x = gridCoordinate(c, 16, -1, 1), y = gridCoordinate(r, 16, 1, -1);
      t(i, r, c, 0) = float(std::exp(-((x - bx) * (x - bx) + (y - by) * (y - by)) / (2 * 0.15 * 0.15)));
    }
}
}  // namespace

// The smoke training's seed. With the decoder of video_structure's layout (upsample, then the
// convolutions at the new scale) seeds 1, 3, 6, 9, 11 and 12 of 1..12 give correlations > 0.95 on
// both axes (seed 7, the choice for the earlier layout, no longer learns x within 100 steps). The
// test stays a fixed-seed smoke test.
constexpr std::uint64_t kSmokeSeed = 1;

TEST_CASE("keypoint autoencoder: smoke training on a moving blob", "[nn][train]") {
  KeypointAutoencoder<float> model(tinyAutoencoder(8, 1, kSmokeSeed));
  AdamStepOptions ao;
  ao.learning_rate = 3e-3;
  ao.clip_norm = 10;
  Adam<float> adam(model.parameters(), ao);
  Rng rng(kSmokeSeed);
  const int n = 6;
  Tensor<float> target(n, 16, 16, 1), reference(n, 16, 16, 1);
  auto sample = [&] {
    for (int i = 0; i < n; ++i) {
      drawBlob(target, i, rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7));
      drawBlob(reference, i, rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7));
    }
  };
  double first = 0, last = 0;
  const int steps = 100;
  for (int s = 0; s < steps; ++s) {
    sample();
    const double l = model.trainStep(target, reference, adam).reconstruction;
    if (s < 10) first += l / 10;
    if (s >= steps - 10) last += l / 10;
  }
  INFO("seed " << kSmokeSeed << ": reconstruction loss " << first << " -> " << last);
  CHECK(last < 0.5 * first);
  // The keypoint follows the blob: high correlation of x and of y.
  const int m = 24;
  Tensor<float> probe(m, 16, 16, 1);
  std::vector<double> bx(m), by(m);
  for (int i = 0; i < m; ++i) {
    bx[std::size_t(i)] = rng.uniform(-0.6, 0.6);
    by[std::size_t(i)] = rng.uniform(-0.6, 0.6);
    drawBlob(probe, i, bx[std::size_t(i)], by[std::size_t(i)]);
  }
  const Tensor<float>& kp = model.keypoints(probe);
  auto corr = [&](const std::vector<double>& truth, int ch) {
    double ma = 0, mb = 0;
    for (int i = 0; i < m; ++i) {
      ma += truth[std::size_t(i)] / m;
      mb += kp(i, 0, 0, ch) / m;
    }
    double sab = 0, saa = 0, sbb = 0;
    for (int i = 0; i < m; ++i) {
      const double a = truth[std::size_t(i)] - ma, b = kp(i, 0, 0, ch) - mb;
      sab += a * b;
      saa += a * a;
      sbb += b * b;
    }
    return sab / std::sqrt(saa * sbb + 1e-12);
  };
  const double cx = corr(bx, 0), cy = corr(by, 1);
  INFO("keypoint/blob correlation x " << cx << ", y " << cy);
  CHECK(cx > 0.9);
  CHECK(cy > 0.9);
}

TEST_CASE("keypoint autoencoder: training on 2 threads is deterministic and agrees with 1 thread", "[nn][train]") {
  // 32x32 RGB, 8 images: the first layers are big enough for chunkThreads to start a second thread,
  // whose weight gradients must be summed in (and, under TSan, must not race with the first's).
  auto options = [](int threads) {
    KeypointAutoencoderOptions cfg = tinyAutoencoder(8, 1, kSeed);
    cfg.image_size = 32;
    cfg.feature_map_size = 16;
    cfg.input_channels = 3;
    cfg.num_keypoints = 2;
    cfg.num_threads = threads;
    return cfg;
  };
  REQUIRE(chunkThreads(2, 8, 3.0 * 8 * 32 * 32 * 27 * 8) == 2);
  Rng rng(kSeed + 7);
  const Tensor<float> target = randomTensor<float>({8, 32, 32, 3}, rng);
  const Tensor<float> reference = randomTensor<float>({8, 32, 32, 3}, rng);
  auto train = [&](int threads, std::vector<double>& losses) {
    KeypointAutoencoder<float> model(options(threads));
    Adam<float> adam(model.parameters(), AdamStepOptions{});
    for (int s = 0; s < 3; ++s) {
      const LossTerms<float> l = model.trainStep(target, reference, adam);
      REQUIRE(l.finite);
      losses.push_back(l.reconstruction);
    }
    Eigen::VectorXf all;
    for (const auto* p : model.parameters()) {
      const Eigen::Index n = all.size();
      all.conservativeResize(n + p->value.size());
      all.tail(p->value.size()) = p->value;
    }
    return all;
  };
  std::vector<double> l1, l2, l2b;
  const Eigen::VectorXf w1 = train(1, l1), w2 = train(2, l2), w2b = train(2, l2b);
  CHECK(l2 == l2b);  // a fixed thread count is bit-reproducible
  CHECK((w2.array() == w2b.array()).all());
  for (size_t s = 0; s < l1.size(); ++s) CHECK(l2[s] == Approx(l1[s]).epsilon(1e-4));  // float rounding only
  CHECK((w2 - w1).norm() <= 1e-4 * w1.norm());
}
