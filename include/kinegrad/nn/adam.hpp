#pragma once
// Adam (Kingma & Ba 2015) with optional per-tensor gradient-norm clipping:
// before the update each parameter's gradient g is scaled by
// min(1, clipNorm / ||g||) when clipNorm > 0. Deterministic: no randomness.

#include <cmath>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"

namespace kinegrad {
namespace nn {

struct AdamOptions {
  double learningRate = 1e-3;  ///< step size alpha
  double beta1 = 0.9;          ///< first-moment decay
  double beta2 = 0.999;        ///< second-moment decay
  double epsilon = 1e-8;       ///< added to sqrt(v_hat)
  double clipNorm = 0.0;       ///< per-tensor gradient-norm limit; 0 disables clipping
};

template <class T>
class Adam {
 public:
  Adam(ParameterList<T> params, const AdamOptions& options = {}) : params_(std::move(params)), opt_(options) {
    KINEGRAD_CHECK(opt_.learningRate > 0 && opt_.beta1 >= 0 && opt_.beta1 < 1 && opt_.beta2 >= 0 &&
                       opt_.beta2 < 1 && opt_.epsilon > 0 && opt_.clipNorm >= 0,
                   ValueError, "Adam: options out of range (learningRate=", opt_.learningRate,
                   ", beta1=", opt_.beta1, ", beta2=", opt_.beta2, ", epsilon=", opt_.epsilon,
                   ", clipNorm=", opt_.clipNorm, ")");
    m_.resize(params_.size());
    v_.resize(params_.size());
    for (std::size_t i = 0; i < params_.size(); ++i) {
      m_[i].setZero(params_[i]->size());
      v_[i].setZero(params_[i]->size());
    }
  }

  /// One update with the current gradients (which are left as they are).
  void step() {
    ++t_;
    const double bc1 = 1 - std::pow(opt_.beta1, double(t_)), bc2 = 1 - std::pow(opt_.beta2, double(t_));
    const T b1 = T(opt_.beta1), b2 = T(opt_.beta2);
    const T stepSize = T(opt_.learningRate / bc1), invBc2 = T(1.0 / bc2), eps = T(opt_.epsilon);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      Parameter<T>& p = *params_[i];
      KINEGRAD_CHECK(p.grad.size() == m_[i].size(), SizeError, "Adam::step: parameter ", p.name,
                     ": expected ", m_[i].size(), " values, got ", p.grad.size());
      T scale = T(1);
      if (opt_.clipNorm > 0) {
        const T norm = p.grad.norm();
        if (norm > T(opt_.clipNorm)) scale = T(opt_.clipNorm) / norm;
      }
      m_[i].array() = b1 * m_[i].array() + (T(1) - b1) * scale * p.grad.array();
      v_[i].array() = b2 * v_[i].array() + (T(1) - b2) * (scale * p.grad.array()).square();
      p.value.array() -= stepSize * m_[i].array() / ((v_[i].array() * invBc2).sqrt() + eps);
    }
  }

  void zeroGrad() { zeroGradients(params_); }
  long steps() const { return t_; }
  const AdamOptions& options() const { return opt_; }
  void setLearningRate(double lr) { opt_.learningRate = lr; }
  const ParameterList<T>& parameters() const { return params_; }

 private:
  ParameterList<T> params_;
  AdamOptions opt_;
  std::vector<VectorX<T>> m_, v_;
  long t_ = 0;
};

}  // namespace nn
}  // namespace kinegrad
