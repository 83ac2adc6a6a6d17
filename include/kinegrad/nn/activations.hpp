#pragma once
// Pointwise activations. Each backward pass is written in terms of the
// activation's *output* y, so layers apply them in place and keep no
// pre-activation copy:
//   ReLU      y = max(z, 0)                  dy/dz = [y > 0]
//   LeakyReLU y = max(z, a z), 0 < a < 1     dy/dz = y > 0 ? 1 : a
//   Softplus  y = log(1 + e^z)               dy/dz = sigmoid(z) = 1 - e^-y
//   Tanh      y = tanh(z)                    dy/dz = 1 - y^2

#include <Eigen/Core>

#include "kinegrad/errors.hpp"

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
