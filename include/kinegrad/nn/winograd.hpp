#pragma once
// Winograd F(m x m, 3 x 3), m = 2 or 4, for the stride-1 3x3 convolutions with
// 'same' padding (Lavin & Gray 2016): an m x m output tile from an a x a input
// tile (a = m + 2) with a^2 multiplies per (input, output) channel pair instead
// of 9 m^2: 16 instead of 36 for m = 2, 36 instead of 144 for m = 4.
//
//   Y = A^T [ (G g G^T) ⊙ (B^T d B) ] A,   summed over input channels,
//
// with the matrices of WinogradMatrices<m> below. The sum over input channels is
// a^2 matrix products, one per tile element ξ: M_ξ (cout x tiles) = U_ξ (cout x
// cin) V_ξ (cin x tiles), where U_ξ holds the transformed kernels and V_ξ the
// transformed input tiles. Tile (ty, tx) reads the input rows m ty - 1 .. m ty + m
// and the same columns (zeros outside the image: TensorFlow's 'same' padding
// for k = 3, stride 1 is one pixel on each side), and writes the outputs
// m ty .. m ty + m - 1 (x the columns) that lie inside the image.
//
// Backward: the input gradient is the same convolution of dL/dz with the
// kernels rotated by 180 degrees and the channel roles swapped (winogradKernels'
// `transposed`); the weight gradient is dU_ξ = dM_ξ V_ξ^T with dM = A dz A^T (the
// adjoint of the output transform), then dW = G^T dU G.
//
// Every transform applies a small constant matrix to one 64-byte chunk of channels
// at a time (NHWC keeps a pixel's channels together): winogradApply unrolls it at
// compile time, drops the zero coefficients and turns ±1 into additions, so the
// compiler keeps the chunk in vector registers.

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "kinegrad/nn/gemm.hpp"
#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {
namespace detail {

template <int m>
struct WinogradMatrices;

/// F(2x2, 3x3).
template <>
struct WinogradMatrices<2> {
  static constexpr int a = 4;
  static constexpr double BT[4][4] = {{1, 0, -1, 0}, {0, 1, 1, 0}, {0, -1, 1, 0}, {0, 1, 0, -1}};
  static constexpr double G[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
  static constexpr double AT[2][4] = {{1, 1, 1, 0}, {0, 1, -1, -1}};
};

/// F(4x4, 3x3), with the points 0, ±1, ±2 and infinity.
template <>
struct WinogradMatrices<4> {
  static constexpr int a = 6;
  static constexpr double BT[6][6] = {{4, 0, -5, 0, 1, 0},  {0, -4, -4, 1, 1, 0}, {0, 4, -4, -1, 1, 0},
                                      {0, -2, -1, 2, 1, 0}, {0, 2, -1, -2, 1, 0}, {0, 4, 0, -5, 0, 1}};
  static constexpr double G[6][3] = {{1.0 / 4, 0, 0},
                                     {-1.0 / 6, -1.0 / 6, -1.0 / 6},
                                     {-1.0 / 6, 1.0 / 6, -1.0 / 6},
                                     {1.0 / 24, 1.0 / 12, 1.0 / 6},
                                     {1.0 / 24, -1.0 / 12, 1.0 / 6},
                                     {0, 0, 1}};
  static constexpr double AT[4][6] = {
      {1, 1, 1, 1, 1, 0}, {0, 1, -1, 2, -2, 0}, {0, 1, 1, 4, 4, 0}, {0, 1, -1, 8, -8, 1}};
};

// Compile-time access to the matrices: Which 0 = B^T, 1 = A^T, 2 = G.
template <int m, int Which>
struct WinogradMatrix;
template <int m>
struct WinogradMatrix<m, 0> {
  static constexpr double at(int r, int c) { return WinogradMatrices<m>::BT[r][c]; }
};
template <int m>
struct WinogradMatrix<m, 1> {
  static constexpr double at(int r, int c) { return WinogradMatrices<m>::AT[r][c]; }
};
template <int m>
struct WinogradMatrix<m, 2> {
  static constexpr double at(int r, int c) { return WinogradMatrices<m>::G[r][c]; }
};

// sum_{j' >= j} M(r, j') x[j' * xs + k] (Tr: M(j', r)) with the coefficients known at compile time:
// zero terms vanish, ±1 terms are additions.
template <class T, class M, bool Tr, int r, int j, int J, bool started>
struct WinogradSum {
  static KINEGRAD_ALWAYS_INLINE T run(const T* x, int xs, int k, T acc) {
    if constexpr (j == J) {
      if constexpr (started)
        return acc;
      else
        return T(0);
    } else {
      constexpr double c = Tr ? M::at(j, r) : M::at(r, j);
      if constexpr (c == 0) {
        return WinogradSum<T, M, Tr, r, j + 1, J, started>::run(x, xs, k, acc);
      } else {
        const T v = x[j * xs + k];
        if constexpr (!started) {
          const T term = c == 1 ? v : (c == -1 ? -v : T(c) * v);
          return WinogradSum<T, M, Tr, r, j + 1, J, true>::run(x, xs, k, term);
        } else if constexpr (c == 1) {
          return WinogradSum<T, M, Tr, r, j + 1, J, true>::run(x, xs, k, acc + v);
        } else if constexpr (c == -1) {
          return WinogradSum<T, M, Tr, r, j + 1, J, true>::run(x, xs, k, acc - v);
        } else {
          return WinogradSum<T, M, Tr, r, j + 1, J, true>::run(x, xs, k, acc + T(c) * v);
        }
      }
    }
  }
};

// o[r * os + k] = sum_j M(r, j) x[j * xs + k] for r < R, k < CH (Tr: M(j, r)): one small matrix
// applied to CH lanes at once, on local arrays the compiler keeps in vector registers.
template <class T, class M, bool Tr, int J, int CH, std::size_t... R>
KINEGRAD_ALWAYS_INLINE void winogradApply(const T* x, int xs, T* o, int os, std::index_sequence<R...>) {
  for (int k = 0; k < CH; ++k) ((o[int(R) * os + k] = WinogradSum<T, M, Tr, int(R), 0, J, false>::run(x, xs, k, T(0))), ...);
}

// Lanes of one transform pass: a 64-byte vector of T.
template <class T>
constexpr int kWinogradLanes = int(64 / sizeof(T));

// ISA dispatch of the transform passes, as nn/gemm.hpp's for the products: in a float build
// without the CPU's widest vectors (a plain Release build: SSE2), the 16-float chunks of the
// transforms would run as four SSE2 vectors on a core with AVX-512 or AVX2. Each pass is a struct
// whose static `run` is always inlined into its caller; winogradDispatch calls it from a function
// compiled for the kernel the GEMM dispatches to, so the same code is vectorised for that width (a
// lambda would not inherit the target, which is why the passes below spell their channel loops
// out). A build that already has that ISA runs the pass as compiled (measured the same).
#if KINEGRAD_NN_GEMM_DISPATCH
template <class Pass, class... A>
__attribute__((target("avx512f,fma"), noinline)) void winogradPassAvx512(A... args) {
  Pass::run(args...);
}
template <class Pass, class... A>
__attribute__((target("avx2,fma"), noinline)) void winogradPassAvx2(A... args) {
  Pass::run(args...);
}
#endif

template <class Pass, class T, class... A>
void winogradDispatch(A... args) {
#if KINEGRAD_NN_GEMM_DISPATCH
  if constexpr (std::is_same<T, float>::value) {
    switch (detectGemmKernel()) {
#if !defined(__AVX512F__)
      case GemmKernel::Avx512: winogradPassAvx512<Pass>(args...); return;
#endif
#if !defined(__AVX2__)
      case GemmKernel::Avx2: winogradPassAvx2<Pass>(args...); return;
#endif
      default: break;
    }
  }
#endif
  Pass::run(args...);
}

// U_ξ(o, i) = (G g G^T)_ξ for output channels [o0, o0 + CH) of input channel i.
template <int m, int CH, class T>
KINEGRAD_ALWAYS_INLINE void winogradKernelChunk(const T* W, int cout, int cin, int i, int o0, T* U,
                                                std::ptrdiff_t mat) {
  using G = WinogradMatrix<m, 2>;
  constexpr int a = WinogradMatrices<m>::a;
  T g[9 * CH], gg[a * 3 * CH], u[a * a * CH];
  for (int tap = 0; tap < 9; ++tap)
    for (int k = 0; k < CH; ++k) g[tap * CH + k] = W[(std::ptrdiff_t(tap) * cin + i) * cout + o0 + k];
  for (int c = 0; c < 3; ++c)  // gg(r, c) = sum_j G(r, j) g(j, c)
    winogradApply<T, G, false, 3, CH>(g + c * CH, 3 * CH, gg + c * CH, 3 * CH, std::make_index_sequence<a>());
  for (int r = 0; r < a; ++r)  // u(r, s) = sum_j G(s, j) gg(r, j)
    winogradApply<T, G, false, 3, CH>(gg + r * 3 * CH, CH, u + r * a * CH, CH, std::make_index_sequence<a>());
  for (int e = 0; e < a * a; ++e)
    for (int k = 0; k < CH; ++k) U[e * mat + std::ptrdiff_t(i) * cout + o0 + k] = u[e * CH + k];
}

// dW(o, tap, i) += (G^T dU G)(tap) for output channels [o0, o0 + CH) of input channel i.
template <int m, int CH, class T>
KINEGRAD_ALWAYS_INLINE void winogradKernelGradientChunk(const T* dU, int cout, int cin, int i, int o0, T* dW,
                                                        std::ptrdiff_t mat) {
  using G = WinogradMatrix<m, 2>;
  constexpr int a = WinogradMatrices<m>::a;
  T du[a * a * CH], t[a * 3 * CH], dg[9 * CH];
  for (int e = 0; e < a * a; ++e)
    for (int k = 0; k < CH; ++k) du[e * CH + k] = dU[e * mat + std::ptrdiff_t(i) * cout + o0 + k];
  for (int r = 0; r < a; ++r)  // t(r, c) = sum_s dU(r, s) G(s, c)
    winogradApply<T, G, true, a, CH>(du + r * a * CH, CH, t + r * 3 * CH, CH, std::make_index_sequence<3>());
  for (int c = 0; c < 3; ++c)  // dg(k, c) = sum_r G(r, k) t(r, c)
    winogradApply<T, G, true, a, CH>(t + c * CH, 3 * CH, dg + c * CH, 3 * CH, std::make_index_sequence<3>());
  for (int tap = 0; tap < 9; ++tap)
    for (int k = 0; k < CH; ++k) dW[(std::ptrdiff_t(tap) * cin + i) * cout + o0 + k] += dg[tap * CH + k];
}

// The kernel transform of winogradKernels (not transposed, Gradient = false) or its adjoint
// (winogradKernelGradient, accumulated), all input channels, for winogradDispatch below.
template <int m, bool Gradient>
struct WinogradKernelPass {
  template <class T>
  static KINEGRAD_ALWAYS_INLINE void run(const T* in, int cout, int cin, T* out) {
    constexpr int L = kWinogradLanes<T>;
    const std::ptrdiff_t mat = std::ptrdiff_t(cout) * cin;
    for (int i = 0; i < cin; ++i) {
      int o0 = 0;
      for (; o0 + L <= cout; o0 += L) chunk<L>(in, cout, cin, i, o0, out, mat);
      for (; o0 < cout; ++o0) chunk<1>(in, cout, cin, i, o0, out, mat);
    }
  }
  template <int CH, class T>
  static KINEGRAD_ALWAYS_INLINE void chunk(const T* in, int cout, int cin, int i, int o0, T* out, std::ptrdiff_t mat) {
    if constexpr (Gradient)
      winogradKernelGradientChunk<m, CH>(in, cout, cin, i, o0, out, mat);
    else
      winogradKernelChunk<m, CH>(in, cout, cin, i, o0, out, mat);
  }
};

/// Scalars of the scratch winogradKernels needs (the rotated kernels of the input gradient).
inline std::ptrdiff_t winogradKernelScratch(int cout, int cin) { return 9 * std::ptrdiff_t(cout) * cin; }

/// U_ξ = G g G^T for every kernel of W (cout x 9 cin, column (ky 3 + kx) cin + ci, as im2col's
/// patches). U holds a^2 column-major matrices: cout x cin, or, `transposed`, the input gradient's
/// cin x cout with g(ky, kx) = W(o, 2 - ky, 2 - kx, i). `scratch` holds winogradKernelScratch.
/// Every pass runs over one column of output channels, contiguous in W and in U.
template <int m, class T>
void winogradKernels(const T* W, int cout, int cin, bool transposed, T* U, T* scratch) {
  if (transposed) {
    // The rotated, channel-swapped kernels as a W of cin x 9 cout, then the same transform.
    T* Wt = scratch;
    using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
    for (int tap = 0; tap < 9; ++tap)
      Eigen::Map<Mat>(Wt + std::ptrdiff_t(8 - tap) * cin * cout, cin, cout) =
          Eigen::Map<const Mat>(W + std::ptrdiff_t(tap) * cin * cout, cout, cin).transpose();
    winogradKernels<m>(static_cast<const T*>(Wt), cin, cout, false, U, static_cast<T*>(nullptr));
    return;
  }
  winogradDispatch<WinogradKernelPass<m, false>, T>(W, cout, cin, U);
}

/// Scalars of the per-thread scratch the tile functions need for `tiles` tiles.
template <int m>
std::ptrdiff_t winogradScratch(int cin, int cout, std::ptrdiff_t tiles) {
  constexpr int a = WinogradMatrices<m>::a;
  return a * a * (std::ptrdiff_t(cin) + cout) * tiles + 2 * a * a * std::ptrdiff_t(std::max(cin, cout));
}

// V_ξ[ch0 .. ch0 + CH) of one tile: pixel (r, c) of the tile at tile + r row_stride + c cin.
template <int m, int CH, class T>
KINEGRAD_ALWAYS_INLINE void winogradInputChunk(const T* tile, std::ptrdiff_t row_stride, int cin, int ch0, T* v,
                                               std::ptrdiff_t vs) {
  using BT = WinogradMatrix<m, 0>;
  constexpr int a = WinogradMatrices<m>::a;
  T d[a * a * CH], b[a * a * CH], out[a * a * CH];
  for (int r = 0; r < a; ++r)
    for (int c = 0; c < a; ++c)
      for (int k = 0; k < CH; ++k) d[(r * a + c) * CH + k] = tile[r * row_stride + c * cin + ch0 + k];
  for (int c = 0; c < a; ++c)  // b(r, c) = sum_j BT(r, j) d(j, c)
    winogradApply<T, BT, false, a, CH>(d + c * CH, a * CH, b + c * CH, a * CH, std::make_index_sequence<a>());
  for (int r = 0; r < a; ++r)  // out(r, s) = sum_j BT(s, j) b(r, j)
    winogradApply<T, BT, false, a, CH>(b + r * a * CH, CH, out + r * a * CH, CH, std::make_index_sequence<a>());
  for (int e = 0; e < a * a; ++e)
    for (int k = 0; k < CH; ++k) v[e * vs + ch0 + k] = out[e * CH + k];
}

// The m x m outputs [co0, co0 + CH) of one tile: A^T M A from the products (element ξ at mt + ξ ms).
template <int m, int CH, class T>
KINEGRAD_ALWAYS_INLINE void winogradOutputChunk(const T* mt, std::ptrdiff_t ms, int co0, T* const* out) {
  using AT = WinogradMatrix<m, 1>;
  constexpr int a = WinogradMatrices<m>::a;
  T x[a * a * CH], sr[m * a * CH], y[m * m * CH];
  for (int e = 0; e < a * a; ++e)
    for (int k = 0; k < CH; ++k) x[e * CH + k] = mt[e * ms + co0 + k];
  for (int c = 0; c < a; ++c)  // sr(r, c) = sum_j AT(r, j) x(j, c)
    winogradApply<T, AT, false, a, CH>(x + c * CH, a * CH, sr + c * CH, a * CH, std::make_index_sequence<m>());
  for (int r = 0; r < m; ++r)  // y(r, s) = sum_j AT(s, j) sr(r, j)
    winogradApply<T, AT, false, a, CH>(sr + r * a * CH, CH, y + r * m * CH, CH, std::make_index_sequence<m>());
  for (int e = 0; e < m * m; ++e)
    for (int k = 0; k < CH; ++k) out[e][co0 + k] = y[e * CH + k];
}

// dM = A g A^T of one m x m tile of dL/dz, channels [co0, co0 + CH); pixel e of the tile at g[e].
template <int m, int CH, class T>
KINEGRAD_ALWAYS_INLINE void winogradGradChunk(const T* const* g, int co0, T* dm, std::ptrdiff_t ms) {
  using AT = WinogradMatrix<m, 1>;
  constexpr int a = WinogradMatrices<m>::a;
  T x[m * m * CH], r[a * m * CH], out[a * a * CH];
  for (int e = 0; e < m * m; ++e)
    for (int k = 0; k < CH; ++k) x[e * CH + k] = g[e][co0 + k];
  for (int c = 0; c < m; ++c)  // r(row, c) = sum_j AT(j, row) x(j, c)
    winogradApply<T, AT, true, m, CH>(x + c * CH, m * CH, r + c * CH, m * CH, std::make_index_sequence<a>());
  for (int row = 0; row < a; ++row)  // out(row, col) = sum_j AT(j, col) r(row, j)
    winogradApply<T, AT, true, m, CH>(r + row * m * CH, CH, out + row * a * CH, CH, std::make_index_sequence<a>());
  for (int e = 0; e < a * a; ++e)
    for (int k = 0; k < CH; ++k) dm[e * ms + co0 + k] = out[e * CH + k];
}

// The tiles of tile rows [tr0, tr1) of `images` consecutive images, numbered t = 0 .. count - 1,
// image by image, row by row: tile t covers the outputs from (oy, ox) = (m ty, m tx) of image img.
template <int m>
struct WinogradTileGrid {
  int tw, rows, tr0;
  std::ptrdiff_t count;
  WinogradTileGrid(int W, int tr0_, int tr1, int images)
      : tw((W + m - 1) / m), rows(tr1 - tr0_), tr0(tr0_), count(std::ptrdiff_t(images) * rows * tw) {}
  struct Tile {
    int img, ty, tx;
  };
  KINEGRAD_ALWAYS_INLINE Tile at(std::ptrdiff_t t) const {
    const std::ptrdiff_t row = t / tw;
    return {int(row / rows), tr0 + int(row % rows), int(t % tw)};
  }
};

// The passes of the tile functions below, one struct each for winogradDispatch.
template <int m>
struct WinogradInputPass {
  template <class T>
  static KINEGRAD_ALWAYS_INLINE void run(const T* x0_image, int H, int W, int cin, int tr0, int tr1, int images, T* V,
                                         T* tile) {
    constexpr int a = WinogradMatrices<m>::a, L = kWinogradLanes<T>;
    const WinogradTileGrid<m> grid(W, tr0, tr1, images);
    const std::ptrdiff_t vs = std::ptrdiff_t(cin) * grid.count;
    for (std::ptrdiff_t t = 0; t < grid.count; ++t) {
      const auto [img, ty, tx] = grid.at(t);
      const T* x = x0_image + std::ptrdiff_t(img) * H * W * cin;
      const int y0 = m * ty - 1, x0 = m * tx - 1;
      const bool inside = y0 >= 0 && x0 >= 0 && y0 + a <= H && x0 + a <= W;
      // A tile inside the image is read where it is; one on the border is gathered (zeros outside).
      const T* src = inside ? x + (std::ptrdiff_t(y0) * W + x0) * cin : tile;
      const std::ptrdiff_t row_stride = inside ? std::ptrdiff_t(W) * cin : std::ptrdiff_t(a) * cin;
      if (!inside)
        for (int r = 0; r < a; ++r) {
          const int iy = y0 + r;
          T* dst = tile + r * a * cin;
          for (int c = 0; c < a; ++c) {
            const int ix = x0 + c;
            if (iy < 0 || iy >= H || ix < 0 || ix >= W)
              std::fill(dst + c * cin, dst + (c + 1) * cin, T(0));
            else
              std::memcpy(dst + c * cin, x + (std::ptrdiff_t(iy) * W + ix) * cin, sizeof(T) * std::size_t(cin));
          }
        }
      // B^T d over the rows, then (B^T d) B over the columns, L channels at a time.
      T* v = V + t * cin;
      int ch0 = 0;
      for (; ch0 + L <= cin; ch0 += L) winogradInputChunk<m, L>(src, row_stride, cin, ch0, v, vs);
      for (; ch0 < cin; ++ch0) winogradInputChunk<m, 1>(src, row_stride, cin, ch0, v, vs);
    }
  }
};

// The output transform A^T M A of every tile, L channels at a time, into the output pixels
// (through `tile` for a partial tile).
template <int m>
struct WinogradOutputPass {
  template <class T>
  static KINEGRAD_ALWAYS_INLINE void run(const T* M, int H, int W, int cout, int tr0, int tr1, int images, T* tile,
                                         T* y0_image) {
    constexpr int L = kWinogradLanes<T>;
    const WinogradTileGrid<m> grid(W, tr0, tr1, images);
    const std::ptrdiff_t ms = std::ptrdiff_t(cout) * grid.count;
    for (std::ptrdiff_t t = 0; t < grid.count; ++t) {
      const auto [img, ty, tx] = grid.at(t);
      T* y = y0_image + std::ptrdiff_t(img) * H * W * cout;
      const T* mt = M + t * cout;
      const int oy = m * ty, ox = m * tx;
      const bool full = oy + m <= H && ox + m <= W;
      T* out[m * m];
      for (int r = 0; r < m; ++r)
        for (int s = 0; s < m; ++s)
          out[r * m + s] = full ? y + (std::ptrdiff_t(oy + r) * W + ox + s) * cout : tile + (r * m + s) * cout;
      int co0 = 0;
      for (; co0 + L <= cout; co0 += L) winogradOutputChunk<m, L>(mt, ms, co0, out);
      for (; co0 < cout; ++co0) winogradOutputChunk<m, 1>(mt, ms, co0, out);
      if (!full)
        for (int r = 0; r < m; ++r)
          for (int s = 0; s < m; ++s)
            if (oy + r < H && ox + s < W)
              std::memcpy(y + (std::ptrdiff_t(oy + r) * W + ox + s) * cout, tile + (r * m + s) * cout,
                          sizeof(T) * std::size_t(cout));
    }
  }
};

// dM = A dz A^T of every m x m tile of dz (pixels outside the image read `zero`, cout zeros).
template <int m>
struct WinogradGradPass {
  template <class T>
  static KINEGRAD_ALWAYS_INLINE void run(const T* dz0_image, int H, int W, int cout, int tr0, int tr1, int images,
                                         const T* zero, T* dM) {
    constexpr int L = kWinogradLanes<T>;
    const WinogradTileGrid<m> grid(W, tr0, tr1, images);
    const std::ptrdiff_t ms = std::ptrdiff_t(cout) * grid.count;
    for (std::ptrdiff_t t = 0; t < grid.count; ++t) {
      const auto [img, ty, tx] = grid.at(t);
      const T* dz = dz0_image + std::ptrdiff_t(img) * H * W * cout;
      const int oy = m * ty, ox = m * tx;
      const T* g[m * m];
      for (int r = 0; r < m; ++r)
        for (int c = 0; c < m; ++c)
          g[r * m + c] = (oy + r < H && ox + c < W) ? dz + (std::ptrdiff_t(oy + r) * W + ox + c) * cout : zero;
      T* mt = dM + t * cout;
      int co0 = 0;
      for (; co0 + L <= cout; co0 += L) winogradGradChunk<m, L>(g, co0, mt, ms);
      for (; co0 < cout; ++co0) winogradGradChunk<m, 1>(g, co0, mt, ms);
    }
  }
};

/// V_ξ (cin x tiles, a^2 matrices one after the other) = B^T d B of the input tiles of tile rows
/// [tr0, tr1) of `images` consecutive images from x0_image (each H x W x cin, NHWC); `tile` holds
/// 2 a^2 cin scalars.
template <int m, class T>
void winogradInputTiles(const T* x0_image, int H, int W, int cin, int tr0, int tr1, int images, T* V, T* tile) {
  winogradDispatch<WinogradInputPass<m>, T>(x0_image, H, W, cin, tr0, tr1, images, V, tile);
}

/// Output rows m tr0 .. m tr1 - 1 (those inside the image) of the 3x3 'same' convolution of
/// `images` consecutive images from x (each H x W x cin, NHWC) with the transformed kernels U
/// (cout x cin per ξ): written to the images from y0_image (each H x W x cout), without bias or
/// activation. `scratch` holds winogradScratch(cin, cout, tiles).
template <int m, class T>
void winogradTiles(const T* x, int H, int W, int cin, int cout, const T* U, int tr0, int tr1, T* scratch, T* y0_image,
                   int images = 1) {
  constexpr int a = WinogradMatrices<m>::a;
  const int tw = (W + m - 1) / m;
  const std::ptrdiff_t nt = std::ptrdiff_t(images) * (tr1 - tr0) * tw;
  T* V = scratch;                   // a^2 x (cin x nt)
  T* M = V + a * a * cin * nt;      // a^2 x (cout x nt)
  T* tile = M + a * a * cout * nt;  // 2 a^2 x max(cin, cout)
  const std::ptrdiff_t vs = std::ptrdiff_t(cin) * nt, ms = std::ptrdiff_t(cout) * nt;
  winogradInputTiles<m>(x, H, W, cin, tr0, tr1, images, V, tile);
  for (int xi = 0; xi < a * a; ++xi)
    gemm(Op::N, Op::N, cout, nt, cin, U + std::ptrdiff_t(xi) * cout * cin, cout, V + xi * vs, cin, M + xi * ms, cout);
  winogradDispatch<WinogradOutputPass<m>, T>(static_cast<const T*>(M), H, W, cout, tr0, tr1, images, tile, y0_image);
}

/// The weight gradient over tile rows [tr0, tr1) of `images` consecutive images: dU_ξ += dM_ξ V_ξ^T,
/// where V are the forward's transformed input tiles of x (each H x W x cin) and dM = A dz A^T the
/// transformed m x m tiles of dz = dL/dz (each H x W x cout, from dz0_image). dU: a^2 cout x cin matrices. `scratch` holds
/// winogradScratch(cin, cout, tiles).
template <int m, class T>
void winogradWeightGradientTiles(const T* x, const T* dz0_image, int H, int W, int cin, int cout, int tr0, int tr1,
                                 T* scratch, T* dU, int images = 1) {
  constexpr int a = WinogradMatrices<m>::a;
  const int tw = (W + m - 1) / m;
  const std::ptrdiff_t nt = std::ptrdiff_t(images) * (tr1 - tr0) * tw;
  T* V = scratch;
  T* dM = V + a * a * cin * nt;
  T* tile = dM + a * a * cout * nt;
  const std::ptrdiff_t vs = std::ptrdiff_t(cin) * nt, ms = std::ptrdiff_t(cout) * nt;
  winogradInputTiles<m>(x, H, W, cin, tr0, tr1, images, V, tile);
  T* zero = tile;  // one row of cout zeros, for pixels outside the image
  std::fill(zero, zero + cout, T(0));
  winogradDispatch<WinogradGradPass<m>, T>(dz0_image, H, W, cout, tr0, tr1, images, static_cast<const T*>(zero), dM);
  for (int xi = 0; xi < a * a; ++xi)
    gemmAccumulate(Op::N, Op::T, cout, cin, nt, dM + xi * ms, cout, V + xi * vs, cin,
                   dU + std::ptrdiff_t(xi) * cout * cin, cout);
}

/// dW += G^T dU_ξ G for every kernel (the adjoint of winogradKernels, not transposed): dW is
/// cout x 9 cin as W.
template <int m, class T>
void winogradKernelGradient(const T* dU, int cout, int cin, T* dW) {
  winogradDispatch<WinogradKernelPass<m, true>, T>(dU, cout, cin, dW);
}

}  // namespace detail
}  // namespace nn
}  // namespace kinegrad
