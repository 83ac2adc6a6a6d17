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

#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {

/// Whether an operand of `gemm` is used as stored or transposed.
enum class Op { N, T };

/// C += op(A) op(B), where op(A) is m x k, op(B) is k x n and C is m x n. All three are
/// column-major with leading dimensions lda, ldb, ldc (the stride between columns as
/// stored: A is m x k stored when op_a == N and k x m stored when op_a == T). C must not
/// overlap A or B.
template <class T>
KINEGRAD_NOINLINE void gemmAccumulate(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k,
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

/// C = op(A) op(B): C is set to zero, then `gemmAccumulate`.
template <class T>
void gemm(Op op_a, Op op_b, std::ptrdiff_t m, std::ptrdiff_t n, std::ptrdiff_t k, const T* A, std::ptrdiff_t lda,
          const T* B, std::ptrdiff_t ldb, T* C, std::ptrdiff_t ldc) {
  if (ldc == m) {
    std::fill(C, C + m * n, T(0));  // one pass (column by column, m = 32 was a memset call per 128 bytes)
  } else {
    for (std::ptrdiff_t j = 0; j < n; ++j) std::fill(C + j * ldc, C + j * ldc + m, T(0));
  }
  gemmAccumulate(op_a, op_b, m, n, k, A, lda, B, ldb, C, ldc);
}

}  // namespace nn
}  // namespace kinegrad
