#pragma once
// The one matrix product of the nn layers: C += op(A) op(B) on column-major
// buffers with leading dimensions, as Eigen's GEMM.
//
// Every layer goes through this function instead of writing `Y.noalias() = W * X`
// on its own Map, Block and Transpose expressions. Eigen instantiates its whole
// product machinery (the product evaluator, the GEMM driver, the blocking and
// packing, the lazy small-size product) once per distinct pair of operand
// expression types and destination type; the convolution's forward and backward
// passes and the dense layer had nine such pairs per scalar type. A translation
// unit that trained the keypoint detector spent most of its compile time and
// memory in them (docs/benchmarks.md, "compiler memory"). Here there are four
// per scalar type, shared by every layer, with the same kernels and the same
// results: `noalias() = A * B` in Eigen is itself "set C to zero, then C += A B".

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <type_traits>
#include <vector>

#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {

/// Whether an operand of `gemm` is used as stored or transposed.
enum class Op { N, T };

/// Eigen's GEMM: C += op(A) op(B), where op(A) is m x k, op(B) is k x n and C is m x n. All three are
/// column-major with leading dimensions lda, ldb, ldc (the stride between columns as
/// stored: A is m x k stored when op_a == N and k x m stored when op_a == T). C must not
/// overlap A or B.
template <class T>
KINEGRAD_NOINLINE void gemmAccumulateEigen(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k,
                                      const T* A, std::ptrdiff_t lda, const T* B, std::ptrdiff_t ldb, T* C,
                                      std::ptrdiff_t ldc) {
  using Dyn = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using In = Eigen::Map<const Dyn, Eigen::Unaligned, Eigen::OuterStride<>>;
  Eigen::Map<Dyn, Eigen::Unaligned, Eigen::OuterStride<>> Cm(C, m, n, Eigen::OuterStride<>(ldc));
  const In Am = op_a == Op::N ? In(A, m, k, Eigen::OuterStride<>(lda)) : In(A, k, m, Eigen::OuterStride<>(lda));
  const In Bm = op_b == Op::N ? In(B, k, n, Eigen::OuterStride<>(ldb)) : In(B, n, k, Eigen::OuterStride<>(ldb));
  if (op_a == Op::N && op_b == Op::N)
    Cm.noalias() += Am * Bm;
  else if (op_a == Op::N)
    Cm.noalias() += Am * Bm.transpose();
  else if (op_b == Op::N)
    Cm.noalias() += Am.transpose() * Bm;
  else
    Cm.noalias() += Am.transpose() * Bm.transpose();
}


// ---------------------------------------------------------------------------------------------
// Run-time ISA dispatch for float (x86-64, GCC or Clang). The float products here check the CPU
// once and run a packed GEMM of kinegrad's own, compiled for AVX-512 or AVX2 + FMA through a
// function-level target attribute, whatever the flags of the build:
//  - a plain Release build (-O3, SSE2 only) would otherwise get Eigen's 4-float kernel on a core
//    with 16-float AVX-512 or 8-float AVX2 + FMA units; the rest of the program stays SSE2;
//  - on a CPU with AVX-512, the packed kernel beat Eigen's own AVX-512 kernel (48 x 4
//    micro-tiles in 12 accumulators, against 32 x 12 in 24) in a -march=native build: training
//    10 % faster, inference 12 % (docs/benchmarks.md), so it runs in every build there;
//  - a build with AVX2 on a CPU without AVX-512 keeps Eigen's AVX2 kernel, which tied with the
//    packed AVX2 one (inference 5 % faster).
// Double always uses Eigen's (the gradient checks); so does a CPU with neither ISA, and every
// build with KINEGRAD_NN_NO_DISPATCH, and every build with EIGEN_USE_BLAS (the optional backend:
// Eigen's products then call the BLAS's sgemm). nn::gemmKernelName() says which kernel runs.
// ---------------------------------------------------------------------------------------------
#if !defined(KINEGRAD_NN_NO_DISPATCH) && defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define KINEGRAD_NN_GEMM_DISPATCH 1
#else
#define KINEGRAD_NN_GEMM_DISPATCH 0
#endif

namespace detail {

enum class GemmKernel { Eigen, Avx2, Avx512 };

inline GemmKernel detectGemmKernel() {
#if KINEGRAD_NN_GEMM_DISPATCH && defined(EIGEN_USE_BLAS)
  return GemmKernel::Eigen;  // the optional BLAS backend: Eigen's float products call sgemm
#elif KINEGRAD_NN_GEMM_DISPATCH
  static const GemmKernel kernel = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return GemmKernel::Avx512;
#if !defined(__AVX2__)
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return GemmKernel::Avx2;
#endif
    return GemmKernel::Eigen;
  }();
  return kernel;
#else
  return GemmKernel::Eigen;
#endif
}

#if KINEGRAD_NN_GEMM_DISPATCH
/// Packing buffers of the dispatched GEMM, one set per thread (grow-only).
struct GemmPackBuffers {
  std::vector<float> a, b;
};
inline GemmPackBuffers& gemmPackBuffers() {
  static thread_local GemmPackBuffers buffers;
  return buffers;
}

/// op(A)[i0 .. i0 + mc, p0 .. p0 + kc) into MR-row slivers: sliver s holds rows s*MR .. s*MR + MR
/// as kc columns of MR contiguous floats, zero past row mc.
template <int MR>
inline void gemmPackA(Op op_a, const float* A, std::ptrdiff_t lda, std::ptrdiff_t i0, std::ptrdiff_t mc,
                      std::ptrdiff_t p0, std::ptrdiff_t kc, float* out) {
  for (std::ptrdiff_t s = 0; s < mc; s += MR) {
    const std::ptrdiff_t rows = std::min<std::ptrdiff_t>(MR, mc - s);
    for (std::ptrdiff_t p = 0; p < kc; ++p) {
      float* dst = out + s * kc + p * MR;
      if (op_a == Op::N) {
        const float* src = A + (i0 + s) + (p0 + p) * lda;
        for (std::ptrdiff_t r = 0; r < rows; ++r) dst[r] = src[r];
      } else {
        const float* src = A + (p0 + p) + (i0 + s) * lda;
        for (std::ptrdiff_t r = 0; r < rows; ++r) dst[r] = src[r * lda];
      }
      for (std::ptrdiff_t r = rows; r < MR; ++r) dst[r] = 0.0f;
    }
  }
}

/// op(B)[p0 .. p0 + kc, j0 .. j0 + nc) into NR-column slivers: kc rows of NR contiguous floats,
/// zero past column nc.
template <int NR>
inline void gemmPackB(Op op_b, const float* B, std::ptrdiff_t ldb, std::ptrdiff_t p0, std::ptrdiff_t kc,
                      std::ptrdiff_t j0, std::ptrdiff_t nc, float* out) {
  for (std::ptrdiff_t s = 0; s < nc; s += NR) {
    const std::ptrdiff_t cols = std::min<std::ptrdiff_t>(NR, nc - s);
    float* dst = out + s * kc;
    if (op_b == Op::N) {
      for (std::ptrdiff_t c = 0; c < cols; ++c) {
        const float* src = B + p0 + (j0 + s + c) * ldb;
        for (std::ptrdiff_t p = 0; p < kc; ++p) dst[p * NR + c] = src[p];
      }
    } else {
      for (std::ptrdiff_t p = 0; p < kc; ++p) {
        const float* src = B + (j0 + s) + (p0 + p) * ldb;
        for (std::ptrdiff_t c = 0; c < cols; ++c) dst[p * NR + c] = src[c];
      }
    }
    for (std::ptrdiff_t p = 0; p < kc; ++p)
      for (std::ptrdiff_t c = cols; c < NR; ++c) dst[p * NR + c] = 0.0f;
  }
}

/// acc0/acc1[c] = sum_p a(p) b(p, c) over one micro-tile: a from the packed MR-row sliver `ap`
/// (kc columns of MR floats), b from a packed NR-column sliver (kc rows of NR floats) or, Direct,
/// straight from NR columns of a column-major B (element (p, c) at b[p + c ldb]). The direct read
/// addresses the columns as three per base pointer (b + 3 q ldb, plus 0, 1 or 2 ldb), so that the
/// compiler needs NR / 3 + 1 registers for them, not NR.
template <class V, int W, int NR, bool Direct>
KINEGRAD_ALWAYS_INLINE void gemmMicroTile(const float* ap, const float* b, std::ptrdiff_t ldb, std::ptrdiff_t kc,
                                          V* acc0, V* acc1) {
  constexpr int MR = 2 * W;
  static_assert(NR % 3 == 0, "gemmMicroTile: NR must be a multiple of 3");
#pragma GCC unroll 16
  for (int c = 0; c < NR; ++c) acc0[c] = acc1[c] = V{};
  const float* g[NR / 3] = {};
  if constexpr (Direct)  // (only then are the columns there: a packed sliver is NR floats wide)
    for (int q = 0; q < NR / 3; ++q) g[q] = b + 3 * q * ldb;
  for (std::ptrdiff_t p = 0; p < kc; ++p) {
    V a0, a1;
    std::memcpy(&a0, ap + p * MR, sizeof(V));
    std::memcpy(&a1, ap + p * MR + W, sizeof(V));
#pragma GCC unroll 16
    for (int c = 0; c < NR; ++c) {
      const float bv = Direct ? g[c / 3][p + (c % 3) * ldb] : b[p * NR + c];
      acc0[c] += a0 * bv;
      acc1[c] += a1 * bv;
    }
  }
}

/// The packed GEMM over vectors V of W floats: MR = 2W rows by NR columns per micro-tile, kept in
/// 2·NR vector accumulators. Always inlined into the ISA-specific functions below, which compile
/// it for their vector width. Summation order: over k in blocks of kKc, in order, per C element.
/// B stored as k x n (op_b == N: the Winograd and im2col forward products) is read in place,
/// except for a last partial sliver of columns: packing it was 16 % of the GEMM's time in a
/// training step (a scalar transpose into slivers). `overwrite`: C = op(A) op(B) (the first
/// k block stores instead of adding, so C is neither zeroed first nor read), else C += op(A) op(B).
template <class V, int W, int NR>
KINEGRAD_ALWAYS_INLINE void gemmPacked(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k,
                                       const float* A, std::ptrdiff_t lda, const float* B, std::ptrdiff_t ldb,
                                       float* C, std::ptrdiff_t ldc, bool overwrite) {
  constexpr int MR = 2 * W;
  constexpr std::ptrdiff_t kKc = 256, kMc = 8 * MR, kNc = 96 * NR;
  GemmPackBuffers& buf = gemmPackBuffers();
  const bool direct_b = op_b == Op::N;
  const std::ptrdiff_t mc_max = std::min<std::ptrdiff_t>(kMc, (m + MR - 1) / MR * MR);
  const std::ptrdiff_t nc_max = direct_b ? NR : std::min<std::ptrdiff_t>(kNc, (n + NR - 1) / NR * NR);
  const std::ptrdiff_t kc_max = std::min<std::ptrdiff_t>(kKc, k);
  if (buf.a.size() < std::size_t(mc_max * kc_max)) buf.a.resize(std::size_t(mc_max * kc_max));
  if (buf.b.size() < std::size_t(nc_max * kc_max)) buf.b.resize(std::size_t(nc_max * kc_max));
  float* Ap = buf.a.data();
  float* Bp = buf.b.data();
  for (std::ptrdiff_t j0 = 0; j0 < n; j0 += kNc) {
    const std::ptrdiff_t nc = std::min(kNc, n - j0);
    for (std::ptrdiff_t p0 = 0; p0 < k; p0 += kKc) {
      const std::ptrdiff_t kc = std::min(kKc, k - p0);
      const bool store = overwrite && p0 == 0;
      const std::ptrdiff_t full_nc = nc / NR * NR;
      if (!direct_b)
        gemmPackB<NR>(op_b, B, ldb, p0, kc, j0, nc, Bp);
      else if (full_nc < nc)  // the last, partial sliver: packed with zero columns
        gemmPackB<NR>(op_b, B, ldb, p0, kc, j0 + full_nc, nc - full_nc, Bp);
      for (std::ptrdiff_t i0 = 0; i0 < m; i0 += kMc) {
        const std::ptrdiff_t mc = std::min(kMc, m - i0);
        gemmPackA<MR>(op_a, A, lda, i0, mc, p0, kc, Ap);
        for (std::ptrdiff_t js = 0; js < nc; js += NR) {
          const std::ptrdiff_t cols = std::min<std::ptrdiff_t>(NR, nc - js);
          const bool direct = direct_b && cols == NR;
          const float* bp = direct ? B + p0 + (j0 + js) * ldb : (direct_b ? Bp : Bp + js * kc);
          for (std::ptrdiff_t is = 0; is < mc; is += MR) {
            const float* ap = Ap + is * kc;
            V acc0[NR], acc1[NR];
            if (direct)
              gemmMicroTile<V, W, NR, true>(ap, bp, ldb, kc, acc0, acc1);
            else
              gemmMicroTile<V, W, NR, false>(ap, bp, ldb, kc, acc0, acc1);
            float* Ct = C + (i0 + is) + (j0 + js) * ldc;
            const std::ptrdiff_t rows = std::min<std::ptrdiff_t>(MR, mc - is);
            if (rows == MR && cols == NR) {
#pragma GCC unroll 16
              for (int c = 0; c < NR; ++c) {
                V c0 = acc0[c], c1 = acc1[c];
                if (!store) {
                  V o0, o1;
                  std::memcpy(&o0, Ct + c * ldc, sizeof(V));
                  std::memcpy(&o1, Ct + c * ldc + W, sizeof(V));
                  c0 += o0;
                  c1 += o1;
                }
                std::memcpy(Ct + c * ldc, &c0, sizeof(V));
                std::memcpy(Ct + c * ldc + W, &c1, sizeof(V));
              }
            } else {
              float tile[MR * NR];
              for (int c = 0; c < NR; ++c) {
                std::memcpy(tile + c * MR, &acc0[c], sizeof(V));
                std::memcpy(tile + c * MR + W, &acc1[c], sizeof(V));
              }
              for (std::ptrdiff_t c = 0; c < cols; ++c)
                for (std::ptrdiff_t r = 0; r < rows; ++r)
                  Ct[r + c * ldc] = store ? tile[r + c * MR] : Ct[r + c * ldc] + tile[r + c * MR];
            }
          }
        }
      }
    }
  }
}

typedef float GemmV16 __attribute__((vector_size(64), aligned(4)));
typedef float GemmV8 __attribute__((vector_size(32), aligned(4)));

__attribute__((target("avx512f,fma"), noinline)) inline void gemmAvx512(Op op_a, Op op_b, std::ptrdiff_t m,
                                                                      std::ptrdiff_t n, std::ptrdiff_t k,
                                                                      const float* A, std::ptrdiff_t lda,
                                                                      const float* B, std::ptrdiff_t ldb, float* C,
                                                                      std::ptrdiff_t ldc, bool overwrite = false) {
  gemmPacked<GemmV16, 16, 12>(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, overwrite);
}

__attribute__((target("avx2,fma"), noinline)) inline void gemmAvx2(Op op_a, Op op_b, std::ptrdiff_t m,
                                                                 std::ptrdiff_t n, std::ptrdiff_t k, const float* A,
                                                                 std::ptrdiff_t lda, const float* B,
                                                                 std::ptrdiff_t ldb, float* C, std::ptrdiff_t ldc,
                                                                 bool overwrite = false) {
  gemmPacked<GemmV8, 8, 6>(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, overwrite);
}
#endif  // KINEGRAD_NN_GEMM_DISPATCH

}  // namespace detail

/// The kernel the float products run on this machine and build: "eigen", "eigen (BLAS sgemm)", "avx2"
/// or "avx512" (see the dispatch rules above).
inline const char* gemmKernelName() {
  switch (detail::detectGemmKernel()) {
    case detail::GemmKernel::Avx512: return "avx512";
    case detail::GemmKernel::Avx2: return "avx2";
#if defined(EIGEN_USE_BLAS)
    default: return "eigen (BLAS sgemm)";
#else
    default: return "eigen";
#endif
  }
}

namespace detail {
/// The dispatched float kernel, if this build and CPU have one and the product is not empty:
/// C += op(A) op(B), or C = op(A) op(B) with `overwrite`. False: nothing was done.
template <class T>
bool gemmDispatched(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k, const T* A,
                    std::ptrdiff_t lda, const T* B, std::ptrdiff_t ldb, T* C, std::ptrdiff_t ldc, bool overwrite) {
#if KINEGRAD_NN_GEMM_DISPATCH
  if constexpr (std::is_same<T, float>::value) {
    if (m > 0 && n > 0 && k > 0) {
      switch (detectGemmKernel()) {
        case GemmKernel::Avx512: gemmAvx512(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, overwrite); return true;
        case GemmKernel::Avx2: gemmAvx2(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, overwrite); return true;
        default: break;
      }
    }
  }
#endif
  (void)op_a, (void)op_b, (void)m, (void)n, (void)k, (void)A, (void)lda, (void)B, (void)ldb, (void)C, (void)ldc,
      (void)overwrite;
  return false;
}
}  // namespace detail

/// C += op(A) op(B), where op(A) is m x k, op(B) is k x n and C is m x n. All three are
/// column-major with leading dimensions lda, ldb, ldc (the stride between columns as
/// stored: A is m x k stored when op_a == N and k x m stored when op_a == T). C must not
/// overlap A or B. Float products use the dispatched kernel when there is one.
template <class T>
void gemmAccumulate(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k, const T* A,
                    std::ptrdiff_t lda, const T* B, std::ptrdiff_t ldb, T* C, std::ptrdiff_t ldc) {
  if (detail::gemmDispatched(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, false)) return;
  gemmAccumulateEigen(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc);
}

/// C = op(A) op(B). The dispatched kernel writes C without reading it first; otherwise C is set
/// to zero, then `gemmAccumulate`.
template <class T>
void gemm(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k, const T* A, std::ptrdiff_t lda,
          const T* B, std::ptrdiff_t ldb, T* C, std::ptrdiff_t ldc) {
  if (detail::gemmDispatched(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc, true)) return;
  if (ldc == m) {
    std::fill(C, C + m * n, T(0));  // one pass (column by column, m = 32 was a memset call per 128 bytes)
  } else {
    for (std::ptrdiff_t j = 0; j < n; ++j) std::fill(C + j * ldc, C + j * ldc + m, T(0));
  }
  gemmAccumulate(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc);
}

}  // namespace nn
}  // namespace kinegrad
