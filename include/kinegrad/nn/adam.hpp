#pragma once
// Adam (Kingma & Ba 2015) with optional per-tensor gradient-norm clipping:
// before the update each parameter's gradient g is scaled by
// min(1, clip_norm / ||g||) when clip_norm > 0. Deterministic: no randomness.

#include <cmath>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/optim/adam_rule.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"

namespace kinegrad {
namespace nn {

/// One Adam step on a parameter list: the rule (optim::AdamRule: learning_rate 1e-3,
/// beta1 0.9, beta2 0.999, epsilon 1e-8) plus per-tensor clipping. (optim::AdamOptions
/// is the solver: the same rule with stopping rules and bounds.)
struct AdamStepOptions : optim::AdamRule {
  double clip_norm = 0.0;  ///< per-tensor gradient-norm limit; 0 disables clipping
};

template <class T>
class Adam {
 public:
  Adam(ParameterList<T> params, const AdamStepOptions& options = {}) : params_(std::move(params)), opt_(options) {
    KINEGRAD_CHECK(opt_.learning_rate > 0 && opt_.beta1 >= 0 && opt_.beta1 < 1 && opt_.beta2 >= 0 &&
                       opt_.beta2 < 1 && opt_.epsilon > 0 && opt_.clip_norm >= 0,
                   ValueError, "Adam: options out of range (learning_rate=", opt_.learning_rate,
                   ", beta1=", opt_.beta1, ", beta2=", opt_.beta2, ", epsilon=", opt_.epsilon,
                   ", clip_norm=", opt_.clip_norm, ")");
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
    const T step_size = T(opt_.learning_rate / bc1), inv_bc2 = T(1.0 / bc2), eps = T(opt_.epsilon);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      Parameter<T>& p = *params_[i];
      KINEGRAD_CHECK(p.grad.size() == m_[i].size(), SizeError, "Adam::step: parameter ", p.name,
                     ": expected ", m_[i].size(), " values, got ", p.grad.size());
      T scale = T(1);
      if (opt_.clip_norm > 0) {
        const T norm = p.grad.norm();
        if (norm > T(opt_.clip_norm)) scale = T(opt_.clip_norm) / norm;
      }
      m_[i].array() = b1 * m_[i].array() + (T(1) - b1) * scale * p.grad.array();
      v_[i].array() = b2 * v_[i].array() + (T(1) - b2) * (scale * p.grad.array()).square();
      p.value.array() -= step_size * m_[i].array() / ((v_[i].array() * inv_bc2).sqrt() + eps);
    }
  }

  void zeroGrad() { zeroGradients(params_); }
  long steps() const { return t_; }
  const AdamStepOptions& options() const { return opt_; }
  void setLearningRate(double lr) { opt_.learning_rate = lr; }
  const ParameterList<T>& parameters() const { return params_; }

 private:
  ParameterList<T> params_;
  AdamStepOptions opt_;
  std::vector<VectorX<T>> m_, v_;
  long t_ = 0;
};

}  // namespace nn
}  // namespace kinegrad
