#pragma once
// Pointwise activations. Each backward pass is written in terms of the
// activation's *output* y, so layers apply them in place and keep no
// pre-activation copy:
//   ReLU      y = max(z, 0)                  dy/dz = [y > 0]
//   LeakyReLU y = max(z, a z), 0 < a < 1     dy/dz = y > 0 ? 1 : a
//   Softplus  y = log(1 + e^z)               dy/dz = sigmoid(z) = 1 - e^-y
//   Tanh      y = tanh(z)                    dy/dz = 1 - y^2

#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "kinegrad/errors.hpp"
#include "kinegrad/port.hpp"

namespace kinegrad {
namespace nn {

enum class Activation { None, Relu, LeakyRelu, Softplus, Tanh };

inline const char* activationName(Activation a) {
  switch (a) {
    case Activation::None: return "none";
    case Activation::Relu: return "relu";
    case Activation::LeakyRelu: return "leaky_relu";
    case Activation::Softplus: return "softplus";
    case Activation::Tanh: return "tanh";
  }
  return "?";
}

/// z <- f(z), in place, on any Eigen array expression.
template <class ArrayT>
void activationForward(Activation act, double slope, ArrayT&& z) {
  using T = typename std::decay_t<ArrayT>::Scalar;
  switch (act) {
    case Activation::None: break;
    case Activation::Relu: z = z.max(T(0)); break;
    case Activation::LeakyRelu: z = z.max(T(slope) * z); break;
    // max(z, 0) + log1p(exp(-|z|)) never overflows.
    case Activation::Softplus: z = z.max(T(0)) + (-z.abs()).exp().log1p(); break;
    case Activation::Tanh: z = z.tanh(); break;
  }
}

/// g <- g * f'(z), in place, with f'(z) computed from the output y = f(z).
template <class ArrayY, class ArrayG>
void activationBackward(Activation act, double slope, const ArrayY& y, ArrayG&& g) {
  using T = typename std::decay_t<ArrayG>::Scalar;
  using G = std::decay_t<ArrayG>;
  // (Leaky) ReLU on contiguous storage (whole images, the layers' case): one plain loop that the
  // compiler vectorises at any SSE level. y > 0 is tested on y's bits as a signed integer (positive
  // floats are positive integers, +0 is 0, negatives and -0 are negative): GCC does not if-convert
  // the float comparison, and Eigen's select() of a boolean comparison ran one element at a time,
  // 12 % of a training step at plain -O3.
  if constexpr ((std::is_same<T, float>::value || std::is_same<T, double>::value) &&
                (int(G::Flags) & Eigen::DirectAccessBit) && (int(ArrayY::Flags) & Eigen::DirectAccessBit)) {
    const bool contiguous = g.size() == y.size() && g.innerStride() == 1 && y.innerStride() == 1 &&
                            (g.cols() == 1 || g.outerStride() == g.rows()) &&
                            (y.cols() == 1 || y.outerStride() == y.rows()) && g.rows() == y.rows();
    if (contiguous && (act == Activation::Relu || act == Activation::LeakyRelu)) {
      using Bits = std::conditional_t<sizeof(T) == 4, std::int32_t, std::int64_t>;
      T* KINEGRAD_RESTRICT gp = g.data();
      const T* KINEGRAD_RESTRICT yp = y.data();
      const Eigen::Index n = g.size();
      if (act == Activation::Relu) {
        for (Eigen::Index i = 0; i < n; ++i) {
          Bits bits;
          std::memcpy(&bits, yp + i, sizeof bits);
          const T v = gp[i];
          gp[i] = bits > 0 ? v : T(0);
        }
      } else {
        const T a = T(slope);
        for (Eigen::Index i = 0; i < n; ++i) {
          Bits bits;
          std::memcpy(&bits, yp + i, sizeof bits);
          const T factor = bits > 0 ? T(1) : a;
          gp[i] *= factor;
        }
      }
      return;
    }
  }
  switch (act) {
    case Activation::None: break;
    case Activation::Relu: g = (y > T(0)).select(g, T(0)); break;
    case Activation::LeakyRelu: g = (y > T(0)).select(g, T(slope) * g); break;
    // sigmoid(z) = 1 - exp(-y) = -expm1(-y), accurate for small y.
    case Activation::Softplus: g = g * (-(-y).expm1()); break;
    case Activation::Tanh: g = g * (T(1) - y.square()); break;
  }
}

}  // namespace nn
}  // namespace kinegrad
