#pragma once
// Winograd F(2x2, 3x3) for the stride-1 3x3 convolutions with 'same' padding
// (Lavin & Gray 2016): a 2x2 output tile from a 4x4 input tile with 16
// multiplies per (input, output) channel pair instead of 36.
//
//   Y = A^T [ (G g G^T) ⊙ (B^T d B) ] A,   summed over input channels,
//
//   B^T = | 1  0 -1  0 |    G = | 1    0    0  |    A^T = | 1  1  1  0 |
//         | 0  1  1  0 |        | 1/2  1/2  1/2|          | 0  1 -1 -1 |
//         | 0 -1  1  0 |        | 1/2 -1/2  1/2|
//         | 0  1  0 -1 |        | 0    0    1  |
//
// The sum over input channels is 16 matrix products, one per tile element ξ:
// M_ξ (cout x tiles) = U_ξ (cout x cin) V_ξ (cin x tiles), where U_ξ holds the
// transformed kernels and V_ξ the transformed input tiles. Tile (ty, tx) reads
// the input rows 2 ty - 1 .. 2 ty + 2 and columns 2 tx - 1 .. 2 tx + 2 (zeros
// outside the image: TensorFlow's 'same' padding for k = 3, stride 1 is one
// pixel on each side), and writes the outputs 2 ty, 2 ty + 1 (x the columns)
// that lie inside the image.
//
// The input gradient of such a convolution is the same convolution of dL/dz
// with the kernels rotated by 180 degrees and the channel roles swapped, so
// Conv2d uses these functions for it too (winogradKernels' `transposed`).

#include <algorithm>
#include <cstddef>
#include <cstring>

#include <Eigen/Core>

#include "kinegrad/nn/gemm.hpp"
#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {
namespace detail {

// o = a + b and o = a - b over n contiguous scalars: the transforms as loops the compiler vectorises.
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradAdd(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                        const T* KINEGRAD_RESTRICT b, int n) {
  for (int i = 0; i < n; ++i) o[i] = a[i] + b[i];
}
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradSub(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                        const T* KINEGRAD_RESTRICT b, int n) {
  for (int i = 0; i < n; ++i) o[i] = a[i] - b[i];
}
// o = a + b + c and o = a - b - c.
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradAdd3(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                         const T* KINEGRAD_RESTRICT b, const T* KINEGRAD_RESTRICT c, int n) {
  for (int i = 0; i < n; ++i) o[i] = a[i] + b[i] + c[i];
}
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradSub3(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                         const T* KINEGRAD_RESTRICT b, const T* KINEGRAD_RESTRICT c, int n) {
  for (int i = 0; i < n; ++i) o[i] = a[i] - b[i] - c[i];
}

// o = (a + b + c) / 2 and o = (a - b + c) / 2: the rows of G.
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradHalfSum(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                            const T* KINEGRAD_RESTRICT b, const T* KINEGRAD_RESTRICT c, int n) {
  for (int i = 0; i < n; ++i) o[i] = T(0.5) * (a[i] + b[i] + c[i]);
}
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradHalfAlt(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a,
                                            const T* KINEGRAD_RESTRICT b, const T* KINEGRAD_RESTRICT c, int n) {
  for (int i = 0; i < n; ++i) o[i] = T(0.5) * (a[i] - b[i] + c[i]);
}
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradNeg(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a, int n) {
  for (int i = 0; i < n; ++i) o[i] = -a[i];
}
template <class T>
KINEGRAD_ALWAYS_INLINE void winogradCopy(T* KINEGRAD_RESTRICT o, const T* KINEGRAD_RESTRICT a, int n) {
  for (int i = 0; i < n; ++i) o[i] = a[i];
}

/// Scalars of the scratch winogradKernels needs.
inline std::ptrdiff_t winogradKernelScratch(int cout, int cin) {
  return 9 * std::ptrdiff_t(cout) * cin + 12 * std::ptrdiff_t(std::max(cout, cin));
}

/// U_ξ = G g G^T for every kernel of W (cout x 9 cin, column (ky 3 + kx) cin + ci, as im2col's
/// patches). U holds 16 column-major matrices: cout x cin, or, `transposed`, the input gradient's
/// cin x cout with g(ky, kx) = W(o, 2 - ky, 2 - kx, i). `scratch` holds winogradKernelScratch.
/// Every pass runs over one column of output channels, contiguous in W and in U.
template <class T>
void winogradKernels(const T* W, int cout, int cin, bool transposed, T* U, T* scratch) {
  if (transposed) {
    // The rotated, channel-swapped kernels as a W of cin x 9 cout, then the same transform.
    T* Wt = scratch + 12 * std::ptrdiff_t(std::max(cout, cin));  // after the G g rows of the pass below
    using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
    for (int tap = 0; tap < 9; ++tap)
      Eigen::Map<Mat>(Wt + std::ptrdiff_t(8 - tap) * cin * cout, cin, cout) =
          Eigen::Map<const Mat>(W + std::ptrdiff_t(tap) * cin * cout, cout, cin).transpose();
    winogradKernels(Wt, cin, cout, false, U, scratch);
    return;
  }
  const std::ptrdiff_t mat = std::ptrdiff_t(cout) * cin;
  T* gg = scratch;  // G g for one input channel: 4 x 3 rows of cout (the first 12 cout of scratch)
  for (int i = 0; i < cin; ++i) {
    const T* g[9];
    for (int tap = 0; tap < 9; ++tap) g[tap] = W + (std::ptrdiff_t(tap) * cin + i) * cout;
    // gg(r, c) = (G g)(r, c): rows of G over the kernel rows, for each kernel column c.
    for (int c = 0; c < 3; ++c) {
      winogradCopy(gg + (0 * 3 + c) * cout, g[c], cout);
      winogradHalfSum(gg + (1 * 3 + c) * cout, g[c], g[3 + c], g[6 + c], cout);
      winogradHalfAlt(gg + (2 * 3 + c) * cout, g[c], g[3 + c], g[6 + c], cout);
      winogradCopy(gg + (3 * 3 + c) * cout, g[6 + c], cout);
    }
    // U(r, c) = (G g G^T)(r, c): rows of G over the kernel columns.
    T* u = U + std::ptrdiff_t(i) * cout;
    for (int r = 0; r < 4; ++r) {
      const T *a = gg + (r * 3) * cout, *b = a + cout, *c = b + cout;
      winogradCopy(u + (r * 4 + 0) * mat, a, cout);
      winogradHalfSum(u + (r * 4 + 1) * mat, a, b, c, cout);
      winogradHalfAlt(u + (r * 4 + 2) * mat, a, b, c, cout);
      winogradCopy(u + (r * 4 + 3) * mat, c, cout);
    }
  }
}

/// Scalars of the per-thread scratch winogradTiles needs for `tiles` tiles.
inline std::ptrdiff_t winogradScratch(int cin, int cout, std::ptrdiff_t tiles) {
  return 16 * (std::ptrdiff_t(cin) + cout) * tiles + 32 * std::ptrdiff_t(std::max(cin, cout));
}

/// V_ξ (cin x tiles, 16 matrices one after the other) = B^T d B of the input tiles of tile rows
/// [tr0, tr1) of one image x (H x W x cin, NHWC); `tile` holds 32 cin scalars.
template <class T>
void winogradInputTiles(const T* x, int H, int W, int cin, int tr0, int tr1, T* V, T* tile) {
  const int tw = (W + 1) / 2;
  const std::ptrdiff_t nt = std::ptrdiff_t(tr1 - tr0) * tw, vs = std::ptrdiff_t(cin) * nt;
  // Input transform, vectorised over the channels (contiguous in NHWC).
  for (int ty = tr0; ty < tr1; ++ty)
    for (int tx = 0; tx < tw; ++tx) {
      const std::ptrdiff_t t = std::ptrdiff_t(ty - tr0) * tw + tx;
      const int y0 = 2 * ty - 1, x0 = 2 * tx - 1;
      const bool inside = y0 >= 0 && x0 >= 0 && y0 + 4 <= H && x0 + 4 <= W;
      // Gather the 4x4 x cin tile (zeros outside the image) into one contiguous buffer.
      for (int r = 0; r < 4; ++r) {
        const int iy = y0 + r;
        T* dst = tile + r * 4 * cin;
        if (inside) {
          std::memcpy(dst, x + (std::ptrdiff_t(iy) * W + x0) * cin, sizeof(T) * 4 * std::size_t(cin));
          continue;
        }
        for (int c = 0; c < 4; ++c) {
          const int ix = x0 + c;
          if (iy < 0 || iy >= H || ix < 0 || ix >= W)
            std::fill(dst + c * cin, dst + (c + 1) * cin, T(0));
          else
            std::memcpy(dst + c * cin, x + (std::ptrdiff_t(iy) * W + ix) * cin, sizeof(T) * std::size_t(cin));
        }
      }
      // B^T d over the rows into b (16 x cin after the tile), then (B^T d) B over the columns into V.
      const T* d = tile;
      T* b = tile + 16 * cin;
      for (int c = 0; c < 4; ++c) {
        const T *d0 = d + c * cin, *d1 = d + (4 + c) * cin, *d2 = d + (8 + c) * cin, *d3 = d + (12 + c) * cin;
        winogradSub(b + c * cin, d0, d2, cin);
        winogradAdd(b + (4 + c) * cin, d1, d2, cin);
        winogradSub(b + (8 + c) * cin, d2, d1, cin);
        winogradSub(b + (12 + c) * cin, d1, d3, cin);
      }
      T* v = V + t * cin;
      for (int r = 0; r < 4; ++r) {
        const T *b0 = b + (r * 4) * cin, *b1 = b0 + cin, *b2 = b1 + cin, *b3 = b2 + cin;
        winogradSub(v + (r * 4 + 0) * vs, b0, b2, cin);
        winogradAdd(v + (r * 4 + 1) * vs, b1, b2, cin);
        winogradSub(v + (r * 4 + 2) * vs, b2, b1, cin);
        winogradSub(v + (r * 4 + 3) * vs, b1, b3, cin);
      }
    }
}

/// Output rows 2 tr0 .. 2 tr1 - 1 (those inside the image) of the 3x3 'same' convolution of one
/// image x (H x W x cin, NHWC) with the transformed kernels U (cout x cin per ξ): written to y
/// (H x W x cout), without bias or activation. `scratch` holds winogradScratch(cin, cout, tiles).
template <class T>
void winogradTiles(const T* x, int H, int W, int cin, int cout, const T* U, int tr0, int tr1, T* scratch, T* y) {
  const int tw = (W + 1) / 2;
  const std::ptrdiff_t nt = std::ptrdiff_t(tr1 - tr0) * tw;
  T* V = scratch;                 // 16 x (cin x nt)
  T* M = V + 16 * cin * nt;       // 16 x (cout x nt)
  T* tile = M + 16 * cout * nt;   // 32 x max(cin, cout): one tile's input and its transform, then its output
  const std::ptrdiff_t vs = std::ptrdiff_t(cin) * nt, ms = std::ptrdiff_t(cout) * nt;
  winogradInputTiles(x, H, W, cin, tr0, tr1, V, tile);
  for (int xi = 0; xi < 16; ++xi)
    gemm(Op::N, Op::N, cout, nt, cin, U + std::ptrdiff_t(xi) * cout * cin, cout, V + xi * vs, cin, M + xi * ms, cout);
  // Output transform.
  for (int ty = tr0; ty < tr1; ++ty)
    for (int tx = 0; tx < tw; ++tx) {
      const std::ptrdiff_t t = std::ptrdiff_t(ty - tr0) * tw + tx;
      const T* m = M + t * cout;
      const int oy = 2 * ty, ox = 2 * tx;
      const bool full = oy + 2 <= H && ox + 2 <= W;
      // A^T m over the rows into sr (2 x 4 x cout after the tile's output), then (A^T m) A over the
      // columns into the output pixels (through `tile` for a partial tile).
      T* out = tile;
      T* sr = tile + 4 * cout;
      for (int c = 0; c < 4; ++c) {
        const T *m0 = m + c * ms, *m1 = m + (4 + c) * ms, *m2 = m + (8 + c) * ms, *m3 = m + (12 + c) * ms;
        winogradAdd3(sr + c * cout, m0, m1, m2, cout);
        winogradSub3(sr + (4 + c) * cout, m1, m2, m3, cout);
      }
      for (int a = 0; a < 2; ++a) {
        const T *s0 = sr + (4 * a) * cout, *s1 = s0 + cout, *s2 = s1 + cout, *s3 = s2 + cout;
        T* o0 = full ? y + (std::ptrdiff_t(oy + a) * W + ox) * cout : out + (a * 2) * cout;
        winogradAdd3(o0, s0, s1, s2, cout);
        winogradSub3(o0 + cout, s1, s2, s3, cout);
      }
      if (!full)
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b)
            if (oy + a < H && ox + b < W)
              std::memcpy(y + (std::ptrdiff_t(oy + a) * W + ox + b) * cout, out + (a * 2 + b) * cout,
                          sizeof(T) * std::size_t(cout));
    }
}

/// The weight gradient over tile rows [tr0, tr1) of one image: dU_ξ += dM_ξ V_ξ^T, where V are the
/// forward's transformed input tiles of x (H x W x cin) and dM_ξ = A dz A^T the transformed 2x2 tiles
/// of dz = dL/dz (H x W x cout; the adjoint of the output transform). dU: 16 cout x cin matrices.
/// `scratch` holds winogradScratch(cin, cout, tiles).
template <class T>
void winogradWeightGradientTiles(const T* x, const T* dz, int H, int W, int cin, int cout, int tr0, int tr1,
                                 T* scratch, T* dU) {
  const int tw = (W + 1) / 2;
  const std::ptrdiff_t nt = std::ptrdiff_t(tr1 - tr0) * tw;
  T* V = scratch;
  T* dM = V + 16 * cin * nt;
  T* tile = dM + 16 * cout * nt;
  const std::ptrdiff_t vs = std::ptrdiff_t(cin) * nt, ms = std::ptrdiff_t(cout) * nt;
  winogradInputTiles(x, H, W, cin, tr0, tr1, V, tile);
  for (int ty = tr0; ty < tr1; ++ty)
    for (int tx = 0; tx < tw; ++tx) {
      const std::ptrdiff_t t = std::ptrdiff_t(ty - tr0) * tw + tx;
      const int oy = 2 * ty, ox = 2 * tx;
      // The 2x2 x cout tile of dz, zeros outside the image.
      const T* g[4];
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          if (oy + a < H && ox + b < W) {
            g[a * 2 + b] = dz + (std::ptrdiff_t(oy + a) * W + ox + b) * cout;
          } else {
            T* z = tile + (a * 2 + b) * cout;
            std::fill(z, z + cout, T(0));
            g[a * 2 + b] = z;
          }
        }
      // A g over the rows (4 x 2 rows of cout after the zero tiles), then (A g) A^T over the columns.
      T* r = tile + 4 * cout;
      for (int c = 0; c < 2; ++c) {
        winogradCopy(r + (0 * 2 + c) * cout, g[c], cout);
        winogradAdd(r + (1 * 2 + c) * cout, g[c], g[2 + c], cout);
        winogradSub(r + (2 * 2 + c) * cout, g[c], g[2 + c], cout);
        winogradNeg(r + (3 * 2 + c) * cout, g[2 + c], cout);
      }
      T* m = dM + t * cout;
      for (int row = 0; row < 4; ++row) {
        const T *r0 = r + (row * 2) * cout, *r1 = r0 + cout;
        winogradCopy(m + (row * 4 + 0) * ms, r0, cout);
        winogradAdd(m + (row * 4 + 1) * ms, r0, r1, cout);
        winogradSub(m + (row * 4 + 2) * ms, r0, r1, cout);
        winogradNeg(m + (row * 4 + 3) * ms, r1, cout);
      }
    }
  for (int xi = 0; xi < 16; ++xi)
    gemmAccumulate(Op::N, Op::T, cout, cin, nt, dM + xi * ms, cout, V + xi * vs, cin,
                   dU + std::ptrdiff_t(xi) * cout * cin, cout);
}

/// dW += G^T dU_ξ G for every kernel (the adjoint of winogradKernels, not transposed): dW is
/// cout x 9 cin as W. `scratch` holds 12 cout scalars.
template <class T>
void winogradKernelGradient(const T* dU, int cout, int cin, T* dW, T* scratch) {
  const std::ptrdiff_t mat = std::ptrdiff_t(cout) * cin;
  T* t = scratch;  // (dU G) for one input channel: 4 x 3 rows of cout
  for (int i = 0; i < cin; ++i) {
    const T* u = dU + std::ptrdiff_t(i) * cout;
    // Over the columns: t(r, c) = sum_j dU(r, j) G(j, c), G's columns (1, .5, .5, 0), (0, .5, -.5, 0), (0, .5, .5, 1).
    for (int r = 0; r < 4; ++r) {
      const T *u0 = u + (r * 4 + 0) * mat, *u1 = u + (r * 4 + 1) * mat, *u2 = u + (r * 4 + 2) * mat,
              *u3 = u + (r * 4 + 3) * mat;
      T* o = t + (r * 3) * cout;
      for (int k = 0; k < cout; ++k) {
        o[k] = u0[k] + T(0.5) * (u1[k] + u2[k]);
        o[cout + k] = T(0.5) * (u1[k] - u2[k]);
        o[2 * cout + k] = T(0.5) * (u1[k] + u2[k]) + u3[k];
      }
    }
    // Over the rows: dg(ky, c) = sum_r G(r, ky) t(r, c).
    for (int c = 0; c < 3; ++c) {
      const T *t0 = t + (0 * 3 + c) * cout, *t1 = t + (1 * 3 + c) * cout, *t2 = t + (2 * 3 + c) * cout,
              *t3 = t + (3 * 3 + c) * cout;
      T* d0 = dW + (std::ptrdiff_t(0 * 3 + c) * cin + i) * cout;
      T* d1 = dW + (std::ptrdiff_t(1 * 3 + c) * cin + i) * cout;
      T* d2 = dW + (std::ptrdiff_t(2 * 3 + c) * cin + i) * cout;
      for (int k = 0; k < cout; ++k) {
        d0[k] += t0[k] + T(0.5) * (t1[k] + t2[k]);
        d1[k] += T(0.5) * (t1[k] - t2[k]);
        d2[k] += T(0.5) * (t1[k] + t2[k]) + t3[k];
      }
    }
  }
}

}  // namespace detail
}  // namespace nn
}  // namespace kinegrad
