#pragma once
// 2-D convolution (any kernel size and stride; TensorFlow 'same' or 'valid'
// padding) with a fused activation, as im2col + Eigen GEMM (nn/gemm.hpp).
//
// For one image with input X (Cin x H*W, NHWC) the output is
//   Z = W * P + b,  Y = f(Z)
// where W is Cout x (k*k*Cin) and P the patch matrix: column p holds, for
// output pixel p, the k*k input channel vectors under the kernel (zeros
// outside the image). Backward, with G = dL/dY * f'(Y):
//   dL/dW += G * P^T,  dL/db += G * 1,  dL/dP = W^T * G  (scattered back to dX).
// A 1x1 stride-1 convolution uses X itself as P. Patches are built in blocks
// of output pixels sized to stay in the L2 cache, so P is never materialised
// for a whole image.
//
// 'same' padding follows TensorFlow: out = ceil(in / stride), total padding
// max((out-1)*stride + k - in, 0), of which floor(total/2) goes before (top,
// left) and the rest after. For k = 3, stride 2 and an even input that is 0
// before and 1 after.
//
// Stride-1 3x3 'same' layers with enough channels use Winograd F(4x4, 3x3)
// instead (nn/winograd.hpp), and in float on CPUs with AVX2 + FMA or AVX-512
// the other stride-1 layers use direct kernels that read the patches in place
// (nn/direct_conv.hpp; ConvWorkspace::algorithm chooses).
//
// Batches are split over threads (see parallel.hpp); each thread accumulates
// its own weight gradient, summed in thread order.

#include <Eigen/Core>

#include <algorithm>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/direct_conv.hpp"
#include "kinegrad/nn/gemm.hpp"
#include "kinegrad/nn/parallel.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/winograd.hpp"

namespace kinegrad {
namespace nn {

enum class Padding { Same, Valid };

struct Conv2dOptions {
  int in_channels = 0;
  int out_channels = 0;
  int kernel = 3;  ///< square kernel size
  int stride = 1;
  Padding padding = Padding::Same;
  Activation activation = Activation::None;
  double slope = 0.2;  ///< leaky ReLU slope
};

/// Output size and padding of a convolution along both axes.
struct ConvGeometry {
  int in_h = 0, in_w = 0, out_h = 0, out_w = 0, pad_top = 0, pad_left = 0;
};

inline void convAxis(int in, int k, int stride, Padding pad, int& out, int& before) {
  if (pad == Padding::Same) {
    out = (in + stride - 1) / stride;
    const int total = std::max((out - 1) * stride + k - in, 0);
    before = total / 2;
  } else {
    out = in >= k ? (in - k) / stride + 1 : 0;
    before = 0;
  }
}

inline ConvGeometry convGeometry(int in_h, int in_w, int k, int stride, Padding pad) {
  ConvGeometry g;
  g.in_h = in_h;
  g.in_w = in_w;
  convAxis(in_h, k, stride, pad, g.out_h, g.pad_top);
  convAxis(in_w, k, stride, pad, g.out_w, g.pad_left);
  return g;
}

/// How a stride-1 3x3 'same' convolution computes its forward pass and both gradients.
/// Results agree to rounding.
enum class ConvAlgorithm {
  Auto,       ///< Winograd or the direct kernels where measured faster (docs/benchmarks.md), else im2col
  Im2col,     ///< im2col + GEMM everywhere
  Winograd2,  ///< Winograd F(2x2, 3x3) (nn/winograd.hpp) wherever it applies
  Winograd4,  ///< Winograd F(4x4, 3x3) wherever it applies
  Direct,     ///< the direct kernels (nn/direct_conv.hpp) for every stride-1 layer they take
};

/// Per-thread scratch shared by all convolutions of a network.
template <class T>
class ConvWorkspace {
 public:
  struct PerThread {
    Scratch<T> patches, dpatches, grad_w, grad_b, winograd, winograd_grad;
  };
  PerThread& thread(int t) { return threads_[std::size_t(t)]; }
  void reserveThreads(int n) {
    if (int(threads_.size()) < n) threads_.resize(std::size_t(n));
  }
  /// Target size of one patch block, in scalars (≈ 256 KiB of floats).
  std::ptrdiff_t block_scalars = 65536;
  /// Threads the convolutions run on: 0 = OpenMP's maximum (1 without OpenMP). Results are
  /// bit-identical for a fixed count (static schedule, reductions in thread order).
  int num_threads = 0;
  ConvAlgorithm algorithm = ConvAlgorithm::Auto;
  /// The transformed kernels of the current Winograd pass (shared by the threads).
  Scratch<T> winograd_kernels;
  /// The packed kernels of the current direct forward pass (shared by the threads).
  Scratch<T> direct_kernels;
  /// The forward pass's transformed kernels per layer, with the kernels they came from: reused
  /// while the kernels are bit-identical (inference), recomputed after every change (training).
  struct KernelCache {
    const void* layer = nullptr;
    int tile = 0, cout = 0, cin = 0;
    std::vector<T> kernels;
    std::vector<T, Eigen::aligned_allocator<T>> transformed;
  };
  std::vector<KernelCache> kernel_cache;

 private:
  std::vector<PerThread> threads_;
};

namespace detail {

// Patch columns for output pixels [p0, p1) of one image (x: H*W*C values).
template <class T>
void im2col(const T* x, int C, const ConvGeometry& g, int k, int s, int p0, int p1, T* cols) {
  const std::ptrdiff_t kd = std::ptrdiff_t(k) * k * C;
  for (int p = p0; p < p1; ++p) {
    const int oy = p / g.out_w, ox = p % g.out_w;
    T* col = cols + std::ptrdiff_t(p - p0) * kd;
    const int ix0 = ox * s - g.pad_left;
    const bool row_inside = ix0 >= 0 && ix0 + k <= g.in_w;
    for (int ky = 0; ky < k; ++ky) {
      const int iy = oy * s - g.pad_top + ky;
      T* dst = col + std::ptrdiff_t(ky) * k * C;
      if (iy < 0 || iy >= g.in_h) {
        std::fill(dst, dst + std::ptrdiff_t(k) * C, T(0));
        continue;
      }
      const T* row = x + std::ptrdiff_t(iy) * g.in_w * C;
      if (row_inside) {
        std::copy(row + std::ptrdiff_t(ix0) * C, row + std::ptrdiff_t(ix0 + k) * C, dst);
        continue;
      }
      for (int kx = 0; kx < k; ++kx) {
        const int ix = ix0 + kx;
        T* d = dst + std::ptrdiff_t(kx) * C;
        if (ix < 0 || ix >= g.in_w)
          std::fill(d, d + C, T(0));
        else
          std::copy(row + std::ptrdiff_t(ix) * C, row + std::ptrdiff_t(ix + 1) * C, d);
      }
    }
  }
}

// dx += scatter of patch gradients for output pixels [p0, p1).
template <class T>
void col2im(const T* cols, int C, const ConvGeometry& g, int k, int s, int p0, int p1, T* dx) {
  const std::ptrdiff_t kd = std::ptrdiff_t(k) * k * C;
  for (int p = p0; p < p1; ++p) {
    const int oy = p / g.out_w, ox = p % g.out_w;
    const T* col = cols + std::ptrdiff_t(p - p0) * kd;
    for (int ky = 0; ky < k; ++ky) {
      const int iy = oy * s - g.pad_top + ky;
      if (iy < 0 || iy >= g.in_h) continue;
      for (int kx = 0; kx < k; ++kx) {
        const int ix = ox * s - g.pad_left + kx;
        if (ix < 0 || ix >= g.in_w) continue;
        const T* src = col + (std::ptrdiff_t(ky) * k + kx) * C;
        T* d = dx + (std::ptrdiff_t(iy) * g.in_w + ix) * C;
        for (int c = 0; c < C; ++c) d[c] += src[c];
      }
    }
  }
}

}  // namespace detail

template <class T>
class Conv2d {
 public:
  Conv2d() = default;
  Conv2d(std::string name, const Conv2dOptions& opt) : name_(std::move(name)), opt_(opt) {
    KINEGRAD_CHECK(opt.in_channels > 0 && opt.out_channels > 0 && opt.kernel > 0 && opt.stride > 0,
                   ValueError, "Conv2d(", name_, "): channels, kernel and stride must be positive, got in=",
                   opt.in_channels, " out=", opt.out_channels, " kernel=", opt.kernel, " stride=", opt.stride);
    weight = Parameter<T>(name_ + "/kernel", {opt.kernel, opt.kernel, opt.in_channels, opt.out_channels}, true);
    bias = Parameter<T>(name_ + "/bias", {opt.out_channels}, false);
  }

  /// He-uniform for (leaky) ReLU layers, Glorot-uniform otherwise; zero bias.
  void initialize(Rng& rng) {
    const int fan_in = opt_.kernel * opt_.kernel * opt_.in_channels;
    const int fan_out = opt_.kernel * opt_.kernel * opt_.out_channels;
    if (opt_.activation == Activation::Relu || opt_.activation == Activation::LeakyRelu)
      initHeUniform(weight, fan_in, rng);
    else
      initGlorotUniform(weight, fan_in, fan_out, rng);
    bias.value.setZero();
  }

  void parameters(ParameterList<T>& out) {
    out.push_back(&weight);
    out.push_back(&bias);
  }

  const std::string& name() const { return name_; }
  const Conv2dOptions& options() const { return opt_; }
  int kd() const { return opt_.kernel * opt_.kernel * opt_.in_channels; }

  Shape outputShape(const Shape& in) const {
    checkInput(in);
    const ConvGeometry g = convGeometry(in.h, in.w, opt_.kernel, opt_.stride, opt_.padding);
    return Shape{in.n, g.out_h, g.out_w, opt_.out_channels};
  }

  /// Multiply-adds of one forward pass of one image of this input shape.
  double macsPerImage(const Shape& in) const {
    const Shape o = outputShape(in);
    return double(o.h) * o.w * o.c * kd();
  }

  /// y = f(conv(x) + b). y is resized.
  void forward(const Tensor<T>& x, Tensor<T>& y, ConvWorkspace<T>& ws) const {
    const Shape os = outputShape(x.shape());
    y.resize(os);
    switch (winogradTile(ws)) {
      case 2:
        forwardWinograd<2>(x, y, ws);
        return;
      case 4:
        forwardWinograd<4>(x, y, ws);
        return;
      default:
        break;
    }
    if (const int mr = directRows(ws)) {
      forwardDirect(x, y, ws, mr);
      return;
    }
    const ConvGeometry g = convGeometry(x.h(), x.w(), opt_.kernel, opt_.stride, opt_.padding);
    const ConstMatrixMap<T> W(weight.value.data(), opt_.out_channels, kd());
    const int P = g.out_h * g.out_w;
    const int pb = pointwise() ? std::min(P, 1024) : blockPixels(ws, g);
    const int blocks = (P + pb - 1) / pb;
    // Work items are (image, pixel block): a single image still uses all
    // threads. Items write disjoint outputs, so no reduction is needed.
    const int items = x.n() * blocks;
    const double work = double(x.n()) * P * kd() * opt_.out_channels;
    ws.reserveThreads(chunkThreads(ws.num_threads, items, work));
    parallelChunks(ws.num_threads, items, work, [&](int t, int begin, int end) {
      auto& s = ws.thread(t);
      for (int item = begin; item < end; ++item) {
        const int i = item / blocks, p0 = (item % blocks) * pb, p1 = std::min(P, p0 + pb);
        const int cout = opt_.out_channels, np = p1 - p0;
        auto Y = y.imageMat(i).middleCols(p0, np);
        if (pointwise()) {
          gemm(Op::N, Op::N, cout, np, kd(), W.data(), cout, x.image(i) + std::ptrdiff_t(p0) * kd(), kd(), Y.data(),
               cout);
        } else {
          MatrixMap<T> cols = s.patches.matrix(kd(), np);
          detail::im2col(x.image(i), opt_.in_channels, g, opt_.kernel, opt_.stride, p0, p1, cols.data());
          gemm(Op::N, Op::N, cout, np, kd(), W.data(), cout, cols.data(), kd(), Y.data(), cout);
        }
        Y.colwise() += bias.value;
        activationForward(opt_.activation, opt_.slope, Y.array());
      }
    });
  }

  /// Accumulates dL/dW and dL/db into weight.grad and bias.grad, and writes
  /// dL/dx into *dx when dx is not null. x and y are the forward's input and
  /// output; dy (dL/dy) is used as scratch and holds dL/dz on return.
  void backward(const Tensor<T>& x, const Tensor<T>& y, Tensor<T>& dy, Tensor<T>* dx,
                ConvWorkspace<T>& ws) {
    const Shape os = outputShape(x.shape());
    checkShape(name_.c_str(), "output", y.shape(), os);
    checkShape(name_.c_str(), "output gradient", dy.shape(), os);
    // Winograd (nn/winograd.hpp) for the weight and input gradients where it applies.
    switch (winogradTile(ws)) {
      case 2:
        backwardWinograd<2>(x, y, dy, dx, ws);
        return;
      case 4:
        backwardWinograd<4>(x, y, dy, dx, ws);
        return;
      default:
        break;
    }
    if (dx) {
      dx->resize(x.shape());
      dx->setZero();  // col2im accumulates
    }
    const ConvGeometry g = convGeometry(x.h(), x.w(), opt_.kernel, opt_.stride, opt_.padding);
    const int cout = opt_.out_channels, cin = opt_.in_channels;
    const double work = 3.0 * x.n() * g.out_h * g.out_w * kd() * cout;
    const int nt = chunkThreads(ws.num_threads, x.n(), work);
    ws.reserveThreads(nt);
    const ConstMatrixMap<T> W(weight.value.data(), cout, kd());
    const int P = g.out_h * g.out_w;
    const int pb = blockPixels(ws, g);
    // The direct weight-gradient kernel takes whole MR-channel slivers of the output.
    const int mr = directRows(ws);
    const bool direct = mr > 0 && cout % mr == 0;
    const int rb = direct ? directBlockRows(ws, g, 1, x.n()) : 0;
    parallelChunks(ws.num_threads, x.n(), work, [&](int t, int begin, int end) {
      auto& s = ws.thread(t);
      MatrixMap<T> g_w = s.grad_w.matrix(cout, kd());
      MatrixMap<T> g_b = s.grad_b.matrix(cout, 1);
      g_w.setZero();
      g_b.setZero();
      for (int i = begin; i < end; ++i) {
        MatrixMap<T> G = dy.imageMat(i);
        if (direct)  // (block by block, with the activation gradient: the block's dL/dz stays in cache)
          directWeightGradient(x, y, i, G, g, mr, rb, s.patches, g_w, g_b);
        else
          activationGradAndBias(y.image(i), G, g_b);
        if (pointwise()) {
          gemmAccumulate(Op::N, Op::T, cout, kd(), P, G.data(), cout, x.image(i), kd(), g_w.data(), cout);
          if (dx) gemm(Op::T, Op::N, kd(), P, cout, W.data(), cout, G.data(), cout, dx->image(i), kd());
          continue;
        }
        for (int p0 = 0; p0 < P; p0 += pb) {
          const int p1 = std::min(P, p0 + pb);
          const int np = p1 - p0;
          const T* Gb = G.data() + std::ptrdiff_t(p0) * cout;
          if (!direct) {
            MatrixMap<T> cols = s.patches.matrix(kd(), np);
            detail::im2col(x.image(i), cin, g, opt_.kernel, opt_.stride, p0, p1, cols.data());
            gemmAccumulate(Op::N, Op::T, cout, kd(), np, Gb, cout, cols.data(), kd(), g_w.data(), cout);
          } else if (!dx) {
            break;
          }
          if (dx) {
            MatrixMap<T> dcols = s.dpatches.matrix(kd(), np);
            gemm(Op::T, Op::N, kd(), np, cout, W.data(), cout, Gb, cout, dcols.data(), kd());
            detail::col2im(dcols.data(), cin, g, opt_.kernel, opt_.stride, p0, p1, dx->image(i));
          }
        }
      }
    });
    sumThreadGradients(nt, ws);
  }

  Parameter<T> weight, bias;

 private:
  void sumThreadGradients(int nt, ConvWorkspace<T>& ws) {
    const int cout = opt_.out_channels;
    MatrixMap<T> d_w(weight.grad.data(), cout, kd());
    for (int t = 0; t < nt; ++t) {
      d_w += ws.thread(t).grad_w.matrix(cout, kd());
      bias.grad += ws.thread(t).grad_b.matrix(cout, 1);
    }
  }
  // G <- G * f'(y) for one image (in place) and g_b += its column sums: fused and vectorised for
  // the CPU (detail::BiasGradPass) in float with ReLU, leaky ReLU or none, where there is a kernel.
  void activationGradAndBias(const T* y, MatrixMap<T>& G, MatrixMap<T>& g_b) const {
    if constexpr (std::is_same<T, float>::value) {
      const detail::DirectActivation act = detail::directActivation(opt_.activation);
      if (detail::directConvRows() > 0 && act != detail::DirectActivation::Later) {
        detail::vectorPassDispatch<detail::BiasGradPass>(act, float(opt_.slope), y, G.data(), int(G.rows()),
                                                         std::ptrdiff_t(G.cols()), g_b.data());
        return;
      }
    }
    const ConstMatrixMap<T> Y(y, G.rows(), G.cols());
    activationBackward(opt_.activation, opt_.slope, Y.array(), G.array());
    g_b.noalias() += G.rowwise().sum();
  }
  bool pointwise() const { return opt_.kernel == 1 && opt_.stride == 1; }
  // MR of the direct kernels for this layer (0: not taken). They take stride-1 layers (not 1x1,
  // which use x itself as the patches) with k * cin a multiple of 3, in float, on CPUs with AVX2 +
  // FMA or AVX-512. Auto gives them the layers Winograd does not take with at most 256 taps (one
  // k block of the GEMM, so the forward sums in im2col's order): measured on the first layer,
  // bench_nn BM_Conv3x3FirstLayer (docs/benchmarks.md).
  int directRows(const ConvWorkspace<T>& ws) const {
    if constexpr (!std::is_same<T, float>::value) {
      (void)ws;
      return 0;
    } else {
      if (opt_.stride != 1 || opt_.kernel == 1 || (opt_.kernel * opt_.in_channels) % 3 != 0) return 0;
      if (ws.algorithm == ConvAlgorithm::Auto) {
        if (winogradTile(ws) != 0 || kd() > kDirectMaxTaps) return 0;
      } else if (ws.algorithm != ConvAlgorithm::Direct) {
        return 0;
      }
      return detail::directConvRowsFor(opt_.out_channels);
    }
  }
  // Output rows per block of the direct kernels: the block's dL/dz (or output) about
  // block_scalars, and at least `threads` blocks over n images.
  int directBlockRows(const ConvWorkspace<T>& ws, const ConvGeometry& g, int threads, int n) const {
    const std::ptrdiff_t per_row = std::ptrdiff_t(g.out_w) * std::max(opt_.out_channels, opt_.in_channels);
    int rb = int(std::clamp<std::ptrdiff_t>(ws.block_scalars / std::max<std::ptrdiff_t>(1, per_row), 1, g.out_h));
    if (n > 0 && n < threads) {
      const int per_image = (threads + n - 1) / n;
      rb = std::min(rb, std::max(1, (g.out_h + per_image - 1) / per_image));
    }
    return rb;
  }
  void forwardDirect(const Tensor<T>& x, Tensor<T>& y, ConvWorkspace<T>& ws, int mr) const {
    if constexpr (std::is_same<T, float>::value) {
      const ConvGeometry g = convGeometry(x.h(), x.w(), opt_.kernel, opt_.stride, opt_.padding);
      const int cin = opt_.in_channels, cout = opt_.out_channels, k = opt_.kernel, Wp = g.out_w + k - 1;
      float* Ap = ws.direct_kernels.get(std::ptrdiff_t((cout + mr - 1) / mr * mr) * kd());
      detail::directPackKernels(weight.value.data(), cout, kd(), mr, Ap);
      const double work = double(x.n()) * g.out_h * g.out_w * kd() * cout;
      const int rb = directBlockRows(ws, g, chunkThreads(ws.num_threads, x.n() * g.out_h, work), x.n());
      const int blocks = (g.out_h + rb - 1) / rb, items = x.n() * blocks;
      const detail::DirectActivation act = detail::directActivation(opt_.activation);
      ws.reserveThreads(chunkThreads(ws.num_threads, items, work));
      parallelChunks(ws.num_threads, items, work, [&](int t, int begin, int end) {
        float* xp = ws.thread(t).patches.get(std::ptrdiff_t(rb + k - 1) * Wp * cin + detail::directConvSlack(k, cin));
        for (int item = begin; item < end; ++item) {
          const int i = item / blocks, oy0 = (item % blocks) * rb, oy1 = std::min(g.out_h, oy0 + rb);
          detail::directPadRows(x.image(i), x.h(), x.w(), cin, k, g.pad_top, g.pad_left, g.out_w, oy0, oy1, xp);
          float* yb = y.image(i) + std::ptrdiff_t(oy0) * g.out_w * cout;
          detail::directPassDispatch<detail::DirectForwardPass>(mr, static_cast<const float*>(xp), cin, k, oy1 - oy0,
                                                                g.out_w, static_cast<const float*>(Ap), cout,
                                                                bias.value.data(), act, float(opt_.slope), yb);
          if (act == detail::DirectActivation::Later) {
            const std::ptrdiff_t p0 = std::ptrdiff_t(oy0) * g.out_w, np = std::ptrdiff_t(oy1 - oy0) * g.out_w;
            activationForward(opt_.activation, opt_.slope, y.imageMat(i).middleCols(p0, np).array());
          }
        }
      });
    } else {
      (void)x, (void)y, (void)ws, (void)mr;
    }
  }
  // For image i, in blocks of rb output rows: G <- dL/dz (activationGradAndBias, g_b += its sums),
  // then g_w += dL/dz times the patches by the direct kernel.
  void directWeightGradient(const Tensor<T>& x, const Tensor<T>& y, int i, MatrixMap<T>& G, const ConvGeometry& g,
                            int mr, int rb, Scratch<T>& scratch, MatrixMap<T>& g_w, MatrixMap<T>& g_b) const {
    if constexpr (std::is_same<T, float>::value) {
      const int cin = opt_.in_channels, cout = opt_.out_channels, k = opt_.kernel, Wp = g.out_w + k - 1;
      float* xp = scratch.get(std::ptrdiff_t(rb + k - 1) * Wp * cin + detail::directConvSlack(k, cin));
      for (int oy0 = 0; oy0 < g.out_h; oy0 += rb) {
        const int oy1 = std::min(g.out_h, oy0 + rb);
        const std::ptrdiff_t p0 = std::ptrdiff_t(oy0) * g.out_w, np = std::ptrdiff_t(oy1 - oy0) * g.out_w;
        MatrixMap<T> Gb(G.data() + p0 * cout, cout, np);
        activationGradAndBias(y.image(i) + p0 * cout, Gb, g_b);
        detail::directPadRows(x.image(i), x.h(), x.w(), cin, k, g.pad_top, g.pad_left, g.out_w, oy0, oy1, xp);
        const float* dz = Gb.data();
        detail::directPassDispatch<detail::DirectWeightGradPass>(mr, static_cast<const float*>(xp), cin, k,
                                                                 oy1 - oy0, g.out_w, dz, cout, g_w.data());
      }
    } else {
      (void)x, (void)y, (void)i, (void)G, (void)g, (void)mr, (void)rb, (void)scratch, (void)g_w, (void)g_b;
    }
  }
  bool winogradApplies() const { return opt_.kernel == 3 && opt_.stride == 1 && opt_.padding == Padding::Same; }
  // The Winograd tile size m of this layer (0: im2col). Auto, measured per layer (bench_nn,
  // docs/benchmarks.md): F(4x4, 3x3) for the layers with >= 16 input and output channels; im2col
  // for fewer (the first layer, 6 input channels), where the transforms cost more than they save.
  int winogradTile(const ConvWorkspace<T>& ws) const {
    if (!winogradApplies()) return 0;
    switch (ws.algorithm) {
      case ConvAlgorithm::Im2col:
      case ConvAlgorithm::Direct:
        return 0;
      case ConvAlgorithm::Winograd2:
        return 2;
      case ConvAlgorithm::Winograd4:
        return 4;
      case ConvAlgorithm::Auto:
        break;
    }
    return opt_.in_channels >= kWinogradMinChannels && opt_.out_channels >= kWinogradMinChannels ? kAutoTile : 0;
  }
  // Tiles per Winograd block: the transformed tiles and their products take up to 8 x block_scalars
  // (larger GEMMs; measured 3-7 % faster than 2 x, docs/benchmarks.md).
  template <int m>
  static std::ptrdiff_t winogradBlockTiles(const ConvWorkspace<T>& ws, int cin, int cout) {
    constexpr int a = detail::WinogradMatrices<m>::a;
    return std::max<std::ptrdiff_t>(1, 8 * ws.block_scalars / (a * a * std::ptrdiff_t(cin + cout)));
  }
  template <int m>
  static int winogradTileRows(const ConvWorkspace<T>& ws, int cin, int cout, int width) {
    return int(std::max<std::ptrdiff_t>(1, winogradBlockTiles<m>(ws, cin, cout) / ((width + m - 1) / m)));
  }
  // Images per Winograd block when an image has few tiles (16 px: 16 tiles of 4 x 4): several
  // images in one block make the products larger. 1 = blocks of tile rows of one image. At least
  // `threads` blocks are kept.
  template <int m>
  int winogradImageGroup(const ConvWorkspace<T>& ws, int n, int h, int w, int threads) const {
    const std::ptrdiff_t per_image = std::ptrdiff_t((h + m - 1) / m) * ((w + m - 1) / m);
    const std::ptrdiff_t budget = winogradBlockTiles<m>(ws, opt_.in_channels, opt_.out_channels);
    if (n < 2 || 2 * per_image > budget) return 1;
    const int by_budget = int(std::min<std::ptrdiff_t>(n, budget / per_image));
    return std::max(1, std::min(by_budget, (n + threads - 1) / threads));
  }
  template <int m>
  void forwardWinograd(const Tensor<T>& x, Tensor<T>& y, ConvWorkspace<T>& ws) const {
    const int cin = opt_.in_channels, cout = opt_.out_channels, H = x.h(), W = x.w();
    const T* U = cachedKernels<m>(ws);
    const int th = (H + m - 1) / m, tw = (W + m - 1) / m;
    int tr = std::min(th, winogradTileRows<m>(ws, cin, cout, W));
    const double work = double(x.n()) * H * W * kd() * cout;
    // Fewer images than threads (inference): split each image into a multiple of threads / n
    // blocks of equal size, so that the threads get the same work.
    const int threads = chunkThreads(ws.num_threads, x.n() * th, work);
    if (x.n() > 0 && x.n() < threads) {
      const int per_image = (threads + x.n() - 1) / x.n();
      int nb = std::max((th + tr - 1) / tr, per_image);
      nb = (nb + per_image - 1) / per_image * per_image;
      tr = std::max(1, (th + nb - 1) / nb);
    }
    const int group = winogradImageGroup<m>(ws, x.n(), H, W, chunkThreads(ws.num_threads, x.n(), work));
    if (group > 1) {
      const int items = (x.n() + group - 1) / group;
      ws.reserveThreads(chunkThreads(ws.num_threads, items, work));
      parallelChunks(ws.num_threads, items, work, [&](int t, int begin, int end) {
        T* scratch =
            ws.thread(t).winograd.get(detail::winogradScratch<m>(cin, cout, std::ptrdiff_t(group) * th * tw));
        for (int item = begin; item < end; ++item) {
          const int i0 = item * group, ni = std::min(group, x.n() - i0);
          detail::winogradTiles<m>(x.image(i0), H, W, cin, cout, U, 0, th, scratch, y.image(i0), ni);
          for (int i = i0; i < i0 + ni; ++i) {
            auto Y = y.imageMat(i);
            Y.colwise() += bias.value;
            activationForward(opt_.activation, opt_.slope, Y.array());
          }
        }
      });
      return;
    }
    const int blocks = (th + tr - 1) / tr, items = x.n() * blocks;
    ws.reserveThreads(chunkThreads(ws.num_threads, items, work));
    parallelChunks(ws.num_threads, items, work, [&](int t, int begin, int end) {
      T* scratch = ws.thread(t).winograd.get(detail::winogradScratch<m>(cin, cout, std::ptrdiff_t(tr) * tw));
      for (int item = begin; item < end; ++item) {
        const int i = item / blocks, r0 = (item % blocks) * tr, r1 = std::min(th, r0 + tr);
        detail::winogradTiles<m>(x.image(i), H, W, cin, cout, U, r0, r1, scratch, y.image(i));
        const int p0 = m * r0 * W, p1 = std::min(H, m * r1) * W;
        auto Y = y.imageMat(i).middleCols(p0, p1 - p0);
        Y.colwise() += bias.value;
        activationForward(opt_.activation, opt_.slope, Y.array());
      }
    });
  }
  // The forward's transformed kernels from ws.kernel_cache, recomputed when the kernels changed.
  template <int m>
  const T* cachedKernels(ConvWorkspace<T>& ws) const {
    constexpr int a = detail::WinogradMatrices<m>::a;
    const int cin = opt_.in_channels, cout = opt_.out_channels;
    const T* w = weight.value.data();
    const std::size_t nw = std::size_t(weight.value.size());
    typename ConvWorkspace<T>::KernelCache* entry = nullptr;
    for (auto& e : ws.kernel_cache)
      if (e.layer == this && e.tile == m && e.cout == cout && e.cin == cin) entry = &e;
    if (entry && entry->kernels.size() == nw && std::memcmp(entry->kernels.data(), w, nw * sizeof(T)) == 0)
      return entry->transformed.data();
    if (!entry) {
      // Layers that no longer exist leave entries behind: start over rather than grow without bound.
      if (ws.kernel_cache.size() >= kMaxCachedLayers) ws.kernel_cache.clear();
      ws.kernel_cache.emplace_back();
      entry = &ws.kernel_cache.back();
      entry->layer = this;
      entry->tile = m;
      entry->cout = cout;
      entry->cin = cin;
    }
    entry->kernels.assign(w, w + nw);
    entry->transformed.resize(std::size_t(a * a) * std::size_t(cout) * std::size_t(cin));
    detail::winogradKernels<m>(w, cout, cin, false, entry->transformed.data(), static_cast<T*>(nullptr));
    return entry->transformed.data();
  }
  template <int m>
  void backwardWinograd(const Tensor<T>& x, const Tensor<T>& y, Tensor<T>& dy, Tensor<T>* dx, ConvWorkspace<T>& ws) {
    constexpr int a = detail::WinogradMatrices<m>::a;
    if (dx) dx->resize(x.shape());  // every pixel is written
    const int cout = opt_.out_channels, cin = opt_.in_channels, H = x.h(), W = x.w();
    const double work = 3.0 * x.n() * H * W * kd() * cout;
    const int nt = chunkThreads(ws.num_threads, x.n(), work);
    ws.reserveThreads(nt);
    const int th = (H + m - 1) / m, tw = (W + m - 1) / m;
    const int tile_rows = std::min(th, winogradTileRows<m>(ws, cout, cin, W));
    const int group = winogradImageGroup<m>(ws, x.n(), H, W, nt);
    const std::ptrdiff_t mat = std::ptrdiff_t(cout) * cin;
    const T* U = nullptr;  // the input gradient's kernels: rotated, channels swapped
    if (dx) {
      T* u = ws.winograd_kernels.get(detail::winogradKernelScratch(cout, cin) + a * a * mat);
      detail::winogradKernels<m>(weight.value.data(), cout, cin, true, u, u + a * a * mat);
      U = u;
    }
    parallelChunks(ws.num_threads, x.n(), work, [&](int t, int begin, int end) {
      auto& s = ws.thread(t);
      MatrixMap<T> g_w = s.grad_w.matrix(cout, kd());
      MatrixMap<T> g_b = s.grad_b.matrix(cout, 1);
      g_w.setZero();
      g_b.setZero();
      T* dU = s.winograd_grad.get(a * a * mat);
      std::fill(dU, dU + a * a * mat, T(0));
      const std::ptrdiff_t tiles = group > 1 ? std::ptrdiff_t(group) * th * tw : std::ptrdiff_t(tile_rows) * tw;
      T* scratch = s.winograd.get(detail::winogradScratch<m>(cin, cout, tiles));
      for (int i = begin; i < end; ++i) {
        MatrixMap<T> G = dy.imageMat(i);
        activationGradAndBias(y.image(i), G, g_b);
      }
      if (group > 1) {
        for (int i0 = begin; i0 < end; i0 += group) {
          const int ni = std::min(group, end - i0);
          detail::winogradWeightGradientTiles<m>(x.image(i0), dy.image(i0), H, W, cin, cout, 0, th, scratch, dU, ni);
          if (dx) detail::winogradTiles<m>(dy.image(i0), H, W, cout, cin, U, 0, th, scratch, dx->image(i0), ni);
        }
      } else {
        for (int i = begin; i < end; ++i)
          for (int r0 = 0; r0 < th; r0 += tile_rows) {
            const int r1 = std::min(th, r0 + tile_rows);
            detail::winogradWeightGradientTiles<m>(x.image(i), dy.image(i), H, W, cin, cout, r0, r1, scratch, dU);
            if (dx) detail::winogradTiles<m>(dy.image(i), H, W, cout, cin, U, r0, r1, scratch, dx->image(i));
          }
      }
      detail::winogradKernelGradient<m>(dU, cout, cin, g_w.data());
    });
    sumThreadGradients(nt, ws);
  }
  void checkInput(const Shape& in) const {
    KINEGRAD_CHECK(in.c == opt_.in_channels, SizeError, "Conv2d(", name_, "): input channels: expected ",
                   opt_.in_channels, ", got ", in.c, " (input shape ", in.str(), ")");
    const ConvGeometry g = convGeometry(in.h, in.w, opt_.kernel, opt_.stride, opt_.padding);
    KINEGRAD_CHECK(g.out_h > 0 && g.out_w > 0, SizeError, "Conv2d(", name_, "): input ", in.str(),
                   " gives no output with the ", opt_.kernel, "x", opt_.kernel, " kernel, stride ", opt_.stride,
                   " and ", opt_.padding == Padding::Valid ? "'valid'" : "'same'", " padding");
  }
  int blockPixels(const ConvWorkspace<T>& ws, const ConvGeometry& g) const {
    const std::ptrdiff_t per = std::max<std::ptrdiff_t>(1, ws.block_scalars / kd());
    // Whole output rows keep the blocks regular.
    const std::ptrdiff_t rows = std::max<std::ptrdiff_t>(1, per / g.out_w);
    return int(std::min<std::ptrdiff_t>(rows * g.out_w, std::ptrdiff_t(g.out_h) * g.out_w));
  }

  static constexpr int kWinogradMinChannels = 16;
  static constexpr int kAutoTile = 4;
  static constexpr int kDirectMaxTaps = 256;
  static constexpr std::size_t kMaxCachedLayers = 256;

  std::string name_;
  Conv2dOptions opt_;
};

}  // namespace nn
}  // namespace kinegrad
