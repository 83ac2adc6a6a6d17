// Benchmarks of the nn module (see docs/benchmarks.md, "Neural network").
//
//  * BM_PeakFma: the machine's single-core FMA peak (independent FMA chains
//    in registers, at the widest vectors this build's nn kernels use: the
//    dispatched ones in a build without their ISA), the baseline the convolution
//    GFLOP/s are compared with.
//  * BM_Conv3x3: one 3x3 leaky-ReLU convolution, forward + backward (weights
//    and input gradient), at each size of the keypoint encoder, batch 16.
//  * BM_Conv3x3FirstLayer: the first layer (6 -> 32 channels) as training runs
//    it, forward + weight gradient (no layer before it needs dL/dx).
//  * BM_TrainStep: one full training step of the 64x64 RGB-D keypoint
//    autoencoder (pair mode, K = 3, batch 16) at 1 and 2 threads, images/s.
//  * BM_KeypointInference: keypoints of one image.
// PyTorch runs the same network (benchmarks/torch_reference.py) in the same session:
// scripts/bench_nn_vs_torch.sh runs both back to back and prints the ratios.
#include <benchmark/benchmark.h>

#include <ctime>
#include <string>

#include "kinegrad/nn/nn.hpp"

using namespace kinegrad::nn;

namespace {

// CPU seconds used by the calling thread: with other jobs sharing the cores
// this still measures the work, where wall time measures the contention.
double threadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// 12 independent chains of FMAs on vectors of L floats (GCC vector extension: vfmadd on AVX-512
// and AVX2+FMA, mul+add on SSE2). One register per vector, so the empty asm that keeps the loop
// from being folded can name it; a wider type than the target has would be split over several
// registers, which the "+x" constraint cannot hold (it did not compile at plain -O2 on x86-64).
template <class V, int L>
KINEGRAD_ALWAYS_INLINE double peakGflopsOf() {
  V a[12];
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < L; ++j) a[i][j] = 1.0f + 1e-3f * float(i + j);
  V b, c;
  for (int j = 0; j < L; ++j) {
    b[j] = 0.99999f;
    c[j] = 1e-6f;
  }
  const long iters = 20000000;
  const double t0 = threadCpuSeconds();
  for (long k = 0; k < iters; ++k) {
    for (int i = 0; i < 12; ++i) a[i] = a[i] * b + c;
    asm volatile("" : "+x"(b));  // keep the loop from being folded
  }
  const double s = threadCpuSeconds() - t0;  // CPU time: robust to other jobs on the core
  float sum = 0;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < L; ++j) sum += a[i][j];
  benchmark::DoNotOptimize(sum);
  return double(iters) * 12 * L * 2 / s / 1e9;
}

#if defined(__AVX512F__)
constexpr int kPeakLanes = 16;
#elif defined(__AVX__)
constexpr int kPeakLanes = 8;
#else
constexpr int kPeakLanes = 4;
#endif
typedef float vpeak __attribute__((vector_size(4 * kPeakLanes)));

#if KINEGRAD_NN_GEMM_DISPATCH
// A build whose float GEMM dispatches (nn/gemm.hpp): the peak is the core's, at the
// width the dispatched kernels run, not SSE2's.
typedef float vpeak16 __attribute__((vector_size(64)));
typedef float vpeak8 __attribute__((vector_size(32)));
__attribute__((target("avx512f,fma"), noinline)) double peakGflopsAvx512() { return peakGflopsOf<vpeak16, 16>(); }
__attribute__((target("avx2,fma"), noinline)) double peakGflopsAvx2() { return peakGflopsOf<vpeak8, 8>(); }
#endif

// The machine's FMA peak on one core, at the widest vectors the nn kernels of this build use.
double measurePeakGflops() {
#if KINEGRAD_NN_GEMM_DISPATCH
  const std::string kernel = gemmKernelName();
  if (kernel == "avx512") return peakGflopsAvx512();
  if (kernel == "avx2") return peakGflopsAvx2();
#endif
  return peakGflopsOf<vpeak, kPeakLanes>();
}

double peakGflops() {
  static const double peak = [] {
    double best = 0;
    for (int r = 0; r < 3; ++r) best = std::max(best, measurePeakGflops());
    return best;
  }();
  return peak;
}

void BM_PeakFma(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(measurePeakGflops());
  state.counters["GFLOPs"] = peakGflops();
  state.SetLabel(std::string("float GEMM kernel: ") + gemmKernelName());
}
BENCHMARK(BM_PeakFma)->Iterations(3)->Unit(benchmark::kMillisecond);

Tensor<float> randomImages(int n, int s, int c, std::uint64_t seed) {
  kinegrad::Rng rng(seed);
  Tensor<float> t(n, s, s, c);
  for (std::ptrdiff_t i = 0; i < t.size(); ++i) t[i] = float(rng.uniform());
  return t;
}

// args: input size, cin, cout, stride, threads, algorithm (0 Auto, 1 im2col, 2 Winograd F(2x2, 3x3), 3 F(4x4, 3x3),
// 4 direct).
// input_gradient = false: the backward pass computes the weight gradient only, as training does for
// the network's first layer (nothing upstream needs dL/dx).
void convBenchmark(benchmark::State& state, bool input_gradient) {
  const int size = int(state.range(0)), cin = int(state.range(1)), cout = int(state.range(2));
  const int stride = int(state.range(3)), threads = int(state.range(4)), batch = 16;
  const auto algorithm = ConvAlgorithm(state.range(5));
  Conv2dOptions o;
  o.in_channels = cin;
  o.out_channels = cout;
  o.stride = stride;
  o.activation = Activation::LeakyRelu;
  Conv2d<float> conv("bench", o);
  kinegrad::Rng rng(1);
  conv.initialize(rng);
  ConvWorkspace<float> ws;
  ws.num_threads = threads;
  ws.algorithm = algorithm;
  const Tensor<float> x = randomImages(batch, size, cin, 2);
  Tensor<float> y, dy, dx;
  const double cpu0 = threadCpuSeconds();
  for (auto _ : state) {
    conv.forward(x, y, ws);
    dy.resize(y.shape());
    dy.array() = y.array() * 0.01f;
    conv.backward(x, y, dy, input_gradient ? &dx : nullptr, ws);
    benchmark::DoNotOptimize(conv.weight.grad.data());
  }
  // forward + weight gradient (+ input gradient): 2 (3) GEMMs of 2 * MACs each.
  const double flop = (input_gradient ? 3 : 2) * 2 * conv.macsPerImage(x.shape()) * batch;
  const double cpu = threadCpuSeconds() - cpu0;
  const double gflop = flop * double(state.iterations()) / 1e9;
  state.counters["GFLOPs"] = benchmark::Counter(gflop, benchmark::Counter::kIsRate);
  // Per CPU-second of the calling thread (x threads), and its share of the FMA peak.
  const double gflopsCpu = gflop / cpu * threads;
  state.counters["GFLOPs_cpu"] = gflopsCpu;
  state.counters["of_peak"] = gflopsCpu / (peakGflops() * threads);
  const char* names[] = {"auto", "im2col", "winograd2", "winograd4", "direct"};
  state.SetLabel(std::to_string(size) + "px " + std::to_string(cin) + "->" + std::to_string(cout) + " stride " +
                 std::to_string(stride) + " " + names[int(algorithm)] + (input_gradient ? "" : ", no dL/dx"));
}

void BM_Conv3x3(benchmark::State& state) { convBenchmark(state, true); }
// Every layer shape of the benchmarked autoencoder (F = 32), the stride-1 ones with each algorithm.
BENCHMARK(BM_Conv3x3)
    ->Args({64, 6, 32, 1, 1, 1})
    ->Args({64, 6, 32, 1, 1, 2})
    ->Args({64, 6, 32, 1, 1, 3})
    ->Args({64, 6, 32, 1, 1, 4})
    ->Args({64, 32, 32, 1, 1, 1})
    ->Args({64, 32, 32, 1, 1, 2})
    ->Args({64, 32, 32, 1, 1, 3})
    ->Args({64, 32, 64, 2, 1, 0})
    ->Args({32, 64, 64, 1, 1, 1})
    ->Args({32, 64, 64, 1, 1, 2})
    ->Args({32, 64, 64, 1, 1, 3})
    ->Args({32, 64, 128, 2, 1, 0})
    ->Args({16, 128, 128, 1, 1, 1})
    ->Args({16, 128, 128, 1, 1, 2})
    ->Args({16, 128, 128, 1, 1, 3})
    ->Args({32, 128, 64, 1, 1, 1})
    ->Args({32, 128, 64, 1, 1, 2})
    ->Args({32, 128, 64, 1, 1, 3})
    ->Args({64, 64, 32, 1, 1, 1})
    ->Args({64, 64, 32, 1, 1, 2})
    ->Args({64, 64, 32, 1, 1, 3})
    ->Args({64, 32, 32, 1, 2, 1})
    ->Args({64, 32, 32, 1, 2, 2})
    ->Args({64, 32, 32, 1, 2, 3})
    ->Args({16, 128, 128, 1, 2, 1})
    ->Args({16, 128, 128, 1, 2, 2})
    ->Args({16, 128, 128, 1, 2, 3})
    // The phase-1 detector's first two layers (perception/, F = 8 filters).
    ->Args({64, 6, 8, 1, 1, 1})
    ->Args({64, 6, 8, 1, 1, 4})
    ->Args({64, 8, 8, 1, 1, 1})
    ->Args({64, 8, 8, 1, 1, 4})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The first layer as training runs it: forward and weight gradient, no input gradient.
void BM_Conv3x3FirstLayer(benchmark::State& state) { convBenchmark(state, false); }
BENCHMARK(BM_Conv3x3FirstLayer)
    ->Args({64, 6, 32, 1, 1, 0})
    ->Args({64, 6, 32, 1, 2, 0})
    ->Args({64, 6, 32, 1, 1, 1})
    ->Args({64, 6, 32, 1, 1, 4})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

KeypointAutoencoderOptions benchConfig() {
  KeypointAutoencoderOptions cfg;
  cfg.image_size = 64;
  cfg.input_channels = 4;  // RGB-D
  cfg.num_keypoints = 3;
  cfg.heatmap_sparsity_weight = 0.01;
  cfg.separation_weight = 0.1;
  cfg.weight_decay = 1e-5;
  return cfg;
}

// args: threads, convolution algorithm (0 Auto, 1 im2col, 2 Winograd F(2x2, 3x3), 3 F(4x4, 3x3), 4 direct)
void BM_TrainStep(benchmark::State& state) {
  const int threads = int(state.range(0)), batch = 16;
  KeypointAutoencoderOptions options = benchConfig();
  options.num_threads = threads;
  KeypointAutoencoder<float> model(options);
  model.workspace().algorithm = ConvAlgorithm(state.range(1));
  Adam<float> adam(model.parameters(), AdamStepOptions{});
  const Tensor<float> target = randomImages(batch, 64, 4, 3), reference = randomImages(batch, 64, 4, 4);
  model.trainStep(target, reference, adam);  // warm-up: allocates the workspaces
  const double cpu0 = threadCpuSeconds();
  for (auto _ : state) benchmark::DoNotOptimize(model.trainStep(target, reference, adam).total);
  const double cpu = threadCpuSeconds() - cpu0;
  const double ips = double(batch) * double(state.iterations());
  // Images per CPU-second of the calling thread, times the threads: the
  // uncontended images/s if the threads scale evenly.
  state.counters["images/cpu_s"] = ips / cpu * threads;
  state.counters["images/s"] = benchmark::Counter(ips, benchmark::Counter::kIsRate);
  state.counters["GFLOP/img"] = 2 * model.macsPerTrainingImage() / 1e9;
  state.counters["params"] = double(model.parameterCount());
}
BENCHMARK(BM_TrainStep)->Args({1, 0})->Args({2, 0})->Args({1, 1})->Args({1, 2})->Args({1, 3})->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

// args: threads, convolution algorithm (0 Auto, 1 im2col, 2 Winograd F(2x2, 3x3), 3 F(4x4, 3x3), 4 direct)
void BM_KeypointInference(benchmark::State& state) {
  KeypointAutoencoderOptions options = benchConfig();
  options.num_threads = int(state.range(0));
  KeypointAutoencoder<float> model(options);
  model.workspace().algorithm = ConvAlgorithm(state.range(1));
  const Tensor<float> image = randomImages(1, 64, 4, 5);
  model.keypoints(image);
  const double cpu0 = threadCpuSeconds();
  for (auto _ : state) benchmark::DoNotOptimize(model.keypoints(image).data());
  state.counters["cpu_ms"] = (threadCpuSeconds() - cpu0) * 1e3 / double(state.iterations());
}
BENCHMARK(BM_KeypointInference)->Args({1, 0})->Args({2, 0})->Args({1, 1})->Args({1, 2})->Args({1, 3})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
