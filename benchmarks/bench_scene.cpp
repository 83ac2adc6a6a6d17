// Scene renderer speed: frames per second of the default iiwa scene at 64×64
// and 256×256, and the time to generate the default data set (60 × 25 frames at
// 64×64). Baseline in the same run: the same render without the per-primitive
// screen bounding boxes (every primitive tested against every pixel), to show
// what the bounding boxes buy.

#include <benchmark/benchmark.h>

#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/renderer.hpp"

using namespace kinegrad;

namespace {

const scene::Scene& sceneOfSize(int size) {
  static const scene::Scene s64 = scene::defaultIiwaScene(64);
  static const scene::Scene s128 = scene::defaultIiwaScene(128);
  static const scene::Scene s256 = scene::defaultIiwaScene(256);
  return size == 64 ? s64 : size == 128 ? s128 : s256;
}

void BM_Render(benchmark::State& state) {
  const scene::Scene& s = sceneOfSize(static_cast<int>(state.range(0)));
  scene::RenderOptions o;
  o.supersample = static_cast<int>(state.range(1));
  const Eigen::VectorXd q = scene::defaultIiwaConfiguration();
  Data<double> data(s.robot);
  scene::RenderResult r;
  scene::RenderWorkspace ws;
  for (auto _ : state) {
    forwardKinematics(s.robot, data, q);
    scene::render(s, data, o, r, ws);  // reuses r's and ws's buffers
    benchmark::DoNotOptimize(r.rgb.pixels.data());
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Render)->ArgNames({"size", "ss"})->Args({64, 1})->Args({64, 2})->Args({128, 1})->Args({256, 1})->Args({256, 3})->Unit(benchmark::kMicrosecond);

/// The convenience form that returns fresh images every call (page faults included).
void BM_RenderFreshResult(benchmark::State& state) {
  const scene::Scene& s = sceneOfSize(static_cast<int>(state.range(0)));
  const Eigen::VectorXd q = scene::defaultIiwaConfiguration();
  for (auto _ : state) {
    scene::RenderResult r = scene::render(s, q);
    benchmark::DoNotOptimize(r.rgb.pixels.data());
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFreshResult)->ArgNames({"size"})->Arg(64)->Arg(256)->Unit(benchmark::kMicrosecond);

/// Baseline: one ray per pixel against every primitive (no screen bounding boxes), same scene.
void BM_RenderNoBounds(benchmark::State& state) {
  const scene::Scene& s = sceneOfSize(static_cast<int>(state.range(0)));
  const Eigen::VectorXd q = scene::defaultIiwaConfiguration();
  Data<double> data(s.robot);
  forwardKinematics(s.robot, data, q);
  std::vector<scene::detail::Primitive> prims;
  for (const Visual& v : s.geometry.visuals)
    scene::detail::addPrimitive(prims, s.camera, s.light,
                                data.world_T_link[static_cast<size_t>(v.parent_link)] * v.link_T_visual, v.shape, v.size,
                                v.rgba.head<3>(), scene::robotLinkLabel(v.parent_link));
  const RigidTransform<double> world_T_object = data.world_T_link[static_cast<size_t>(s.ee_link)] * s.object.ee_T_object;
  for (const auto& part : s.object.parts)
    scene::detail::addPrimitive(prims, s.camera, s.light, world_T_object * part.object_T_part, part.shape, part.size,
                                part.rgb, scene::kLabelObject);
  for (auto& p : prims) {
    p.x0 = p.y0 = 0;
    p.x1 = s.camera.width() - 1;
    p.y1 = s.camera.height() - 1;
  }
  const size_t n = static_cast<size_t>(s.camera.width()) * s.camera.height();
  std::vector<float> depth(n), colour(3 * n);
  std::vector<double> zbuf;
  std::vector<std::uint16_t> labels(n);
  for (auto _ : state) {
    scene::detail::renderPass(s, prims, true, 0.0, 0.0, depth, labels, colour, zbuf);
    benchmark::DoNotOptimize(depth.data());
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderNoBounds)->ArgNames({"size"})->Arg(64)->Arg(256)->Unit(benchmark::kMicrosecond);

/// The default protocol: 60 sequences × 25 frames at 64×64 (RGB, depth, labels, ground truth).
void BM_CollectDefaultDataset(benchmark::State& state) {
  const scene::Scene& s = sceneOfSize(64);
  scene::CollectionOptions opt;
  opt.render_images = state.range(0) != 0;
  for (auto _ : state) {
    kinegrad::Dataset ds = scene::collectDataset(s, opt);
    benchmark::DoNotOptimize(ds.samples.data());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * opt.num_sequences * opt.frames_per_sequence,
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CollectDefaultDataset)->ArgNames({"images"})->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->MinTime(2.0);

/// The sine-motion transitions (2000).
void BM_SineMotion(benchmark::State& state) {
  const scene::Scene& s = sceneOfSize(64);
  for (auto _ : state) {
    auto tr = scene::sineMotionDataset(s.robot);
    benchmark::DoNotOptimize(tr.data());
  }
}
BENCHMARK(BM_SineMotion)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
