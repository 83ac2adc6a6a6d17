#pragma once
// Fully connected layer with a fused activation, for the dynamics baselines.
// Input and output are tensors of shape [n, 1, 1, features]; as matrices
// (features x n): Y = f(W X + b), and with G = dL/dY * f'(Y):
//   dL/dW += G X^T,  dL/db += G 1,  dL/dX = W^T G.

#include <string>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/gemm.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"

namespace kinegrad {
namespace nn {

template <class T>
class Dense {
 public:
  Dense() = default;
  Dense(std::string name, int in, int out, Activation act = Activation::None, double slope = 0.2)
      : name_(std::move(name)), in_(in), out_(out), act_(act), slope_(slope) {
    KINEGRAD_CHECK(in > 0 && out > 0, ValueError, "Dense(", name_, "): sizes must be positive, got in=", in,
                   " out=", out);
    weight = Parameter<T>(name_ + "/kernel", {in, out}, true);
    bias = Parameter<T>(name_ + "/bias", {out}, false);
  }

  void initialize(Rng& rng) {
    if (act_ == Activation::Relu || act_ == Activation::LeakyRelu)
      initHeUniform(weight, in_, rng);
    else
      initGlorotUniform(weight, in_, out_, rng);
    bias.value.setZero();
  }
  void parameters(ParameterList<T>& out) {
    out.push_back(&weight);
    out.push_back(&bias);
  }
  const std::string& name() const { return name_; }

  void forward(const Tensor<T>& x, Tensor<T>& y) const {
    checkInput(x.shape());
    y.resize(x.n(), 1, 1, out_);
    const ConstMatrixMap<T> W(weight.value.data(), out_, in_);
    MatrixMap<T> Y = y.mat();
    gemm(Op::N, Op::N, out_, x.n(), in_, W.data(), out_, x.data(), in_, Y.data(), out_);
    Y.colwise() += bias.value;
    activationForward(act_, slope_, Y.array());
  }

  /// Accumulates parameter gradients; writes dL/dx if dx is not null. dy is
  /// used as scratch (holds dL/dz on return).
  void backward(const Tensor<T>& x, const Tensor<T>& y, Tensor<T>& dy, Tensor<T>* dx) {
    checkInput(x.shape());
    checkShape(name_.c_str(), "output gradient", dy.shape(), Shape{x.n(), 1, 1, out_});
    checkShape(name_.c_str(), "output", y.shape(), Shape{x.n(), 1, 1, out_});
    MatrixMap<T> G = dy.mat();
    activationBackward(act_, slope_, y.mat().array(), G.array());
    gemmAccumulate(Op::N, Op::T, out_, in_, x.n(), G.data(), out_, x.data(), in_, weight.grad.data(), out_);
    bias.grad.noalias() += G.rowwise().sum();
    if (dx) {
      dx->resize(x.shape());
      gemm(Op::T, Op::N, in_, x.n(), out_, weight.value.data(), out_, G.data(), out_, dx->data(), in_);
    }
  }

  Parameter<T> weight, bias;

 private:
  void checkInput(const Shape& s) const {
    KINEGRAD_CHECK(s.h == 1 && s.w == 1 && s.c == in_, SizeError, "Dense(", name_, "): input: expected shape ",
                   Shape{s.n, 1, 1, in_}.str(), ", got ", s.str());
  }
  std::string name_;
  int in_ = 0, out_ = 0;
  Activation act_ = Activation::None;
  double slope_ = 0.2;
};

}  // namespace nn
}  // namespace kinegrad
