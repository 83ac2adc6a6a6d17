#pragma once
// Losses of the keypoint autoencoder and the dynamics baselines. Each returns
// the loss value and, when `grad` is not null, ADDS dL/dinput to *grad (which
// must already have the input's shape), so several terms can share one
// gradient tensor.

#include <algorithm>
#include <cmath>

#include "kinegrad/errors.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"

namespace kinegrad {
namespace nn {

namespace detail {
// Keeps an argument out of template deduction (so nullptr and double literals work).
template <class T>
struct NonDeduced {
  using type = T;
};
template <class T>
using NonDeducedT = typename NonDeduced<T>::type;
}  // namespace detail

/// L = (1/n) sum (pred - target)^2: the per-image sum of squares, averaged
/// over the batch (the video_structure reconstruction loss).
template <class T>
T sumSquaresLoss(const Tensor<T>& pred, const Tensor<T>& target, detail::NonDeducedT<Tensor<T>>* grad = nullptr) {
  checkShape("sumSquaresLoss", "target", target.shape(), pred.shape());
  const T inv_n = T(1) / T(std::max(1, pred.n()));
  const T loss = (pred.array() - target.array()).square().sum() * inv_n;
  if (grad) {
    checkShape("sumSquaresLoss", "gradient", grad->shape(), pred.shape());
    grad->array() += T(2) * inv_n * (pred.array() - target.array());
  }
  return loss;
}

/// L = mean over all elements of (pred - target)^2.
template <class T>
T mseLoss(const Tensor<T>& pred, const Tensor<T>& target, detail::NonDeducedT<Tensor<T>>* grad = nullptr) {
  checkShape("mseLoss", "target", target.shape(), pred.shape());
  const T inv = T(1) / T(std::max<std::ptrdiff_t>(1, pred.size()));
  const T loss = (pred.array() - target.array()).square().sum() * inv;
  if (grad) {
    checkShape("mseLoss", "gradient", grad->shape(), pred.shape());
    grad->array() += T(2) * inv * (pred.array() - target.array());
  }
  return loss;
}

/// L = weight * (1/n) sum |x|: heat-map sparsity (per-image L1, batch mean).
/// The gradient at exactly 0 is taken as 0.
template <class T>
T l1Loss(const Tensor<T>& x, detail::NonDeducedT<T> weight, detail::NonDeducedT<Tensor<T>>* grad = nullptr) {
  const T s = weight / T(std::max(1, x.n()));
  const T loss = x.array().abs().sum() * s;
  if (grad) {
    checkShape("l1Loss", "gradient", grad->shape(), x.shape());
    grad->array() += s * x.array().sign();
  }
  return loss;
}

namespace detail {
/// Temporal (centred) or spatial (not centred) separation; see the two functions below.
template <class T>
T separationLoss(const char* who, bool centred, const Tensor<T>& traj, double sigma, T weight, Tensor<T>* grad) {
  KINEGRAD_CHECK(traj.c() >= 2 && traj.h() >= 1, SizeError, who,
                 ": trajectories: expected shape [n, T, K, c>=2], got ", traj.shape().str());
  KINEGRAD_CHECK(std::isfinite(sigma) && sigma > 0, ValueError, who, ": sigma must be positive, got ", sigma);
  if (grad) checkShape(who, "gradient", grad->shape(), traj.shape());
  const int N = traj.n(), Tn = traj.h(), K = traj.w();
  if (K < 2 || N == 0) return T(0);
  const T pair_scale = weight / (T(N) * T(K) * T(K - 1));
  const T inv2s2 = T(1) / T(2 * sigma * sigma);
  T loss = 0;
  // T x K scratch (a few dozen scalars): local, so the function keeps no state between calls.
  MatrixX<T> ux(Tn, K), uy(Tn, K), gx(Tn, K), gy(Tn, K);
  for (int i = 0; i < N; ++i) {
    for (int t = 0; t < Tn; ++t)
      for (int k = 0; k < K; ++k) {
        ux(t, k) = traj(i, t, k, 0);
        uy(t, k) = traj(i, t, k, 1);
      }
    if (centred) {
      ux.rowwise() -= ux.colwise().mean();
      uy.rowwise() -= uy.colwise().mean();
    }
    gx.setZero();
    gy.setZero();
    for (int a = 0; a < K; ++a)
      for (int b = 0; b < K; ++b) {
        if (a == b) continue;
        const T D = ((ux.col(a) - ux.col(b)).squaredNorm() + (uy.col(a) - uy.col(b)).squaredNorm()) / T(Tn);
        const T e = std::exp(-D * inv2s2);
        loss += pair_scale * e;
        // dL/dD = -pair_scale e / (2 sigma^2); dD/du_a = (2/T)(u_a - u_b) = -dD/du_b.
        const T g = -pair_scale * e * inv2s2 * T(2) / T(Tn);
        gx.col(a) += g * (ux.col(a) - ux.col(b));
        gx.col(b) -= g * (ux.col(a) - ux.col(b));
        gy.col(a) += g * (uy.col(a) - uy.col(b));
        gy.col(b) -= g * (uy.col(a) - uy.col(b));
      }
    if (grad) {
      // Centring is a projection: its backward subtracts the mean over time.
      if (centred) {
        gx.rowwise() -= gx.colwise().mean();
        gy.rowwise() -= gy.colwise().mean();
      }
      for (int t = 0; t < Tn; ++t)
        for (int k = 0; k < K; ++k) {
          (*grad)(i, t, k, 0) += gx(t, k);
          (*grad)(i, t, k, 1) += gy(t, k);
        }
    }
  }
  return loss;
}
}  // namespace detail

/// Temporal separation loss (Minderer et al. 2019) on trajectories of shape
/// [n, T, K, c >= 2] (x, y in the first two channels, e.g. keypoints stacked
/// over time). With the centred trajectories u_tk = (x,y)_tk - mean_t (x,y)_tk
/// and D_ij = (1/T) sum_t |u_ti - u_tj|^2,
///   L = weight * (1/n) sum_batch mean_{i != j} exp(-D_ij / (2 sigma^2)).
/// Keypoints that move alike are pushed apart in motion; K = 1 gives 0. Keypoints
/// on one rigid object that mostly translates move alike wherever they sit on it:
/// this term cannot spread them over the object (spatialSeparationLoss can).
template <class T>
T temporalSeparationLoss(const Tensor<T>& traj, double sigma, detail::NonDeducedT<T> weight,
                         detail::NonDeducedT<Tensor<T>>* grad = nullptr) {
  return detail::separationLoss<T>("temporalSeparationLoss", true, traj, sigma, weight, grad);
}

/// Spatial separation: the same with the trajectories not centred, so
/// D_ij = (1/T) sum_t |p_ti - p_tj|^2 is the mean squared distance between two
/// keypoints over the frames. Keypoints closer than about sigma are pushed apart
/// in the image, whether or not they move alike.
template <class T>
T spatialSeparationLoss(const Tensor<T>& traj, double sigma, detail::NonDeducedT<T> weight,
                        detail::NonDeducedT<Tensor<T>>* grad = nullptr) {
  return detail::separationLoss<T>("spatialSeparationLoss", false, traj, sigma, weight, grad);
}

/// L = weight * sum ||w||^2 over the parameters with decay set (kernels);
/// adds 2 weight w to their gradients.
template <class T>
T weightDecayLoss(const ParameterList<T>& params, detail::NonDeducedT<T> weight, bool add_gradient) {
  T loss = 0;
  for (auto* p : params) {
    if (!p->decay) continue;
    loss += weight * p->value.squaredNorm();
    if (add_gradient) p->grad += (T(2) * weight) * p->value;
  }
  return loss;
}

}  // namespace nn
}  // namespace kinegrad
