#pragma once
// Parameter-free tensor ops with their backward passes: coordinate channels,
// channel concatenation, addition, bilinear resize (align corners) and
// average pooling. All tensors are NHWC (see tensor.hpp).

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/tensor.hpp"

namespace kinegrad {
namespace nn {

/// Coordinate value of pixel index i of n along [from, to] (n = 1 gives 0).
inline double gridCoordinate(int i, int n, double from, double to) {
  return n > 1 ? from + (to - from) * double(i) / double(n - 1) : 0.0;
}

/// "CoordConv": y = [x, xcoord, ycoord] with xcoord from -1 (left) to 1
/// (right) and ycoord from +1 (top) to -1 (bottom). Backward: the first C
/// channels of dy.
template <class T>
void addCoordChannels(const Tensor<T>& x, Tensor<T>& y) {
  const int C = x.c();
  y.resize(x.n(), x.h(), x.w(), C + 2);
  for (int i = 0; i < x.n(); ++i)
    for (int r = 0; r < x.h(); ++r) {
      const T yc = T(gridCoordinate(r, x.h(), 1.0, -1.0));
      for (int c = 0; c < x.w(); ++c) {
        const T* src = &x(i, r, c, 0);
        T* dst = &y(i, r, c, 0);
        std::copy(src, src + C, dst);
        dst[C] = T(gridCoordinate(c, x.w(), -1.0, 1.0));
        dst[C + 1] = yc;
      }
    }
}

template <class T>
void addCoordChannelsBackward(const Tensor<T>& dy, Tensor<T>& dx) {
  KINEGRAD_CHECK(dy.c() >= 2, SizeError, "addCoordChannelsBackward: dy: expected at least 2 channels, got ",
                 dy.c());
  dx.resize(dy.n(), dy.h(), dy.w(), dy.c() - 2);
  dx.mat() = dy.mat().topRows(dy.c() - 2);
}

/// y = concatenation of the inputs along channels (all of equal n, h, w);
/// null inputs are skipped.
template <class T>
void concatChannels(std::initializer_list<const Tensor<T>*> xs, Tensor<T>& y) {
  const Tensor<T>* first = nullptr;
  int C = 0, k = 0;
  for (const auto* x : xs) {
    if (!x) continue;
    if (!first) first = x;
    const Shape s = x->shape(), s0 = first->shape();
    KINEGRAD_CHECK(s.n == s0.n && s.h == s0.h && s.w == s0.w, SizeError, "concatChannels: input ", k,
                   ": expected shape [n=", s0.n, ", h=", s0.h, ", w=", s0.w, ", c=*], got ", s.str());
    C += s.c;
    ++k;
  }
  KINEGRAD_CHECK(first != nullptr, SizeError, "concatChannels: expected at least 1 input, got 0");
  y.resize(first->n(), first->h(), first->w(), C);
  MatrixMap<T> Y = y.mat();
  int off = 0;
  for (const auto* x : xs) {
    if (!x) continue;
    Y.middleRows(off, x->c()) = x->mat();
    off += x->c();
  }
}

/// A slot of concatChannelsBackward: the gradient to write (null to skip the
/// copy) and the number of channels the input had.
template <class T>
struct ConcatSlot {
  Tensor<T>* grad;
  int channels;
};

/// Splits dy back into the inputs' gradients, in the forward's order.
template <class T>
void concatChannelsBackward(const Tensor<T>& dy, std::initializer_list<ConcatSlot<T>> slots) {
  int total = 0;
  for (const auto& s : slots) total += s.channels;
  KINEGRAD_CHECK(total == dy.c(), SizeError, "concatChannelsBackward: dy channels: expected ", total, ", got ",
                 dy.c());
  int off = 0;
  for (const auto& s : slots) {
    if (s.grad && s.channels > 0) {
      s.grad->resize(dy.n(), dy.h(), dy.w(), s.channels);
      s.grad->mat() = dy.mat().middleRows(off, s.channels);
    }
    off += s.channels;
  }
}

/// y = a + b (equal shapes). Backward: dL/da = dL/db = dL/dy.
template <class T>
void add(const Tensor<T>& a, const Tensor<T>& b, Tensor<T>& y) {
  checkShape("add", "second operand", b.shape(), a.shape());
  y.resize(a.shape());
  y.array() = a.array() + b.array();
}

/// Bilinear resize to out_h x out_w with aligned corners (TensorFlow
/// align_corners=True): output pixel o samples input coordinate
/// o * (in - 1) / (out - 1).
template <class T>
void resizeBilinear(const Tensor<T>& x, int out_h, int out_w, Tensor<T>& y);

namespace detail {
struct LerpTap {
  int i0, i1;
  double f;
};
inline LerpTap lerpTap(int o, int in, int out) {
  const double scale = out > 1 ? double(in - 1) / double(out - 1) : 0.0;
  const double src = o * scale;
  const int i0 = std::min(int(std::floor(src)), in - 1);
  return LerpTap{i0, std::min(i0 + 1, in - 1), src - i0};
}
}  // namespace detail

template <class T>
void resizeBilinear(const Tensor<T>& x, int out_h, int out_w, Tensor<T>& y) {
  KINEGRAD_CHECK(out_h > 0 && out_w > 0 && x.h() > 0 && x.w() > 0, SizeError,
                 "resizeBilinear: expected positive sizes, got input ", x.shape().str(), " and output ", out_h,
                 "x", out_w);
  y.resize(x.n(), out_h, out_w, x.c());

  const int C = x.c();
  for (int i = 0; i < x.n(); ++i)
    for (int r = 0; r < out_h; ++r) {
      const detail::LerpTap a = detail::lerpTap(r, x.h(), out_h);
      for (int c = 0; c < out_w; ++c) {
        const detail::LerpTap b = detail::lerpTap(c, x.w(), out_w);
        const T w00 = T((1 - a.f) * (1 - b.f)), w01 = T((1 - a.f) * b.f), w10 = T(a.f * (1 - b.f)),
                w11 = T(a.f * b.f);
        const T *p00 = &x(i, a.i0, b.i0, 0), *p01 = &x(i, a.i0, b.i1, 0), *p10 = &x(i, a.i1, b.i0, 0),
                *p11 = &x(i, a.i1, b.i1, 0);
        T* d = &y(i, r, c, 0);
        for (int k = 0; k < C; ++k) d[k] = w00 * p00[k] + w01 * p01[k] + w10 * p10[k] + w11 * p11[k];
      }
    }
}

/// dL/dx of resizeBilinear for an input of shape `in_shape`.
template <class T>
void resizeBilinearBackward(const Tensor<T>& dy, const Shape& in_shape, Tensor<T>& dx) {
  KINEGRAD_CHECK(dy.n() == in_shape.n && dy.c() == in_shape.c, SizeError,
                 "resizeBilinearBackward: dy: expected n=", in_shape.n, " c=", in_shape.c, ", got ",
                 dy.shape().str());
  dx.resize(in_shape);
  dx.setZero();

  const int C = dy.c();
  for (int i = 0; i < dy.n(); ++i)
    for (int r = 0; r < dy.h(); ++r) {
      const detail::LerpTap a = detail::lerpTap(r, in_shape.h, dy.h());
      for (int c = 0; c < dy.w(); ++c) {
        const detail::LerpTap b = detail::lerpTap(c, in_shape.w, dy.w());
        const T w00 = T((1 - a.f) * (1 - b.f)), w01 = T((1 - a.f) * b.f), w10 = T(a.f * (1 - b.f)),
                w11 = T(a.f * b.f);
        T *p00 = &dx(i, a.i0, b.i0, 0), *p01 = &dx(i, a.i0, b.i1, 0), *p10 = &dx(i, a.i1, b.i0, 0),
          *p11 = &dx(i, a.i1, b.i1, 0);
        const T* g = &dy(i, r, c, 0);
        for (int k = 0; k < C; ++k) {
          p00[k] += w00 * g[k];
          p01[k] += w01 * g[k];
          p10[k] += w10 * g[k];
          p11[k] += w11 * g[k];
        }
      }
    }
}

/// Average pooling over non-overlapping k x k windows (h and w divisible by k).
template <class T>
void avgPool(const Tensor<T>& x, int k, Tensor<T>& y) {
  KINEGRAD_CHECK(k > 0 && x.h() % k == 0 && x.w() % k == 0, SizeError, "avgPool: input ", x.shape().str(),
                 " is not divisible into ", k, "x", k, " windows");
  y.resize(x.n(), x.h() / k, x.w() / k, x.c());
  y.setZero();
  const T inv = T(1) / T(k * k);
  const int C = x.c();
  for (int i = 0; i < x.n(); ++i)
    for (int r = 0; r < x.h(); ++r)
      for (int c = 0; c < x.w(); ++c) {
        const T* s = &x(i, r, c, 0);
        T* d = &y(i, r / k, c / k, 0);
        for (int ch = 0; ch < C; ++ch) d[ch] += inv * s[ch];
      }
}

template <class T>
void avgPoolBackward(const Tensor<T>& dy, int k, Tensor<T>& dx) {
  KINEGRAD_CHECK(k > 0, ValueError, "avgPoolBackward: window must be positive, got ", k);
  dx.resize(dy.n(), dy.h() * k, dy.w() * k, dy.c());
  const T inv = T(1) / T(k * k);
  const int C = dy.c();
  for (int i = 0; i < dx.n(); ++i)
    for (int r = 0; r < dx.h(); ++r)
      for (int c = 0; c < dx.w(); ++c) {
        const T* s = &dy(i, r / k, c / k, 0);
        T* d = &dx(i, r, c, 0);
        for (int ch = 0; ch < C; ++ch) d[ch] = inv * s[ch];
      }
}

}  // namespace nn
}  // namespace kinegrad
