#pragma once
// Direct ("implicit GEMM") convolution kernels for the stride-1 layers that Winograd does not take:
// in the keypoint network, the first layer (6 input channels, 3x3, 64 x 64).
//
// im2col copies every input value k*k times into patch columns, and the GEMM then packs them once
// more; for a layer with few input channels those copies cost as much as the products (the first
// layer spent 29 % of its time in im2col and memmove, docs/benchmarks.md). Here the micro-kernels
// read the patches straight out of a zero-padded copy of the input rows:
//  - The padded rows are Wp = out_w + k - 1 pixels wide. Number the output pixels of a block of
//    rows "wide", q = oy * Wp + ox, including the k - 1 columns past each row's end: then the patch
//    of pixel q, kernel row ky, is the k*C contiguous values at xp + (q + ky Wp) C, and the patches
//    of NR consecutive pixels are NR columns C apart. That is the GEMM's direct read of B
//    (nn/gemm.hpp) with ldb = C, in k segments (one per kernel row). The wide pixels past a row's
//    end are computed and dropped (2 in 66 for the first layer).
//  - Forward: MR output channels x NR wide pixels per micro-tile, summed over k*k*C in the same
//    order as im2col's GEMM (one k block, up to 256), bias and (leaky) ReLU applied in registers.
//  - Weight gradient: MR output channels x NR kernel taps per micro-tile, summed over the pixels
//    of the block; the NR taps are read as groups of three consecutive values (which k*C % 3 == 0
//    keeps inside one kernel row), so the kernel needs NR / 3 pointers.
// Float only, compiled for AVX-512 or AVX2 + FMA through function-level targets (the GEMM's
// dispatch, whatever the build's flags); elsewhere the layers use im2col.

#include <algorithm>
#include <cstddef>
#include <cstring>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/gemm.hpp"
#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {
namespace detail {

/// Output channels per micro-tile (MR) of the direct kernels on this CPU: 32 with AVX-512, 16 with
/// AVX2 + FMA, 0 where there is no direct kernel (the layers then use im2col).
inline int directConvRows() {
#if KINEGRAD_NN_GEMM_DISPATCH
  static const int rows = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return 32;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return 16;
    return 0;
  }();
  return rows;
#else
  return 0;
#endif
}

/// Zeros past the padded rows that the last micro-tile of a block may read, in scalars.
inline std::ptrdiff_t directConvSlack(int k, int C) { return std::ptrdiff_t(16 + k) * C; }

/// The padded input rows of output rows [oy0, oy1) of a stride-1 convolution: rows
/// oy0 - pad_top .. oy1 + k - 2 - pad_top of the H x W x C image x, each as Wp = out_w + k - 1
/// pixels from column -pad_left, zero outside the image; then directConvSlack zeros.
template <class T>
void directPadRows(const T* x, int H, int W, int C, int k, int pad_top, int pad_left, int out_w, int oy0, int oy1,
                   T* xp) {
  const int Wp = out_w + k - 1, rows = oy1 - oy0 + k - 1;
  const std::ptrdiff_t row_len = std::ptrdiff_t(Wp) * C;
  // Input columns [c0, c1) land at padded columns [c0 + pad_left, c1 + pad_left).
  const int c0 = std::max(0, -pad_left), c1 = std::min(W, Wp - pad_left);
  for (int r = 0; r < rows; ++r) {
    T* dst = xp + r * row_len;
    const int iy = oy0 + r - pad_top;
    if (iy < 0 || iy >= H || c1 <= c0) {
      std::fill(dst, dst + row_len, T(0));
      continue;
    }
    const std::ptrdiff_t lead = std::ptrdiff_t(c0 + pad_left) * C, body = std::ptrdiff_t(c1 - c0) * C;
    std::fill(dst, dst + lead, T(0));
    std::memcpy(dst + lead, x + (std::ptrdiff_t(iy) * W + c0) * C, std::size_t(body) * sizeof(T));
    std::fill(dst + lead + body, dst + row_len, T(0));
  }
  T* tail = xp + rows * row_len;
  std::fill(tail, tail + directConvSlack(k, C), T(0));
}

/// W (cout x kd, column-major) as MR-row slivers of kd columns, zero past row cout: the forward
/// kernel's A operand.
inline void directPackKernels(const float* w, int cout, int kd, int MR, float* out) {
  for (int s = 0; s < cout; s += MR) {
    const int rows = std::min(MR, cout - s);
    float* dst = out + std::ptrdiff_t(s) * kd;
    for (int p = 0; p < kd; ++p) {
      for (int r = 0; r < rows; ++r) dst[p * MR + r] = w[std::ptrdiff_t(p) * cout + s + r];
      for (int r = rows; r < MR; ++r) dst[p * MR + r] = 0.0f;
    }
  }
}

/// Which activation the forward kernel applies in registers (others run afterwards, as a pass).
enum class DirectActivation { None, Relu, LeakyRelu, Later };

inline DirectActivation directActivation(Activation a) {
  switch (a) {
    case Activation::None: return DirectActivation::None;
    case Activation::Relu: return DirectActivation::Relu;
    case Activation::LeakyRelu: return DirectActivation::LeakyRelu;
    default: return DirectActivation::Later;
  }
}

// v <- f(v), in place (a vector passed or returned by value would change the ABI warning-wise).
template <class V>
KINEGRAD_ALWAYS_INLINE void directActivate(V& v, DirectActivation act, float slope) {
  // The same operations as activationForward: max(z, 0) and max(z, a z).
  if (act == DirectActivation::Relu) {
    v = v > V{} ? v : V{};
  } else if (act == DirectActivation::LeakyRelu) {
    const V s = slope * v;
    v = v > s ? v : s;
  }
}

/// acc[r NR + c] = sum over the k kernel rows and their k*C taps of rows r W .. r W + W of the
/// packed kernels (ap, MR = R W floats per tap) times the patch of wide pixel c (b + c C, kernel
/// row ky at + ky row_len): the GEMM's micro-tile (gemmMicroTile) in k segments. A function of
/// its own so that the accumulators are all that is live across the loop (inlined into the pass,
/// an accumulator was spilled).
template <class V, int W, int R, int NR>
KINEGRAD_ALWAYS_INLINE void directForwardTile(const float* ap, const float* b, int C, std::ptrdiff_t row_len, int k,
                                              int kc, V* acc) {
  constexpr int MR = R * W;
#pragma GCC unroll 32
  for (int c = 0; c < R * NR; ++c) acc[c] = V{};
  for (int ky = 0; ky < k; ++ky, b += row_len) {
    const float* g[NR / 3];
    for (int q = 0; q < NR / 3; ++q) g[q] = b + 3 * q * C;
    for (int p = 0; p < kc; ++p, ap += MR) {
      V a[R];
#pragma GCC unroll 2
      for (int r = 0; r < R; ++r) std::memcpy(&a[r], ap + r * W, sizeof(V));
#pragma GCC unroll 16
      for (int c = 0; c < NR; ++c) {
        const float bv = g[c / 3][p + (c % 3) * C];
#pragma GCC unroll 2
        for (int r = 0; r < R; ++r) acc[r * NR + c] += a[r] * bv;
      }
    }
  }
}

/// Forward over output rows [0, rows) of a block: y (NHWC, the block's first pixel) = f(W * patches
/// + b). xp: the block's padded rows (directPadRows); Ap: the packed kernels (directPackKernels).
struct DirectForwardPass {
  template <class V, int W, int R, int NR>
  KINEGRAD_ALWAYS_INLINE static void run(const float* xp, int C, int k, int rows, int out_w, const float* Ap,
                                         int cout, const float* bias, DirectActivation act, float slope, float* y) {
    constexpr int MR = R * W;
    static_assert(NR % 3 == 0, "DirectForwardPass: NR must be a multiple of 3");
    static_assert(NR <= 18, "DirectForwardPass: directConvSlack covers NR <= 18");
    const int Wp = out_w + k - 1, kc = k * C, kd = k * kc;
    const std::ptrdiff_t Q = std::ptrdiff_t(rows) * Wp, row_len = std::ptrdiff_t(Wp) * C;
    std::ptrdiff_t oy = 0, ox = 0;  // of wide pixel q0
    for (std::ptrdiff_t q0 = 0; q0 < Q; q0 += NR) {
      // The epilogue's bias vectors and slope are loop invariants that GCC hoists out of the
      // whole nest, where they took the registers of an accumulator (spilled in the k loop: the
      // pass ran at half speed). Laundering them through an empty asm per tile keeps them local.
#if KINEGRAD_NN_GEMM_DISPATCH  // (GCC or Clang on x86-64: the only builds that instantiate the pass)
      __asm__("" : "+r"(bias), "+m"(slope));
#endif
      const float* b = xp + q0 * C;
      // Where the tile's pixels go in y, -1 for the wide pixels past a row's end and past Q.
      std::ptrdiff_t dst[NR];
      for (int c = 0; c < NR; ++c) {
        dst[c] = q0 + c < Q && ox < out_w ? (oy * out_w + ox) * cout : -1;
        if (++ox == Wp) ox = 0, ++oy;
      }
      for (int s = 0; s < cout; s += MR) {
        V acc[R * NR];
        directForwardTile<V, W, R, NR>(Ap + std::ptrdiff_t(s) * kd, b, C, row_len, k, kc, acc);
        const int nrows = std::min(MR, cout - s);
        float bias_tile[MR] = {};
        std::memcpy(bias_tile, bias + s, std::size_t(nrows) * sizeof(float));
        V bv[R];
        for (int r = 0; r < R; ++r) std::memcpy(&bv[r], bias_tile + r * W, sizeof(V));
#pragma GCC unroll 16
        for (int c = 0; c < NR; ++c) {
          if (dst[c] < 0) continue;
          float* out = y + dst[c] + s;
          float tile[MR];
#pragma GCC unroll 2
          for (int r = 0; r < R; ++r) {
            V v = acc[r * NR + c] + bv[r];
            directActivate(v, act, slope);
            std::memcpy(nrows == MR ? out + r * W : tile + r * W, &v, sizeof(V));
          }
          if (nrows < MR) std::memcpy(out, tile, std::size_t(nrows) * sizeof(float));
        }
      }
    }
  }
};

/// Weight gradient over output rows [0, rows) of a block: gw (cout x kd, column-major) += G
/// patches^T, G the block's dL/dz (NHWC, cout a multiple of MR). xp: the block's padded rows.
struct DirectWeightGradPass {
  template <class V, int W, int R, int NR>
  KINEGRAD_ALWAYS_INLINE static void run(const float* xp, int C, int k, int rows, int out_w, const float* G,
                                         int cout, float* gw) {
    constexpr int MR = R * W;
    static_assert(NR % 3 == 0, "DirectWeightGradPass: NR must be a multiple of 3");
    const int Wp = out_w + k - 1, kc = k * C, kd = k * kc;
    const std::ptrdiff_t row_len = std::ptrdiff_t(Wp) * C;
    for (int s = 0; s < cout; s += MR) {
      for (int k0 = 0; k0 < kd; k0 += NR) {
        const int cols = std::min(NR, kd - k0);
        // Taps k0 + 3q .. k0 + 3q + 2 lie in one kernel row (k*C % 3 == 0); groups past kd read
        // tap 0 and are dropped.
        const float* g[NR / 3];
        for (int q = 0; q < NR / 3; ++q) {
          const int tap = k0 + 3 * q;
          g[q] = 3 * q < cols ? xp + (tap / kc) * row_len + tap % kc : xp;
        }
        V acc[R * NR];
#pragma GCC unroll 32
        for (int c = 0; c < R * NR; ++c) acc[c] = V{};
        for (int oy = 0; oy < rows; ++oy) {
          const float* a = G + std::ptrdiff_t(oy) * out_w * cout + s;
          std::ptrdiff_t off = oy * row_len;
          for (int ox = 0; ox < out_w; ++ox, a += cout, off += C) {
            V av[R];
#pragma GCC unroll 2
            for (int r = 0; r < R; ++r) std::memcpy(&av[r], a + r * W, sizeof(V));
#pragma GCC unroll 16
            for (int c = 0; c < NR; ++c) {
              const float bv = g[c / 3][off + c % 3];
#pragma GCC unroll 2
              for (int r = 0; r < R; ++r) acc[r * NR + c] += av[r] * bv;
            }
          }
        }
        for (int c = 0; c < cols; ++c) {
          float* dst = gw + std::ptrdiff_t(k0 + c) * cout + s;
#pragma GCC unroll 2
          for (int r = 0; r < R; ++r) {
            V d;
            std::memcpy(&d, dst + r * W, sizeof(V));
            d += acc[r * NR + c];
            std::memcpy(dst + r * W, &d, sizeof(V));
          }
        }
      }
    }
  }
};

/// The first pass of a layer's backward, fused: g <- g * f'(y) over `pixels` NHWC columns of
/// `cout` channels (f = None, ReLU or leaky ReLU, from the output y as activationBackward), and
/// gb += the column sums of the result. One read of y and g, where activationBackward and
/// Eigen's rowwise sum read g twice at the build's SSE level (14 % of the first layer's time at
/// plain -O3). Channels in vectors of W, one vector of channels per sweep (a cache line with
/// AVX-512); the cout % W rest one at a time.
struct BiasGradPass {
  template <class V, int W, int R, int NR>
  KINEGRAD_ALWAYS_INLINE static void run(DirectActivation act, float slope, const float* y, float* g, int cout,
                                         std::ptrdiff_t pixels, float* gb) {
    const int vec = cout / W * W;
    for (int c0 = 0; c0 < vec; c0 += W) {
      V sum{};
      const V a = V{} + slope, one = V{} + 1.0f;
      for (std::ptrdiff_t p = 0; p < pixels; ++p) {
        V yv, gv;
        std::memcpy(&yv, y + p * cout + c0, sizeof(V));
        std::memcpy(&gv, g + p * cout + c0, sizeof(V));
        if (act == DirectActivation::Relu) gv = yv > V{} ? gv : V{};
        if (act == DirectActivation::LeakyRelu) gv *= yv > V{} ? one : a;
        std::memcpy(g + p * cout + c0, &gv, sizeof(V));
        sum += gv;
      }
      float lanes[W];
      std::memcpy(lanes, &sum, sizeof(V));
      for (int l = 0; l < W; ++l) gb[c0 + l] += lanes[l];
    }
    for (int c = vec; c < cout; ++c) {
      float sum = 0.0f;
      for (std::ptrdiff_t p = 0; p < pixels; ++p) {
        float gv = g[p * cout + c];
        if (act == DirectActivation::Relu) gv = y[p * cout + c] > 0.0f ? gv : 0.0f;
        if (act == DirectActivation::LeakyRelu) gv *= y[p * cout + c] > 0.0f ? 1.0f : slope;
        g[p * cout + c] = gv;
        sum += gv;
      }
      gb[c] += sum;
    }
  }
};

#if KINEGRAD_NN_GEMM_DISPATCH
// The passes above for each kernel: 2 vectors of channel rows (32 with AVX-512, 16 with AVX2) by
// 12 or 6 columns; Narrow, for layers with at most 8 output channels on either ISA, 1 vector of 8
// rows by 12 columns (the wide tiles would multiply zero rows: 24 of 32 for the detector's F = 8).
template <class Pass, class... A>
__attribute__((target("avx512f,fma"), noinline)) void directPassAvx512(A... args) {
  Pass::template run<GemmV16, 16, 2, 12>(args...);
}
template <class Pass, class... A>
__attribute__((target("avx2,fma"), noinline)) void directPassAvx2(A... args) {
  Pass::template run<GemmV8, 8, 2, 6>(args...);
}
template <class Pass, class... A>
__attribute__((target("avx2,fma"), noinline)) void directPassNarrow(A... args) {
  Pass::template run<GemmV8, 8, 1, 12>(args...);
}
#endif

/// The channel rows (MR) of the direct kernel for a layer with `cout` output channels on this CPU:
/// directConvRows(), or 8 (the narrow kernel) for at most 8 channels; 0: no kernel.
inline int directConvRowsFor(int cout) {
  const int mr = directConvRows();
  return mr > 0 && cout <= 8 ? 8 : mr;
}

/// Runs a direct pass on the kernel of `mr` channel rows (directConvRowsFor).
template <class Pass, class... A>
void directPassDispatch(int mr, A... args) {
#if KINEGRAD_NN_GEMM_DISPATCH
  switch (mr) {
    case 32: directPassAvx512<Pass>(args...); return;
    case 16: directPassAvx2<Pass>(args...); return;
    case 8: directPassNarrow<Pass>(args...); return;
    default: break;
  }
#endif
  ((void)args, ...);
  KINEGRAD_CHECK(false, Error, "nn::detail::directPassDispatch: no direct convolution kernel of ", mr,
                 " rows on this CPU or build");
}

/// Runs a pass with no channel tiling (BiasGradPass) at the CPU's vector width (directConvRows()
/// must be non-zero).
template <class Pass, class... A>
void vectorPassDispatch(A... args) {
  directPassDispatch<Pass>(directConvRows(), args...);
}

}  // namespace detail
}  // namespace nn
}  // namespace kinegrad
