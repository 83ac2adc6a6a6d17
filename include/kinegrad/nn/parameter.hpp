#pragma once
// A trainable tensor: its value, its gradient and how it is initialised.
//
// Parameters are stored flat; `shape` gives the row-major dimensions of the
// flat data (a convolution kernel is [kh, kw, cin, cout], TensorFlow's HWIO;
// a dense kernel [in, out]; a bias [out]). The name is what weight files match on.

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace nn {

template <class T>
struct Parameter {
  std::string name;
  std::vector<int> shape;
  Eigen::Matrix<T, Eigen::Dynamic, 1> value;
  Eigen::Matrix<T, Eigen::Dynamic, 1> grad;
  /// Weight decay applies to kernels, not to biases.
  bool decay = true;

  Parameter() = default;
  Parameter(std::string name_, std::vector<int> shape_, bool decay_)
      : name(std::move(name_)), shape(std::move(shape_)), decay(decay_) {
    std::ptrdiff_t n = 1;
    for (int d : shape) n *= d;
    value.setZero(n);
    grad.setZero(n);
  }
  std::ptrdiff_t size() const { return value.size(); }
  std::string shapeString() const {
    std::string s = "[";
    for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
    return s + "]";
  }
};

template <class T>
using ParameterList = std::vector<Parameter<T>*>;

/// He (Kaiming) uniform: U(-a, a), a = sqrt(6 / fan_in), for (leaky) ReLU layers.
template <class T>
void initHeUniform(Parameter<T>& p, int fan_in, Rng& rng) {
  KINEGRAD_CHECK(fan_in > 0, ValueError, "initHeUniform(", p.name, "): fan_in must be positive, got ", fan_in);
  const double a = std::sqrt(6.0 / fan_in);
  for (Eigen::Index i = 0; i < p.value.size(); ++i) p.value[i] = T(rng.uniform(-a, a));
}

/// Glorot (Xavier) uniform: U(-a, a), a = sqrt(6 / (fan_in + fan_out)).
template <class T>
void initGlorotUniform(Parameter<T>& p, int fan_in, int fan_out, Rng& rng) {
  KINEGRAD_CHECK(fan_in > 0 && fan_out > 0, ValueError, "initGlorotUniform(", p.name,
                 "): fan-in and fan-out must be positive, got ", fan_in, " and ", fan_out);
  const double a = std::sqrt(6.0 / (fan_in + fan_out));
  for (Eigen::Index i = 0; i < p.value.size(); ++i) p.value[i] = T(rng.uniform(-a, a));
}

template <class T>
void zeroGradients(const ParameterList<T>& params) {
  for (auto* p : params) p->grad.setZero();
}

template <class T>
std::ptrdiff_t parameterCount(const ParameterList<T>& params) {
  std::ptrdiff_t n = 0;
  for (auto* p : params) n += p->size();
  return n;
}

}  // namespace nn
}  // namespace kinegrad
