// Tests of the nn module's layers: hand-computed layer outputs, finite-difference
// gradient checks of every op and loss (double), initialisers and Adam. The composed
// autoencoder, weight files and training are test_nn_autoencoder.cpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "kinegrad/nn/nn.hpp"
#include "support/gradient_check.hpp"
#include "support/nn_check.hpp"

using namespace kinegrad;
using namespace kinegrad::nn;

using namespace kgtest::nn_check;

// max |a - b| over max |b|, for a float result against a double reference (infinite if a has a NaN).
double relativeMaxError(const std::vector<float>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0, scale = 1e-30;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = std::abs(double(a[i]) - b[i]);
    worst = std::isnan(e) ? std::numeric_limits<double>::infinity() : std::max(worst, e);
    scale = std::max(scale, std::abs(b[i]));
  }
  return worst / scale;
}


// The float product every layer uses, against a double reference, for each kernel this
// machine can run: Eigen's, and (x86-64 GCC or Clang, on a CPU that has them) the packed
// AVX2 + FMA and AVX-512 kernels, called directly so both are tested wherever the CPU allows.
TEST_CASE("gemm: every float kernel matches a double reference, any op, edge and leading dimension", "[nn]") {
  using kinegrad::nn::Op;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  using Kernel = std::function<void(Op, Op, std::ptrdiff_t, std::ptrdiff_t, std::ptrdiff_t, const float*,
                                    std::ptrdiff_t, const float*, std::ptrdiff_t, float*, std::ptrdiff_t)>;
  struct Named {
    std::string name;
    Kernel kernel;
    bool overwrite;  // C = op(A) op(B), C's old values unread (NaN here); else C += op(A) op(B)
  };
  std::vector<Named> kernels;
  kernels.push_back({"gemmAccumulate", kinegrad::nn::gemmAccumulate<float>, false});
  kernels.push_back({"gemm", kinegrad::nn::gemm<float>, true});
  kernels.push_back({"eigen", kinegrad::nn::gemmAccumulateEigen<float>, false});
#if KINEGRAD_NN_GEMM_DISPATCH
  using namespace std::placeholders;
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    for (bool ow : {false, true})
      kernels.push_back({ow ? "avx2, overwrite" : "avx2",
                         std::bind(kinegrad::nn::detail::gemmAvx2, _1, _2, _3, _4, _5, _6, _7, _8, _9, _10, _11, ow), ow});
  if (__builtin_cpu_supports("avx512f"))
    for (bool ow : {false, true})
      kernels.push_back({ow ? "avx512, overwrite" : "avx512",
                         std::bind(kinegrad::nn::detail::gemmAvx512, _1, _2, _3, _4, _5, _6, _7, _8, _9, _10, _11, ow),
                         ow});
#endif
  INFO("dispatched kernel: " << kinegrad::nn::gemmKernelName());
  struct Case {
    int m, n, k;
  };
  // Tile edges (MR = 16 / 32 rows, NR = 6 / 12 columns), k past the 256 block, n past the 576 / 1152
  // column block (with op_b == N, B is read in place but for a partial last sliver), the layers' shapes.
  const Case cases[] = {{1, 1, 1},     {3, 5, 7},     {31, 13, 300}, {32, 12, 256}, {33, 97, 513}, {64, 200, 9},
                        {16, 6, 1},    {128, 75, 64}, {17, 1100, 3}, {5, 3, 1200},  {20, 1301, 300}};
  for (const Case& c : cases)
    for (const Op op_a : {Op::N, Op::T})
      for (const Op op_b : {Op::N, Op::T}) {
        const std::ptrdiff_t lda = (op_a == Op::N ? c.m : c.k) + 3, ldb = (op_b == Op::N ? c.k : c.n) + 2,
                             ldc = c.m + 1;
        std::vector<float> A(std::size_t(lda * (op_a == Op::N ? c.k : c.m))), B(std::size_t(ldb * (op_b == Op::N ? c.n : c.k))),
            C0(std::size_t(ldc * c.n));
        for (float& x : A) x = u(rng);
        for (float& x : B) x = u(rng);
        for (float& x : C0) x = u(rng);
        auto a = [&](int i, int p) { return double(op_a == Op::N ? A[i + p * lda] : A[p + i * lda]); };
        auto b = [&](int p, int j) { return double(op_b == Op::N ? B[p + j * ldb] : B[j + p * ldb]); };
        for (const Named& kernel : kernels) {
          std::vector<float> C = C0;
          if (kernel.overwrite)
            for (int j = 0; j < c.n; ++j)
              for (int i = 0; i < c.m; ++i) C[std::size_t(i + j * ldc)] = std::numeric_limits<float>::quiet_NaN();
          kernel.kernel(op_a, op_b, c.m, c.n, c.k, A.data(), lda, B.data(), ldb, C.data(), ldc);
          double worst = 0;
          for (int j = 0; j < c.n; ++j) {
            for (int i = 0; i < c.m; ++i) {
              double ref = kernel.overwrite ? 0.0 : C0[std::size_t(i + j * ldc)];
              for (int p = 0; p < c.k; ++p) ref += a(i, p) * b(p, j);
              const double err = std::abs(double(C[std::size_t(i + j * ldc)]) - ref) / std::sqrt(double(c.k) + 1);
              worst = std::isfinite(err) ? std::max(worst, err) : std::numeric_limits<double>::infinity();
            }
            for (std::ptrdiff_t i = c.m; i < ldc; ++i)  // the padding rows of C are untouched
              CHECK(C[std::size_t(i + j * ldc)] == C0[std::size_t(i + j * ldc)]);
          }
          INFO(kernel.name << " m=" << c.m << " n=" << c.n << " k=" << c.k << " ops " << int(op_a) << int(op_b));
          CHECK(worst < 2e-6);
        }
      }
}

TEST_CASE("conv2d: TF 'same' padding geometry", "[nn]") {
  auto g = convGeometry(64, 64, 3, 2, Padding::Same);
  CHECK(g.out_h == 32);
  CHECK(g.pad_top == 0);  // 0 before, 1 after
  g = convGeometry(5, 5, 3, 2, Padding::Same);
  CHECK(g.out_h == 3);
  CHECK(g.pad_top == 1);
  g = convGeometry(16, 16, 3, 1, Padding::Same);
  CHECK(g.out_h == 16);
  CHECK(g.pad_top == 1);
  g = convGeometry(5, 5, 3, 1, Padding::Valid);
  CHECK(g.out_h == 3);
  CHECK(g.pad_top == 0);
}

TEMPLATE_TEST_CASE("conv2d: hand-computed 3x3 stride 2 outputs", "[nn]", float, double) {
  using T = TestType;
  ConvWorkspace<T> ws;
  Conv2dOptions o;
  o.in_channels = 1;
  o.out_channels = 1;
  o.kernel = 3;
  o.stride = 2;
  Conv2d<T> conv("c", o);
  conv.weight.value.setOnes();
  conv.bias.value.setConstant(T(0.5));
  SECTION("5x5 input: pad 1 before, 1 after") {
    Tensor<T> x(1, 5, 5, 1), y;
    for (int i = 0; i < 25; ++i) x[i] = T(i + 1);
    conv.forward(x, y, ws);
    REQUIRE(y.shape() == (Shape{1, 3, 3, 1}));
    CHECK(y(0, 0, 0, 0) == Approx(16 + 0.5));        // 1+2+6+7
    CHECK(y(0, 0, 1, 0) == Approx(33 + 0.5));        // 2+3+4+7+8+9
    CHECK(y(0, 1, 1, 0) == Approx(117 + 0.5));       // 7+8+9+12+13+14+17+18+19
    CHECK(y(0, 2, 2, 0) == Approx(19 + 20 + 24 + 25 + 0.5));
  }
  SECTION("4x4 input: pad 0 before, 1 after") {
    Tensor<T> x(1, 4, 4, 1), y;
    for (int i = 0; i < 16; ++i) x[i] = T(i + 1);
    conv.forward(x, y, ws);
    REQUIRE(y.shape() == (Shape{1, 2, 2, 1}));
    CHECK(y(0, 0, 0, 0) == Approx(54.5));  // rows 0-2, cols 0-2
    CHECK(y(0, 0, 1, 0) == Approx(45.5));  // rows 0-2, cols 2-3
    CHECK(y(0, 1, 1, 0) == Approx(54.5));  // 11+12+15+16
  }
}

TEST_CASE("conv2d: multi-channel output matches a direct loop", "[nn]") {
  // Both algorithms of the stride-1 3x3 layer; odd and even sizes (Winograd's partial 2x2 tiles).
  for (ConvAlgorithm alg : {ConvAlgorithm::Im2col, ConvAlgorithm::Winograd2, ConvAlgorithm::Winograd4})
    for (const auto& hw : {std::pair<int, int>{5, 4}, std::pair<int, int>{3, 7}, std::pair<int, int>{1, 1}}) {
      const int H = hw.first, W = hw.second;
      Rng rng(kSeed);
      ConvWorkspace<double> ws;
      ws.algorithm = alg;
      Conv2dOptions o;
      o.in_channels = 3;
      o.out_channels = 4;
      o.kernel = 3;
      o.stride = 1;
      Conv2d<double> conv("direct", o);
      conv.initialize(rng);
      for (Eigen::Index i = 0; i < conv.bias.value.size(); ++i) conv.bias.value[i] = rng.uniform(-1, 1);
      const Tensor<double> x = randomTensor<double>({2, H, W, 3}, rng);
      Tensor<double> y;
      conv.forward(x, y, ws);
      REQUIRE(y.shape() == (Shape{2, H, W, 4}));
      double worst = 0;
      for (int n = 0; n < 2; ++n)
        for (int r = 0; r < H; ++r)
          for (int c = 0; c < W; ++c)
            for (int co = 0; co < 4; ++co) {
              double s = conv.bias.value[co];
              for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx)
                  for (int ci = 0; ci < 3; ++ci) {
                    const int iy = r + ky - 1, ix = c + kx - 1;
                    if (iy < 0 || iy >= H || ix < 0 || ix >= W) continue;
                    // HWIO kernel layout.
                    s += conv.weight.value[((ky * 3 + kx) * 3 + ci) * 4 + co] * x(n, iy, ix, ci);
                  }
              worst = std::max(worst, std::abs(s - y(n, r, c, co)));
            }
      INFO("algorithm " << int(alg) << ", " << H << "x" << W);
      CHECK(worst < 1e-12);
    }
}

TEST_CASE("conv2d: Winograd and im2col agree in float, per thread count", "[nn]") {
  Rng rng(kSeed + 5);
  Conv2dOptions o;
  o.in_channels = 16;
  o.out_channels = 24;
  o.activation = Activation::LeakyRelu;
  Conv2d<float> conv("wino", o);
  conv.initialize(rng);
  for (Eigen::Index i = 0; i < conv.bias.value.size(); ++i) conv.bias.value[i] = float(rng.uniform(-0.5, 0.5));
  // 13 x 10: partial tiles of both sizes at the bottom (and, for m = 4, at the right).
  const Tensor<float> x = randomTensor<float>({3, 13, 10, 16}, rng);
  const Tensor<float> r = randomTensor<float>({3, 13, 10, 24}, rng);
  // Small blocks: several blocks of tile rows per image; the default: several images per block.
  std::ptrdiff_t block_scalars = 0;
  auto run = [&](ConvAlgorithm alg, int threads, Tensor<float>& y, Eigen::VectorXf& g_w, Tensor<float>& dx) {
    ConvWorkspace<float> ws;
    ws.algorithm = alg;
    ws.num_threads = threads;
    ws.block_scalars = block_scalars;
    Tensor<float> dy = r;
    conv.forward(x, y, ws);
    conv.weight.grad.setZero();
    conv.backward(x, y, dy, &dx, ws);
    g_w = conv.weight.grad;
  };
  for (std::ptrdiff_t bs : {std::ptrdiff_t(4096), ConvWorkspace<float>().block_scalars}) {
  block_scalars = bs;
  Tensor<float> y_i, dx_i;
  Eigen::VectorXf g_i;
  run(ConvAlgorithm::Im2col, 1, y_i, g_i, dx_i);
  const float ynorm = y_i.array().abs().maxCoeff(), dxnorm = dx_i.array().abs().maxCoeff();
  for (ConvAlgorithm alg : {ConvAlgorithm::Winograd2, ConvAlgorithm::Winograd4, ConvAlgorithm::Auto}) {
    INFO("algorithm " << int(alg) << ", block_scalars " << bs);
    Tensor<float> y_w, y_w2, dx_w, dx_w2;
    Eigen::VectorXf g_w, g_w2;
    run(alg, 1, y_w, g_w, dx_w);
    run(alg, 2, y_w2, g_w2, dx_w2);
    // F(4x4, 3x3) rounds more than F(2x2, 3x3) (its transforms have entries up to 8 and 1/24).
    const float tol = alg == ConvAlgorithm::Winograd2 ? 1e-5f : 5e-5f;
    CHECK((y_i.array() - y_w.array()).abs().maxCoeff() <= tol * ynorm);
    CHECK((dx_i.array() - dx_w.array()).abs().maxCoeff() <= tol * dxnorm);
    CHECK((g_i - g_w).norm() <= tol * g_i.norm());
#ifndef EIGEN_USE_BLAS
    // Outputs are per tile block, with no reduction over threads; the block's products sum each
    // element in the same order whatever their size. (Not so with the optional BLAS backend:
    // the blocks' sizes follow the thread count, and a BLAS may sum differently per size.)
    CHECK((y_w.array() == y_w2.array()).all());
    CHECK((dx_w.array() == dx_w2.array()).all());
#else
    CHECK((y_w.array() - y_w2.array()).abs().maxCoeff() <= tol * ynorm);
    CHECK((dx_w.array() - dx_w2.array()).abs().maxCoeff() <= tol * dxnorm);
#endif
  }
  }
}

#if KINEGRAD_NN_GEMM_DISPATCH
// The direct convolution's two passes (nn/direct_conv.hpp) on each ISA variant this CPU has, called
// directly, against double loops: odd sizes, several kernel sizes and channel counts, 'same' and
// 'valid', a whole image in one block and in blocks of two rows.
TEST_CASE("direct conv: every ISA's forward and weight-gradient passes match a double loop", "[nn]") {
  namespace d = kinegrad::nn::detail;
  __builtin_cpu_init();
  struct Variant {
    const char* name;
    bool available;
    int mr;
  };
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const Variant variants[] = {
      {"avx2", avx2, 16}, {"avx512", bool(__builtin_cpu_supports("avx512f")), 32}, {"narrow", avx2, 8}};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) CHECK(d::directConvRows() > 0);
  struct Case {
    int C, k, cout, H, W;
    Padding pad;
    Activation act;
  };
  const Case cases[] = {{6, 3, 32, 9, 13, Padding::Same, Activation::LeakyRelu},
                        {6, 3, 48, 5, 4, Padding::Same, Activation::Relu},
                        {3, 5, 20, 7, 6, Padding::Same, Activation::None},
                        {9, 3, 16, 6, 7, Padding::Valid, Activation::LeakyRelu},
                        {3, 2, 32, 5, 5, Padding::Same, Activation::None},
                        {1, 3, 64, 4, 3, Padding::Same, Activation::Relu},
                        {6, 3, 8, 9, 13, Padding::Same, Activation::LeakyRelu},
                        {8, 3, 5, 6, 5, Padding::Same, Activation::None}};
  const float slope = 0.2f;
  for (const Variant& v : variants) {
    if (!v.available) continue;
    for (const Case& cs : cases) {
      const ConvGeometry g = convGeometry(cs.H, cs.W, cs.k, 1, cs.pad);
      const int kd = cs.k * cs.k * cs.C, P = g.out_h * g.out_w, Wp = g.out_w + cs.k - 1;
      std::mt19937 gen(std::uint32_t(cs.C * 100 + cs.k * 10 + cs.cout));
      std::uniform_real_distribution<float> u(-1.0f, 1.0f);
      std::vector<float> x(std::size_t(cs.H) * cs.W * cs.C), w(std::size_t(kd) * cs.cout), bias(std::size_t(cs.cout)),
          G(std::size_t(P) * cs.cout);
      for (auto* vec : {&x, &w, &bias, &G})
        for (float& e : *vec) e = u(gen);
      // Double references: y = f(W patches + b) and dW = G patches^T, HWIO kernel layout.
      std::vector<double> y_ref(std::size_t(P) * cs.cout), gw_ref(w.size(), 0.0);
      for (int oy = 0; oy < g.out_h; ++oy)
        for (int ox = 0; ox < g.out_w; ++ox)
          for (int co = 0; co < cs.cout; ++co) {
            double s = bias[std::size_t(co)];
            const std::size_t pix = std::size_t(oy * g.out_w + ox);
            for (int ky = 0; ky < cs.k; ++ky)
              for (int kx = 0; kx < cs.k; ++kx)
                for (int ci = 0; ci < cs.C; ++ci) {
                  const int iy = oy + ky - g.pad_top, ix = ox + kx - g.pad_left;
                  if (iy < 0 || iy >= cs.H || ix < 0 || ix >= cs.W) continue;
                  const std::size_t tap = std::size_t((ky * cs.k + kx) * cs.C + ci);
                  const double xv = x[std::size_t((iy * cs.W + ix) * cs.C + ci)];
                  s += double(w[tap * std::size_t(cs.cout) + std::size_t(co)]) * xv;
                  const double gv = G[pix * std::size_t(cs.cout) + std::size_t(co)];
                  gw_ref[tap * std::size_t(cs.cout) + std::size_t(co)] += gv * xv;
                }
            if (cs.act == Activation::Relu) s = std::max(s, 0.0);
            if (cs.act == Activation::LeakyRelu) s = std::max(s, double(slope) * s);
            y_ref[pix * std::size_t(cs.cout) + std::size_t(co)] = s;
          }
      std::vector<float> Ap(std::size_t((cs.cout + v.mr - 1) / v.mr * v.mr) * kd);
      d::directPackKernels(w.data(), cs.cout, kd, v.mr, Ap.data());
      for (int rb : {g.out_h, 2}) {
        INFO(v.name << ": C " << cs.C << ", k " << cs.k << ", cout " << cs.cout << ", " << cs.H << "x" << cs.W
                    << ", rows per block " << rb);
        std::vector<float> y(y_ref.size(), std::numeric_limits<float>::quiet_NaN()), gw(w.size(), 0.0f);
        std::vector<float> xp(std::size_t(rb + cs.k - 1) * Wp * cs.C + std::size_t(d::directConvSlack(cs.k, cs.C)));
        const bool grad = cs.cout % v.mr == 0;
        for (int oy0 = 0; oy0 < g.out_h; oy0 += rb) {
          const int oy1 = std::min(g.out_h, oy0 + rb);
          d::directPadRows(x.data(), cs.H, cs.W, cs.C, cs.k, g.pad_top, g.pad_left, g.out_w, oy0, oy1, xp.data());
          const float* xpc = xp.data();
          const float* apc = Ap.data();
          const float* bc = bias.data();
          float* yb = y.data() + std::ptrdiff_t(oy0) * g.out_w * cs.cout;
          const float* Gb = G.data() + std::ptrdiff_t(oy0) * g.out_w * cs.cout;
          const d::DirectActivation act = d::directActivation(cs.act);
          d::directPassDispatch<d::DirectForwardPass>(v.mr, xpc, cs.C, cs.k, oy1 - oy0, g.out_w, apc, cs.cout, bc, act,
                                                      slope, yb);
          if (grad)
            d::directPassDispatch<d::DirectWeightGradPass>(v.mr, xpc, cs.C, cs.k, oy1 - oy0, g.out_w, Gb, cs.cout,
                                                           gw.data());
        }
        CHECK(relativeMaxError(y, y_ref) < 1e-5);  // (NaN where a pixel was not written fails)
        if (grad) CHECK(relativeMaxError(gw, gw_ref) < 1e-5);
      }
    }
  }
}
#endif

#if KINEGRAD_NN_GEMM_DISPATCH
// The fused activation-gradient and bias-sum pass of every layer's backward, on each ISA variant,
// against activationBackward and a double sum: channel counts with and without a vector rest.
TEST_CASE("bias-gradient pass: every ISA matches activationBackward and a double sum", "[nn]") {
  namespace d = kinegrad::nn::detail;
  __builtin_cpu_init();
  const bool has[2] = {__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"),
                       bool(__builtin_cpu_supports("avx512f"))};
  std::mt19937 gen(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int variant = 0; variant < 2; ++variant) {
    if (!has[variant]) continue;
    for (int cout : {32, 20, 7, 48})
      for (Activation act : {Activation::None, Activation::Relu, Activation::LeakyRelu}) {
        const int pixels = 37;
        std::vector<float> y(std::size_t(cout) * pixels), g(y.size());
        for (float& e : y) e = u(gen);
        for (float& e : g) e = u(gen);
        y[0] = 0.0f;  // f'(0) is taken as the negative side's
        y[1] = -0.0f;
        Eigen::MatrixXf G = Eigen::Map<Eigen::MatrixXf>(g.data(), cout, pixels);
        activationBackward(act, 0.2, Eigen::Map<const Eigen::MatrixXf>(y.data(), cout, pixels).array(), G.array());
        const Eigen::VectorXd sum_ref = G.cast<double>().rowwise().sum();
        std::vector<float> gb(std::size_t(cout), 0.5f);
        const float* yc = y.data();
        d::directPassDispatch<d::BiasGradPass>(variant == 0 ? 16 : 32, d::directActivation(act), 0.2f, yc, g.data(),
                                               cout, std::ptrdiff_t(pixels), gb.data());
        INFO((variant ? "avx512" : "avx2") << ", cout " << cout << ", " << activationName(act));
        CHECK((Eigen::Map<Eigen::MatrixXf>(g.data(), cout, pixels).array() == G.array()).all());
        double worst = 0;
        for (int c = 0; c < cout; ++c) worst = std::max(worst, std::abs(double(gb[std::size_t(c)]) - 0.5 - sum_ref[c]));
        CHECK(worst < 1e-5);
      }
  }
}
#endif

// The direct kernels inside Conv2d, against im2col in float: forward, all three gradients, one and
// two threads, small blocks (several per image) and one image over two threads (the inference split).
TEST_CASE("conv2d: the direct kernels and im2col agree in float, per thread count", "[nn]") {
  struct Case {
    int cin, cout, k, n, h, w;
    Padding pad;
    Activation act;
  };
  const Case cases[] = {{6, 32, 3, 3, 11, 9, Padding::Same, Activation::LeakyRelu},
                        {3, 24, 5, 2, 7, 8, Padding::Same, Activation::Tanh},
                        {9, 16, 3, 2, 6, 7, Padding::Valid, Activation::Relu},
                        {6, 64, 3, 1, 12, 10, Padding::Same, Activation::LeakyRelu},
                        {8, 8, 3, 3, 13, 11, Padding::Same, Activation::LeakyRelu},   // the narrow kernel
                        {6, 5, 3, 2, 9, 7, Padding::Same, Activation::Relu}};
  for (const Case& cs : cases) {
    Rng rng(kSeed + std::uint64_t(cs.cin * 7 + cs.cout));
    Conv2dOptions o;
    o.in_channels = cs.cin;
    o.out_channels = cs.cout;
    o.kernel = cs.k;
    o.padding = cs.pad;
    o.activation = cs.act;
    Conv2d<float> conv("direct", o);
    conv.initialize(rng);
    for (Eigen::Index i = 0; i < conv.bias.value.size(); ++i) conv.bias.value[i] = float(rng.uniform(-0.5, 0.5));
    const Tensor<float> x = randomTensor<float>({cs.n, cs.h, cs.w, cs.cin}, rng);
    const Shape os = conv.outputShape(x.shape());
    const Tensor<float> r = randomTensor<float>({os.n, os.h, os.w, os.c}, rng);
    struct Result {
      Tensor<float> y, dx, dz;  // dz: dy after backward, which holds dL/dz
      Eigen::VectorXf g_w, g_b;
    };
    auto run = [&](ConvAlgorithm alg, int threads, std::ptrdiff_t block_scalars) {
      ConvWorkspace<float> ws;
      ws.algorithm = alg;
      ws.num_threads = threads;
      ws.block_scalars = block_scalars;
      Result res;
      Tensor<float> dy = r;
      conv.forward(x, res.y, ws);
      conv.weight.grad.setZero();
      conv.bias.grad.setZero();
      conv.backward(x, res.y, dy, &res.dx, ws);
      res.dz = dy;
      res.g_w = conv.weight.grad;
      res.g_b = conv.bias.grad;
      return res;
    };
    const Result ref = run(ConvAlgorithm::Im2col, 1, ConvWorkspace<float>().block_scalars);
    const float ynorm = ref.y.array().abs().maxCoeff(), dxnorm = ref.dx.array().abs().maxCoeff();
    for (ConvAlgorithm alg : {ConvAlgorithm::Direct, ConvAlgorithm::Auto})
      for (std::ptrdiff_t bs : {std::ptrdiff_t(256), ConvWorkspace<float>().block_scalars}) {
        INFO("cin " << cs.cin << ", cout " << cs.cout << ", k " << cs.k << ", algorithm " << int(alg)
                    << ", block_scalars " << bs);
        const Result one = run(alg, 1, bs), two = run(alg, 2, bs), again = run(alg, 2, bs);
        CHECK((one.y.array() - ref.y.array()).abs().maxCoeff() <= 1e-6f * ynorm);
        CHECK((one.dx.array() - ref.dx.array()).abs().maxCoeff() <= 1e-5f * dxnorm);
        CHECK((one.dz.array() - ref.dz.array()).abs().maxCoeff() <= 1e-5f * ref.dz.array().abs().maxCoeff());
        CHECK((one.g_w - ref.g_w).norm() <= 1e-5f * ref.g_w.norm());
        CHECK((one.g_b - ref.g_b).norm() <= 1e-5f * ref.g_b.norm());
        CHECK((one.y.array() == two.y.array()).all());  // outputs are per row block: no reduction
        CHECK((two.g_w.array() == again.g_w.array()).all());  // deterministic for a thread count
        CHECK((two.g_w - one.g_w).norm() <= 1e-5f * ref.g_w.norm());
      }
  }
}

// An empty batch is an empty result on every path (the thread splits once divided by the image count).
TEST_CASE("conv2d: an empty batch, every algorithm and thread count", "[nn]") {
  Rng rng(kSeed + 9);
  for (int cin : {6, 16})
    for (ConvAlgorithm alg : {ConvAlgorithm::Auto, ConvAlgorithm::Im2col, ConvAlgorithm::Winograd2,
                              ConvAlgorithm::Winograd4, ConvAlgorithm::Direct})
      for (int threads : {1, 2}) {
        Conv2dOptions o;
        o.in_channels = cin;
        o.out_channels = 32;
        o.activation = Activation::LeakyRelu;
        Conv2d<float> conv("empty", o);
        conv.initialize(rng);
        ConvWorkspace<float> ws;
        ws.algorithm = alg;
        ws.num_threads = threads;
        const Tensor<float> x(0, 8, 8, cin);
        Tensor<float> y, dx;
        conv.forward(x, y, ws);
        CHECK(y.shape() == (Shape{0, 8, 8, 32}));
        Tensor<float> dy(y.shape());
        conv.weight.grad.setZero();
        conv.backward(x, y, dy, &dx, ws);
        CHECK(dx.shape() == x.shape());
        CHECK(conv.weight.grad.norm() == 0.0f);
      }
}

// One Winograd transform pass on one ISA variant: 0 the generic code, 1 and 2 (builds without
// AVX2) the dispatched AVX2 + FMA and AVX-512 copies, called directly.
template <class Pass, class... A>
void runWinogradPass(int variant, A... args) {
#if KINEGRAD_NN_GEMM_DISPATCH
  if (variant == 1) return kinegrad::nn::detail::winogradPassAvx2<Pass>(args...);
  if (variant == 2) return kinegrad::nn::detail::winogradPassAvx512<Pass>(args...);
#endif
  (void)variant;
  Pass::run(args...);
}


// Every transform pass of nn/winograd.hpp (input tiles, output tiles, dz tiles, kernels, kernel
// gradient) in float on each variant this CPU runs, against the generic pass in double, with
// channel counts that leave partial 16-float chunks and image sizes that leave partial tiles.
TEMPLATE_TEST_CASE_SIG("winograd: every transform pass on every ISA variant matches double", "[nn]", ((int m), m),
                       2, 4) {
  using namespace kinegrad::nn::detail;
  constexpr int a = WinogradMatrices<m>::a;
  std::vector<int> variants = {0};
#if KINEGRAD_NN_GEMM_DISPATCH
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) variants.push_back(1);
  if (__builtin_cpu_supports("avx512f")) variants.push_back(2);
#endif
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto random = [&](std::size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = u(rng);
    return v;
  };
  auto toDouble = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
  struct Case {
    int H, W, cin, cout, images, tr0, tr1;  // tile rows [tr0, tr1); tr1 < 0: all
  };
  const Case cases[] = {{7, 9, 21, 19, 2, 0, -1}, {8, 8, 16, 32, 1, 0, -1}, {5, 6, 3, 17, 2, 0, -1},
                        {13, 10, 33, 5, 1, 1, 3}};
  for (const Case& c0 : cases)
    for (int variant : variants) {
      Case c = c0;
      const int th = (c.H + m - 1) / m, tw = (c.W + m - 1) / m;
      if (c.tr1 < 0) c.tr1 = th;
      const std::size_t nt = std::size_t(c.images) * std::size_t(c.tr1 - c.tr0) * std::size_t(tw);
      const std::size_t pixels = std::size_t(c.images) * std::size_t(c.H) * std::size_t(c.W);
      const int wide = std::max(c.cin, c.cout);
      INFO("m " << m << ", variant " << variant << ", " << c.H << "x" << c.W << ", " << c.cin << " -> " << c.cout);
      {  // input tiles
        const std::vector<float> x = random(pixels * std::size_t(c.cin));
        std::vector<float> V(std::size_t(a * a * c.cin) * nt), tile(std::size_t(2 * a * a * wide));
        std::vector<double> Vd(V.size()), tiled(tile.size());
        const std::vector<double> xd = toDouble(x);
        runWinogradPass<WinogradInputPass<m>>(variant, x.data(), c.H, c.W, c.cin, c.tr0, c.tr1, c.images, V.data(),
                                              tile.data());
        WinogradInputPass<m>::run(xd.data(), c.H, c.W, c.cin, c.tr0, c.tr1, c.images, Vd.data(), tiled.data());
        CHECK(relativeMaxError(V, Vd) < 1e-6);
      }
      {  // output tiles: rows m tr0 .. m tr1 - 1 written, the rest untouched
        const std::vector<float> M = random(std::size_t(a * a * c.cout) * nt), y0 = random(pixels * std::size_t(c.cout));
        std::vector<float> y = y0, tile(std::size_t(2 * a * a * wide));
        std::vector<double> yd = toDouble(y0), tiled(tile.size());
        const std::vector<double> Md = toDouble(M);
        runWinogradPass<WinogradOutputPass<m>>(variant, static_cast<const float*>(M.data()), c.H, c.W, c.cout, c.tr0,
                                               c.tr1, c.images, tile.data(), y.data());
        WinogradOutputPass<m>::run(static_cast<const double*>(Md.data()), c.H, c.W, c.cout, c.tr0, c.tr1, c.images,
                                   tiled.data(), yd.data());
        CHECK(relativeMaxError(y, yd) < 1e-6);
        const std::size_t per_image = std::size_t(c.H) * std::size_t(c.W) * std::size_t(c.cout);
        const std::size_t row0 = std::size_t(m * c.tr0), row1 = std::size_t(std::min(c.H, m * c.tr1));
        bool untouched = true;
        for (std::size_t i = 0; i < y.size(); ++i) {
          const std::size_t row = (i % per_image) / (std::size_t(c.W) * std::size_t(c.cout));
          if ((row < row0 || row >= row1) && y[i] != y0[i]) untouched = false;
        }
        CHECK(untouched);
      }
      {  // dz tiles
        const std::vector<float> dz = random(pixels * std::size_t(c.cout)), zero(std::size_t(c.cout), 0.0f);
        std::vector<float> dM(std::size_t(a * a * c.cout) * nt);
        std::vector<double> dMd(dM.size());
        const std::vector<double> dzd = toDouble(dz), zerod(zero.size(), 0.0);
        runWinogradPass<WinogradGradPass<m>>(variant, dz.data(), c.H, c.W, c.cout, c.tr0, c.tr1, c.images,
                                             zero.data(), dM.data());
        WinogradGradPass<m>::run(dzd.data(), c.H, c.W, c.cout, c.tr0, c.tr1, c.images, zerod.data(), dMd.data());
        CHECK(relativeMaxError(dM, dMd) < 1e-6);
      }
      {  // kernels, and the kernel gradient (accumulated)
        const std::vector<float> W = random(std::size_t(9 * c.cin * c.cout));
        std::vector<float> U(std::size_t(a * a * c.cin * c.cout));
        std::vector<double> Ud(U.size());
        const std::vector<double> Wd = toDouble(W);
        runWinogradPass<WinogradKernelPass<m, false>>(variant, W.data(), c.cout, c.cin, U.data());
        WinogradKernelPass<m, false>::run(Wd.data(), c.cout, c.cin, Ud.data());
        CHECK(relativeMaxError(U, Ud) < 1e-6);
        const std::vector<float> dU = random(U.size()), dW0 = random(W.size());
        std::vector<float> dW = dW0;
        std::vector<double> dWd = toDouble(dW0);
        const std::vector<double> dUd = toDouble(dU);
        runWinogradPass<WinogradKernelPass<m, true>>(variant, dU.data(), c.cout, c.cin, dW.data());
        WinogradKernelPass<m, true>::run(dUd.data(), c.cout, c.cin, dWd.data());
        CHECK(relativeMaxError(dW, dWd) < 1e-6);
      }
    }
}

TEST_CASE("conv2d: gradient check over kernels, strides, paddings, activations", "[nn][grad]") {
  struct Case {
    int k, s;
    Padding pad;
    Activation act;
    int h, w;
  };
  const std::vector<Case> cases = {
      {3, 1, Padding::Same, Activation::LeakyRelu, 5, 4}, {3, 2, Padding::Same, Activation::None, 5, 6},
      {3, 2, Padding::Same, Activation::Tanh, 4, 4},      {1, 1, Padding::Same, Activation::Softplus, 3, 3},
      {3, 1, Padding::Valid, Activation::Relu, 5, 5},     {2, 2, Padding::Same, Activation::LeakyRelu, 5, 3},
      {5, 3, Padding::Same, Activation::None, 7, 6}};
  for (ConvAlgorithm alg : {ConvAlgorithm::Im2col, ConvAlgorithm::Winograd2, ConvAlgorithm::Winograd4})
  for (int threads : {1, 2}) {
    for (const Case& cs : cases) {
      Rng rng(kSeed + std::uint64_t(cs.k * 10 + cs.s));
      Conv2dOptions o;
      o.in_channels = 3;
      o.out_channels = 2;
      o.kernel = cs.k;
      o.stride = cs.s;
      o.padding = cs.pad;
      o.activation = cs.act;
      Conv2d<double> conv("conv_k" + std::to_string(cs.k), o);
      conv.initialize(rng);
      for (Eigen::Index i = 0; i < conv.bias.value.size(); ++i) conv.bias.value[i] = rng.uniform(-0.5, 0.5);
      ConvWorkspace<double> ws;
      ws.num_threads = threads;
      ws.algorithm = alg;
      Tensor<double> x = randomTensor<double>({3, cs.h, cs.w, 3}, rng), y, dx;
      conv.forward(x, y, ws);
      const Tensor<double> r = randomTensor<double>(y.shape(), rng);
      auto loss = [&] {
        Tensor<double> yy;
        conv.forward(x, yy, ws);
        return dot(yy, r);
      };
      Tensor<double> dy = r;
      conv.weight.grad.setZero();
      conv.bias.grad.setZero();
      conv.backward(x, y, dy, &dx, ws);
      INFO("kernel " << cs.k << " stride " << cs.s << " activation " << activationName(cs.act) << " threads "
                     << threads << " algorithm " << int(alg));
      checkGradient("dx", x.data(), x.size(), loss, toVector(dx));
      checkGradient("dW", conv.weight.value.data(), conv.weight.size(), loss, toVector(conv.weight.grad));
      checkGradient("db", conv.bias.value.data(), conv.bias.size(), loss, toVector(conv.bias.grad));
    }
  }
}

TEST_CASE("conv2d: deterministic, and thread counts agree", "[nn]") {
  Rng rng(kSeed);
  Conv2dOptions o;
  o.in_channels = 8;
  o.out_channels = 16;
  o.activation = Activation::LeakyRelu;
  Conv2d<float> conv("det", o);
  conv.initialize(rng);
  const Tensor<float> x = randomTensor<float>({6, 12, 12, 8}, rng);
  const Tensor<float> r = randomTensor<float>({6, 12, 12, 16}, rng);
  auto run = [&](int threads, Eigen::VectorXf& g_w, Tensor<float>& dx) {
    ConvWorkspace<float> ws;
    ws.num_threads = threads;
    Tensor<float> y, dy = r;
    conv.forward(x, y, ws);
    conv.weight.grad.setZero();
    conv.backward(x, y, dy, &dx, ws);
    g_w = conv.weight.grad;
  };
  // The backward pass splits the batch over chunkThreads(threads, n, 3·n·P·kd·cout) threads, one per
  // kMinWorkPerThread multiply-adds: this layer is big enough that the second thread really runs (and
  // its weight gradient must be added in).
  const double backward_work = 3.0 * 6 * 12 * 12 * (3 * 3 * 8) * 16;
  REQUIRE(chunkThreads(2, 6, backward_work) == 2);  // OpenMP's threads or, without OpenMP, std::threads
  Eigen::VectorXf g1, g1b, g2;
  Tensor<float> d1, d1b, d2;
  run(1, g1, d1);
  run(1, g1b, d1b);
  run(2, g2, d2);
  CHECK((g1.array() == g1b.array()).all());
  CHECK((d1.array() == d1b.array()).all());
  CHECK((g1 - g2).norm() <= 1e-5f * g1.norm());
  CHECK((d1.array() == d2.array()).all());  // dx is per image: no reduction
}

TEST_CASE("conv2d and dense: shape errors name the layer and both shapes", "[nn]") {
  Conv2dOptions o;
  o.in_channels = 3;
  o.out_channels = 4;
  Conv2d<float> conv("encoder/conv7", o);
  ConvWorkspace<float> ws;
  Tensor<float> x(1, 8, 8, 5), y;
  CHECK_THROWS_AS(conv.forward(x, y, ws), SizeError);
  try {
    conv.forward(x, y, ws);
  } catch (const SizeError& e) {
    const std::string m = e.what();
    CHECK(m.find("encoder/conv7") != std::string::npos);
    CHECK(m.find("expected 3, got 5") != std::string::npos);
  }
  Tensor<float> good(1, 8, 8, 3), dyBad(1, 7, 8, 4);
  conv.forward(good, y, ws);
  CHECK_THROWS_AS(conv.backward(good, y, dyBad, nullptr, ws), SizeError);
  Dense<float> dense("dyn/fc1", 4, 2);
  Tensor<float> v(3, 1, 1, 5), out;
  try {
    dense.forward(v, out);
    FAIL("no throw");
  } catch (const SizeError& e) {
    const std::string m = e.what();
    CHECK(m.find("dyn/fc1") != std::string::npos);
    CHECK(m.find("[n=3, h=1, w=1, c=4]") != std::string::npos);
    CHECK(m.find("[n=3, h=1, w=1, c=5]") != std::string::npos);
  }
  Conv2dOptions v5;
  v5.in_channels = 1;
  v5.out_channels = 1;
  v5.kernel = 5;
  v5.padding = Padding::Valid;
  Conv2d<float> big("valid5", v5);
  Tensor<float> small(1, 3, 3, 1);
  CHECK_THROWS_AS(big.forward(small, y, ws), SizeError);
}

TEST_CASE("dense: gradient check with each activation", "[nn][grad]") {
  for (Activation act : {Activation::None, Activation::Relu, Activation::LeakyRelu, Activation::Softplus,
                         Activation::Tanh}) {
    Rng rng(kSeed + std::uint64_t(act));
    Dense<double> d("fc", 5, 4, act);
    d.initialize(rng);
    for (Eigen::Index i = 0; i < d.bias.value.size(); ++i) d.bias.value[i] = rng.uniform(-0.5, 0.5);
    Tensor<double> x = randomTensor<double>({3, 1, 1, 5}, rng), y, dx;
    d.forward(x, y);
    const Tensor<double> r = randomTensor<double>(y.shape(), rng);
    auto loss = [&] {
      Tensor<double> yy;
      d.forward(x, yy);
      return dot(yy, r);
    };
    Tensor<double> dy = r;
    d.backward(x, y, dy, &dx);
    INFO("activation " << activationName(act));
    checkGradient("dx", x.data(), x.size(), loss, toVector(dx));
    checkGradient("dW", d.weight.value.data(), d.weight.size(), loss, toVector(d.weight.grad));
    checkGradient("db", d.bias.value.data(), d.bias.size(), loss, toVector(d.bias.grad));
  }
}

TEST_CASE("activations: values and stable softplus", "[nn]") {
  Eigen::ArrayXd z(5);
  z << -100, -1, 0, 1, 100;
  Eigen::ArrayXd y = z;
  activationForward(Activation::Softplus, 0.2, y);
  CHECK(y[0] == Approx(std::exp(-100.0)).epsilon(1e-9));
  CHECK(y[2] == Approx(std::log(2.0)));
  CHECK(y[4] == Approx(100.0));
  y = z;
  activationForward(Activation::LeakyRelu, 0.2, y);
  CHECK(y[1] == Approx(-0.2));
  CHECK(y[3] == Approx(1.0));
}

TEST_CASE("activations: the contiguous (leaky) ReLU backward equals the element-wise rule", "[nn]") {
  const float inf = std::numeric_limits<float>::infinity();
  // y values: positive, +0, -0, negative, a denormal each side; g with an infinity.
  Eigen::MatrixXf y(3, 3), g(3, 3);
  y << 2.f, 0.f, -0.f, -3.f, 1e-40f, -1e-40f, 5.f, -1.f, 0.5f;
  g << 1.f, 2.f, 3.f, inf, 5.f, 6.f, -7.f, 8.f, 9.f;
  for (const Activation act : {Activation::Relu, Activation::LeakyRelu}) {
    Eigen::MatrixXf fast = g;
    activationBackward(act, 0.2, y.array(), fast.array());  // contiguous: the vectorised loop
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) {
        const float expected = y(r, c) > 0 ? g(r, c) : (act == Activation::Relu ? 0.f : 0.2f * g(r, c));
        CHECK(fast(r, c) == expected);
      }
      // A strided row of a larger matrix takes Eigen's expression path; it agrees.
      Eigen::MatrixXf wide = g.transpose();
      activationBackward(act, 0.2, y.transpose().row(c).array(), wide.row(c).array());
      for (int r = 0; r < 3; ++r) CHECK(wide(c, r) == fast(r, c));
    }
  }
  Eigen::MatrixXd yd(1, 3), gd(1, 3);
  yd << -0.0, 1e-310, -2.0;
  gd << 1.0, 1.0, 1.0;
  activationBackward(Activation::LeakyRelu, 0.25, yd.array(), gd.array());
  CHECK(gd(0, 0) == 0.25);
  CHECK(gd(0, 1) == 1.0);
  CHECK(gd(0, 2) == 0.25);
}

TEST_CASE("tensor ops: coordinate channels", "[nn]") {
  Tensor<float> x(1, 3, 5, 1), y;
  x.setConstant(7);
  addCoordChannels(x, y);
  REQUIRE(y.c() == 3);
  CHECK(y(0, 0, 0, 1) == Approx(-1));  // x left
  CHECK(y(0, 0, 4, 1) == Approx(1));   // x right
  CHECK(y(0, 0, 2, 1) == Approx(0));
  CHECK(y(0, 0, 0, 2) == Approx(1));   // y top
  CHECK(y(0, 2, 0, 2) == Approx(-1));  // y bottom
  CHECK(y(0, 1, 3, 0) == 7);
}

TEST_CASE("tensor ops: gradient checks (concat, coords, resize, pool, add)", "[nn][grad]") {
  Rng rng(kSeed);
  SECTION("concat + coord channels") {
    Tensor<double> a = randomTensor<double>({2, 3, 4, 2}, rng), b = randomTensor<double>({2, 3, 4, 3}, rng);
    Tensor<double> cat, y;
    concatChannels<double>({&a, nullptr, &b}, cat);
    addCoordChannels(cat, y);
    const Tensor<double> r = randomTensor<double>(y.shape(), rng);
    auto loss = [&] {
      Tensor<double> c2, y2;
      concatChannels<double>({&a, &b}, c2);
      addCoordChannels(c2, y2);
      return dot(y2, r);
    };
    Tensor<double> dcat, da, db;
    addCoordChannelsBackward(r, dcat);
    concatChannelsBackward<double>(dcat, {{&da, 2}, {&db, 3}});
    checkGradient("da", a.data(), a.size(), loss, toVector(da));
    checkGradient("db", b.data(), b.size(), loss, toVector(db));
    Tensor<double> wrong(1, 3, 4, 2);
    CHECK_THROWS_AS(concatChannels<double>({&a, &wrong}, cat), SizeError);
  }
  SECTION("bilinear resize, align corners") {
    Tensor<double> x(1, 2, 2, 1), y;
    x[0] = 0;
    x[1] = 1;
    x[2] = 2;
    x[3] = 3;
    resizeBilinear(x, 3, 3, y);
    CHECK(y(0, 1, 1, 0) == Approx(1.5));
    CHECK(y(0, 0, 1, 0) == Approx(0.5));
    CHECK(y(0, 2, 2, 0) == Approx(3));
    Tensor<double> z = randomTensor<double>({2, 3, 4, 2}, rng);
    resizeBilinear(z, 6, 8, y);
    CHECK(y(1, 5, 7, 1) == Approx(z(1, 2, 3, 1)));  // corners aligned
    const Tensor<double> r = randomTensor<double>(y.shape(), rng);
    auto loss = [&] {
      Tensor<double> yy;
      resizeBilinear(z, 6, 8, yy);
      return dot(yy, r);
    };
    Tensor<double> dz;
    resizeBilinearBackward(r, z.shape(), dz);
    checkGradient("resize", z.data(), z.size(), loss, toVector(dz));
  }
  SECTION("average pooling") {
    Tensor<double> x = randomTensor<double>({2, 4, 6, 3}, rng), y;
    avgPool(x, 2, y);
    CHECK(y(1, 1, 2, 0) == Approx((x(1, 2, 4, 0) + x(1, 2, 5, 0) + x(1, 3, 4, 0) + x(1, 3, 5, 0)) / 4));
    const Tensor<double> r = randomTensor<double>(y.shape(), rng);
    auto loss = [&] {
      Tensor<double> yy;
      avgPool(x, 2, yy);
      return dot(yy, r);
    };
    Tensor<double> dx;
    avgPoolBackward(r, 2, dx);
    checkGradient("avgPool", x.data(), x.size(), loss, toVector(dx));
    CHECK_THROWS_AS(avgPool(x, 4, y), SizeError);
  }
  SECTION("add") {
    Tensor<double> a = randomTensor<double>({1, 2, 2, 2}, rng), b = randomTensor<double>({1, 2, 2, 2}, rng), y;
    add(a, b, y);
    CHECK(y[5] == Approx(a[5] + b[5]));
    Tensor<double> c(1, 2, 2, 3);
    CHECK_THROWS_AS(add(a, c, y), SizeError);
  }
}

TEST_CASE("keypoint ops: centre of mass and intensity", "[nn]") {
  Tensor<double> maps(1, 5, 5, 2), kp;
  maps.setZero();
  maps(0, 0, 4, 0) = 2.0;  // top right: (1, 1)
  maps(0, 2, 1, 1) = 1.0;  // row 2 (y = 0), column 1 (x = -0.5)
  maps(0, 4, 1, 1) = 1.0;  // row 4 (y = -1)
  heatmapsToKeypoints(maps, kp);
  CHECK(kp(0, 0, 0, 0) == Approx(1.0).epsilon(1e-5));
  CHECK(kp(0, 0, 0, 1) == Approx(1.0).epsilon(1e-5));
  CHECK(kp(0, 0, 1, 0) == Approx(-0.5).epsilon(1e-5));
  CHECK(kp(0, 0, 1, 1) == Approx(-0.5).epsilon(1e-5));
  CHECK(kp(0, 0, 0, 2) == Approx(1.0).epsilon(1e-4));  // equal means: both 1 (up to eps)
  CHECK(kp(0, 0, 1, 2) == Approx(1.0).epsilon(1e-4));
  maps(0, 0, 4, 0) = 4.0;
  heatmapsToKeypoints(maps, kp);
  CHECK(kp(0, 0, 1, 2) == Approx(0.5).epsilon(1e-5));

  Tensor<double> g;
  Tensor<double> one(1, 1, 1, 3);
  one[0] = 0.0;
  one[1] = 0.0;
  one[2] = 0.7;
  keypointsToGaussianMaps(one, 5, 5, 1.5, g);
  CHECK(g(0, 2, 2, 0) == Approx(0.7));  // peak at the centre pixel
  CHECK(g(0, 2, 3, 0) < g(0, 2, 2, 0));
  CHECK(g(0, 1, 2, 0) == Approx(g(0, 2, 1, 0)));
}

TEST_CASE("keypoint ops: gradient checks", "[nn][grad]") {
  Rng rng(kSeed);
  SECTION("heatmapsToKeypoints") {
    Tensor<double> maps = randomTensor<double>({2, 4, 5, 3}, rng, 0.05, 1.0), kp;
    heatmapsToKeypoints(maps, kp);
    const Tensor<double> r = randomTensor<double>(kp.shape(), rng);
    auto loss = [&] {
      Tensor<double> k2;
      heatmapsToKeypoints(maps, k2);
      return dot(k2, r);
    };
    Tensor<double> dm;
    heatmapsToKeypointsBackward(maps, kp, r, dm);
    checkGradient("heatmaps", maps.data(), maps.size(), loss, toVector(dm));
  }
  SECTION("keypointsToGaussianMaps") {
    Tensor<double> kp = randomTensor<double>({2, 1, 3, 3}, rng, -0.9, 0.9), maps;
    keypointsToGaussianMaps(kp, 6, 6, 3.0, maps);
    const Tensor<double> r = randomTensor<double>(maps.shape(), rng);
    auto loss = [&] {
      Tensor<double> m2;
      keypointsToGaussianMaps(kp, 6, 6, 3.0, m2);
      return dot(m2, r);
    };
    Tensor<double> dkp;
    keypointsToGaussianMapsBackward(kp, 3.0, r, dkp);
    checkGradient("gaussian maps", kp.data(), kp.size(), loss, toVector(dkp));
  }
}

TEST_CASE("losses: values and gradient checks", "[nn][grad]") {
  Rng rng(kSeed);
  Tensor<double> p = randomTensor<double>({2, 3, 3, 2}, rng), t = randomTensor<double>({2, 3, 3, 2}, rng);
  Tensor<double> g(p.shape());
  SECTION("sum of squares and MSE") {
    g.setZero();
    const double l = sumSquaresLoss(p, t, &g);
    CHECK(l == Approx((p.array() - t.array()).square().sum() / 2));
    checkGradient("sumSquares", p.data(), p.size(), [&] { return sumSquaresLoss(p, t, nullptr); }, toVector(g));
    g.setZero();
    mseLoss(p, t, &g);
    checkGradient("mse", p.data(), p.size(), [&] { return mseLoss(p, t, nullptr); }, toVector(g));
    Tensor<double> wrong(1, 3, 3, 2);
    CHECK_THROWS_AS(mseLoss(p, wrong, nullptr), SizeError);
  }
  SECTION("L1") {
    g.setZero();
    const double l = l1Loss(p, 0.3, &g);
    CHECK(l == Approx(0.3 * p.array().abs().sum() / 2));
    checkGradient("l1", p.data(), p.size(), [&] { return l1Loss(p, 0.3, nullptr); }, toVector(g));
  }
  SECTION("temporal separation") {
    Tensor<double> traj = randomTensor<double>({2, 4, 3, 3}, rng, -0.3, 0.3), gt(traj.shape());
    gt.setZero();
    const double l = temporalSeparationLoss(traj, 0.2, 1.5, &gt);
    CHECK(l > 0);
    CHECK(l <= 1.5);
    checkGradient("separation", traj.data(), traj.size(),
                  [&] { return temporalSeparationLoss(traj, 0.2, 1.5, nullptr); }, toVector(gt));
    // Keypoints moving identically are not separated: loss is the maximum.
    Tensor<double> same(1, 3, 2, 3);
    for (int s = 0; s < 3; ++s)
      for (int k = 0; k < 2; ++k) {
        same(0, s, k, 0) = 0.1 * s + 0.5 * k;  // offset does not matter after centring
        same(0, s, k, 1) = -0.2 * s;
        same(0, s, k, 2) = 1;
      }
    CHECK(temporalSeparationLoss(same, 0.2, 1.0, nullptr) == Approx(1.0));
    // Spatially they are 0.5 apart: exp(-0.25 / (2 * 0.04)).
    CHECK(spatialSeparationLoss(same, 0.2, 1.0, nullptr) == Approx(std::exp(-0.25 / 0.08)));
    CHECK_THROWS_WITH(spatialSeparationLoss(same, 0.0, 1.0, nullptr),
                      Catch::Contains("spatialSeparationLoss: sigma must be positive"));
  }
  SECTION("spatial separation") {
    Tensor<double> traj = randomTensor<double>({2, 2, 4, 3}, rng, -0.3, 0.3), gt(traj.shape());
    gt.setZero();
    const double l = spatialSeparationLoss(traj, 0.2, 0.7, &gt);
    CHECK(l > 0);
    CHECK(l <= 0.7);
    CHECK(l != Approx(temporalSeparationLoss(traj, 0.2, 0.7, nullptr)));
    checkGradient("spatial separation", traj.data(), traj.size(),
                  [&] { return spatialSeparationLoss(traj, 0.2, 0.7, nullptr); }, toVector(gt));
  }
  SECTION("weight decay") {
    Parameter<double> w("w", {3, 2}, true), b("b", {2}, false);
    for (int i = 0; i < 6; ++i) w.value[i] = rng.uniform(-1, 1);
    b.value.setOnes();
    ParameterList<double> ps{&w, &b};
    const double l = weightDecayLoss(ps, 0.1, true);
    CHECK(l == Approx(0.1 * w.value.squaredNorm()));
    CHECK(b.grad.isZero());
    checkGradient("decay", w.value.data(), w.size(), [&] { return weightDecayLoss(ps, 0.1, false); },
                  toVector(w.grad));
  }
}

TEST_CASE("initialisers: seeded and bounded", "[nn]") {
  Parameter<float> a("a", {3, 3, 8, 16}, true), b("b", {3, 3, 8, 16}, true);
  Rng r1(7), r2(7);
  initHeUniform(a, 72, r1);
  initHeUniform(b, 72, r2);
  CHECK(a.value == b.value);
  const float bound = std::sqrt(6.0f / 72);
  CHECK(a.value.cwiseAbs().maxCoeff() <= bound);
  CHECK(a.value.cwiseAbs().maxCoeff() > 0.9f * bound);
  initGlorotUniform(b, 72, 144, r2);
  CHECK(b.value.cwiseAbs().maxCoeff() <= std::sqrt(6.0f / 216));
  CHECK_THROWS_AS(initHeUniform(a, 0, r1), ValueError);
}

TEST_CASE("adam: first step, convergence and clipping", "[nn]") {
  Parameter<double> x("x", {2}, true);
  x.value << 3, -2;
  AdamStepOptions o;
  o.learning_rate = 0.1;
  Adam<double> adam({&x}, o);
  x.grad << 10, -0.001;
  adam.step();
  // The first Adam step moves every coordinate by the learning rate.
  CHECK(x.value[0] == Approx(2.9).epsilon(1e-6));
  CHECK(x.value[1] == Approx(-1.9).epsilon(1e-3));
  for (int i = 0; i < 500; ++i) {
    x.grad = 2 * x.value;  // minimise |x|^2
    adam.step();
  }
  CHECK(x.value.norm() < 1e-2);

  auto stepOptions = [](double lr, double beta1, double beta2, double clip) {
    AdamStepOptions a;
    a.learning_rate = lr;
    a.beta1 = beta1;
    a.beta2 = beta2;
    a.epsilon = 1e-12;
    a.clip_norm = clip;
    return a;
  };
  Parameter<double> y("y", {2}, true);
  Adam<double> clipped({&y}, stepOptions(1, 0, 0, 0.5));
  y.grad << 3, 4;  // norm 5, scaled to 0.5: (0.3, 0.4); beta = 0 step = sign
  clipped.step();
  CHECK(y.value[0] == Approx(-1.0));
  CHECK(y.grad[0] == 3);  // gradients are left as they are
  SECTION("clipping with beta1, beta2 > 0: two steps computed by hand") {
    // lr 0.1, beta1 = beta2 = 0.5, clip 1. Step 1: g = (3, 4), norm 5, clipped to (0.6, 0.8):
    // m = 0.5·(0.6, 0.8) = (0.3, 0.4), v = 0.5·(0.36, 0.64) = (0.18, 0.32); bias corrections 0.5, 0.5:
    // step = 0.1/0.5 · m / sqrt(v/0.5) = (0.1, 0.1). Step 2: g = (0, 0.1), norm 0.1, not clipped:
    // m = (0.15, 0.2 + 0.05) = (0.15, 0.25), v = (0.09, 0.16 + 0.005) = (0.09, 0.165); corrections 0.75:
    // step = 0.1/0.75 · m / sqrt(v/0.75) = (0.0577350, 0.0710669). Unclipped, the second coordinate's
    // step 2 would be 0.1/0.75 · 1.05 / sqrt(4.005/0.75) = 0.0605840.
    Parameter<double> z("z", {2}, true);
    z.value << 1, 1;
    Adam<double> adam2({&z}, stepOptions(0.1, 0.5, 0.5, 1.0));
    z.grad << 3, 4;
    adam2.step();
    CHECK_THAT(z.value[0], Catch::Matchers::WithinAbs(1 - 0.1, 1e-10));
    CHECK_THAT(z.value[1], Catch::Matchers::WithinAbs(1 - 0.1, 1e-10));
    z.grad << 0, 0.1;
    adam2.step();
    CHECK_THAT(z.value[0], Catch::Matchers::WithinAbs(0.9 - 0.1 / 0.75 * 0.15 / std::sqrt(0.09 / 0.75), 1e-10));
    CHECK_THAT(z.value[1], Catch::Matchers::WithinAbs(0.9 - 0.1 / 0.75 * 0.25 / std::sqrt(0.165 / 0.75), 1e-10));
    CHECK_THAT(0.1 / 0.75 * 0.15 / std::sqrt(0.09 / 0.75), Catch::Matchers::WithinAbs(0.0577350, 1e-7));
    CHECK_THAT(0.1 / 0.75 * 0.25 / std::sqrt(0.165 / 0.75), Catch::Matchers::WithinAbs(0.0710669, 1e-7));
  }
  AdamStepOptions bad;
  bad.beta1 = 1.0;
  CHECK_THROWS_AS(Adam<double>({&y}, bad), ValueError);
}


TEST_CASE("keypoint op backward passes check what their forward passes check", "[nn]") {
  // K above kMaxKeypoints: the forward pass refused it, the backward pass wrote past its stack arrays.
  const int K = kMaxKeypoints + 44;
  Tensor<double> maps(1, 2, 2, K), kp(1, 1, K, 3), dkp(1, 1, K, 3), dmaps;
  maps.setZero();
  kp.setZero();
  dkp.setZero();
  CHECK_THROWS_WITH(heatmapsToKeypointsBackward(maps, kp, dkp, dmaps), Catch::Contains("K <= 256"));
  Tensor<double> kp2(1, 1, 2, 3), dm(1, 4, 4, 2), dkp2;
  kp2.setZero();
  dm.setZero();
  CHECK_THROWS_WITH(keypointsToGaussianMapsBackward(kp2, 0.0, dm, dkp2), Catch::Contains("sigma"));
  Tensor<double> gm;
  CHECK_THROWS_WITH(keypointsToGaussianMaps(kp2, 4, 4, 1e-200, gm), Catch::Contains("kernel width"));
}
