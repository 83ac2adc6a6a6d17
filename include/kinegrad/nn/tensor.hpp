#pragma once
// A dense 4-D tensor in NHWC (channels-last) order, the layout every nn op uses.
//
// Why NHWC: a pixel's channels are contiguous, so the tensor viewed as an Eigen
// matrix is C x (N*H*W) column-major, a 3x3 convolution's im2col copies whole
// channel vectors, and a 1x1 convolution or a dense layer is a single GEMM on
// that view with no copy at all. Measured against NCHW for this network the
// im2col copies were the difference (see docs/benchmarks.md).
//
// Storage never shrinks: resize() within the capacity reached so far does not
// allocate, which is what keeps the training step allocation-free after the
// first (warm-up) call.

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace nn {

/// Shape of an NHWC tensor.
struct Shape {
  int n = 0, h = 0, w = 0, c = 0;
  std::ptrdiff_t size() const { return std::ptrdiff_t(n) * h * w * c; }
  bool operator==(const Shape& o) const { return n == o.n && h == o.h && w == o.w && c == o.c; }
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string str() const {
    return ::kinegrad::detail::concat("[n=", n, ", h=", h, ", w=", w, ", c=", c, "]");
  }
};

template <class T>
using MatrixX = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
template <class T>
using VectorX = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T>
using MatrixMap = Eigen::Map<MatrixX<T>, Eigen::Unaligned>;
template <class T>
using ConstMatrixMap = Eigen::Map<const MatrixX<T>, Eigen::Unaligned>;

/// Grow-only aligned scratch buffer: get(n) reallocates only when n exceeds
/// every size asked for before.
template <class T>
class Scratch {
 public:
  T* get(std::ptrdiff_t n) {
    if (std::size_t(n) > buf_.size()) buf_.resize(std::size_t(n));
    return buf_.data();
  }
  MatrixMap<T> matrix(std::ptrdiff_t rows, std::ptrdiff_t cols) {
    return MatrixMap<T>(get(rows * cols), rows, cols);
  }

 private:
  std::vector<T, Eigen::aligned_allocator<T>> buf_;
};

template <class T>
class Tensor {
 public:
  using Scalar = T;
  Tensor() = default;
  Tensor(int n, int h, int w, int c) { resize(n, h, w, c); }
  explicit Tensor(const Shape& s) { resize(s); }

  /// Sets the shape; the contents are unspecified afterwards (not zeroed).
  void resize(int n, int h, int w, int c) {
    KINEGRAD_CHECK(n >= 0 && h >= 0 && w >= 0 && c >= 0, SizeError,
                   "Tensor::resize: negative dimension in [", n, ", ", h, ", ", w, ", ", c, "]");
    shape_ = Shape{n, h, w, c};
    // Grow only: shrinking keeps the capacity, and growing back within it
    // neither allocates nor zero-fills.
    if (std::size_t(shape_.size()) > data_.size()) data_.resize(std::size_t(shape_.size()));
  }
  void resize(const Shape& s) { resize(s.n, s.h, s.w, s.c); }

  const Shape& shape() const { return shape_; }
  int n() const { return shape_.n; }
  int h() const { return shape_.h; }
  int w() const { return shape_.w; }
  int c() const { return shape_.c; }
  std::ptrdiff_t size() const { return shape_.size(); }
  std::ptrdiff_t pixels() const { return std::ptrdiff_t(shape_.n) * shape_.h * shape_.w; }

  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T* image(int i) { return data_.data() + std::ptrdiff_t(i) * shape_.h * shape_.w * shape_.c; }
  const T* image(int i) const {
    return data_.data() + std::ptrdiff_t(i) * shape_.h * shape_.w * shape_.c;
  }

  T& operator()(int i, int y, int x, int ch) { return data_[index(i, y, x, ch)]; }
  const T& operator()(int i, int y, int x, int ch) const { return data_[index(i, y, x, ch)]; }
  T& operator[](std::ptrdiff_t i) { return data_[std::size_t(i)]; }
  const T& operator[](std::ptrdiff_t i) const { return data_[std::size_t(i)]; }

  /// The tensor as a C x (N*H*W) column-major matrix (one column per pixel).
  MatrixMap<T> mat() { return MatrixMap<T>(data(), shape_.c, pixels()); }
  ConstMatrixMap<T> mat() const { return ConstMatrixMap<T>(data(), shape_.c, pixels()); }
  /// One image as a C x (H*W) matrix.
  MatrixMap<T> imageMat(int i) { return MatrixMap<T>(image(i), shape_.c, std::ptrdiff_t(shape_.h) * shape_.w); }
  ConstMatrixMap<T> imageMat(int i) const {
    return ConstMatrixMap<T>(image(i), shape_.c, std::ptrdiff_t(shape_.h) * shape_.w);
  }
  /// All values as a flat array.
  Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>> array() {
    return Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>(data(), size());
  }
  Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>> array() const {
    return Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>(data(), size());
  }

  void setZero() { std::fill(data_.begin(), data_.begin() + size(), T(0)); }
  void setConstant(T v) { std::fill(data_.begin(), data_.begin() + size(), v); }

  /// Copy with another scalar type (e.g. float model data into a double check).
  template <class U>
  Tensor<U> cast() const {
    Tensor<U> out(shape_);
    for (std::ptrdiff_t i = 0; i < size(); ++i) out[i] = static_cast<U>(data_[std::size_t(i)]);
    return out;
  }

 private:
  std::size_t index(int i, int y, int x, int ch) const {
    KINEGRAD_ASSERT(i >= 0 && i < shape_.n && y >= 0 && y < shape_.h && x >= 0 && x < shape_.w &&
                        ch >= 0 && ch < shape_.c,
                    "Tensor index out of range");
    return ((std::size_t(i) * shape_.h + y) * shape_.w + x) * shape_.c + ch;
  }
  Shape shape_;
  std::vector<T, Eigen::aligned_allocator<T>> data_;
};

/// Throws SizeError naming `where` and both shapes unless `actual == expected`.
inline void checkShape(const char* where, const char* what, const Shape& actual, const Shape& expected) {
  KINEGRAD_CHECK(actual == expected, SizeError, where, ": ", what, ": expected shape ", expected.str(),
                 ", got ", actual.str());
}

}  // namespace nn
}  // namespace kinegrad
