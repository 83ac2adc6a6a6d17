#pragma once
// The two keypoint bottleneck ops of the video_structure detector.
//
// Keypoints are tensors of shape [n, 1, K, 3] holding (x, y, intensity) per
// keypoint, x and y in [-1, 1] on the image grid (x left -> right from -1 to 1,
// y top -> bottom from +1 to -1, as the coordinate channels).
//
// heatmapsToKeypoints: for non-negative maps m_k (shape [n, H, W, K])
//   S_k = sum_p m_kp,  x_k = sum_p m_kp gx_p / (S_k + eps),  y_k likewise with gy,
//   mu_k = S_k / (H W),  intensity_k = mu_k / (eps + max_j mu_j).
// The max passes its gradient to the arg-max keypoint (as TensorFlow's).
//
// keypointsToGaussianMaps: map_k(p) = intensity_k exp(-((gx_p - x_k)^2 + (gy_p - y_k)^2) / w),
//   w = 2 (sigma / W)^2, the video_structure convention (sigma = 1.5 is its default): the
//   one GaussianKernel (camera/gaussian_kernel.hpp) on the grid frame, GaussianKernel::forGrid.

#include <Eigen/Core>

#include <cmath>
#include <algorithm>

#include "kinegrad/camera/gaussian_kernel.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"

namespace kinegrad {
namespace nn {

constexpr double kKeypointEpsilon = 1e-6;

inline Shape keypointShape(int n, int K) { return Shape{n, 1, K, 3}; }

/// Upper bound on K (keeps the per-image sums on the stack).
constexpr int kMaxKeypoints = 256;

namespace detail {
// S_k = sum m, ax_k = sum m gx, ay_k = sum m gy for image i.
template <class T>
void keypointSums(const Tensor<T>& maps, int i, T* S, T* ax, T* ay) {
  const int K = maps.c(), H = maps.h(), W = maps.w();
  for (int r = 0; r < H; ++r) {
    const T gy = T(gridCoordinate(r, H, 1.0, -1.0));
    for (int c = 0; c < W; ++c) {
      const T gx = T(gridCoordinate(c, W, -1.0, 1.0));
      const T* m = &maps(i, r, c, 0);
      for (int k = 0; k < K; ++k) {
        S[k] += m[k];
        ax[k] += m[k] * gx;
        ay[k] += m[k] * gy;
      }
    }
  }
}
}  // namespace detail

template <class T>
void heatmapsToKeypoints(const Tensor<T>& maps, Tensor<T>& keypoints) {
  KINEGRAD_CHECK(maps.h() > 0 && maps.w() > 0 && maps.c() > 0 && maps.c() <= kMaxKeypoints, SizeError,
                 "heatmapsToKeypoints: heat maps: expected [n, h, w, K] with 1 <= K <= ", kMaxKeypoints,
                 ", got ", maps.shape().str());
  const int K = maps.c(), H = maps.h(), W = maps.w();
  keypoints.resize(keypointShape(maps.n(), K));
  const T eps = T(kKeypointEpsilon);
  for (int i = 0; i < maps.n(); ++i) {
    T S[kMaxKeypoints] = {}, ax[kMaxKeypoints] = {}, ay[kMaxKeypoints] = {};
    detail::keypointSums(maps, i, S, ax, ay);
    T max_s = S[0];
    for (int k = 1; k < K; ++k) max_s = std::max(max_s, S[k]);
    const T max_mean = max_s / T(H * W);
    for (int k = 0; k < K; ++k) {
      keypoints(i, 0, k, 0) = ax[k] / (S[k] + eps);
      keypoints(i, 0, k, 1) = ay[k] / (S[k] + eps);
      keypoints(i, 0, k, 2) = (S[k] / T(H * W)) / (eps + max_mean);
    }
  }
}

/// dL/dmaps from dL/dkeypoints (overwrites dmaps).
template <class T>
void heatmapsToKeypointsBackward(const Tensor<T>& maps, const Tensor<T>& keypoints, const Tensor<T>& dkeypoints,
                                 Tensor<T>& dmaps) {
  const int K = maps.c(), H = maps.h(), W = maps.w(), HW = H * W;
  // As the forward pass: the per-image sums below are arrays of kMaxKeypoints.
  KINEGRAD_CHECK(H > 0 && W > 0 && K > 0 && K <= kMaxKeypoints, SizeError,
                 "heatmapsToKeypointsBackward: heat maps: expected [n, h, w, K] with 1 <= K <= ", kMaxKeypoints,
                 ", got ", maps.shape().str());
  checkShape("heatmapsToKeypointsBackward", "keypoints", keypoints.shape(), keypointShape(maps.n(), K));
  checkShape("heatmapsToKeypointsBackward", "keypoint gradient", dkeypoints.shape(), keypointShape(maps.n(), K));
  dmaps.resize(maps.shape());
  const T eps = T(kKeypointEpsilon);
  for (int i = 0; i < maps.n(); ++i) {
    T S[kMaxKeypoints] = {}, ax[kMaxKeypoints] = {}, ay[kMaxKeypoints] = {};
    detail::keypointSums(maps, i, S, ax, ay);
    int arg_max = 0;
    for (int k = 1; k < K; ++k)
      if (S[k] > S[arg_max]) arg_max = k;
    const T denom = eps + S[arg_max] / T(HW);
    // d intensity_k / d mu_k = 1/denom; d intensity_k / d max_mean = -mu_k / denom^2.
    T d_mu[kMaxKeypoints], a[kMaxKeypoints], b[kMaxKeypoints], c[kMaxKeypoints];
    T d_max = T(0);
    for (int k = 0; k < K; ++k) {
      const T d_i = dkeypoints(i, 0, k, 2);
      d_mu[k] = d_i / denom;
      d_max -= d_i * (S[k] / T(HW)) / (denom * denom);
    }
    d_mu[arg_max] += d_max;
    // dx_k/dm_kp = (gx_p - x_k) / (S_k + eps), likewise y; dmu_k/dm_kp = 1/HW.
    for (int k = 0; k < K; ++k) {
      const T inv = T(1) / (S[k] + eps);
      a[k] = dkeypoints(i, 0, k, 0) * inv;
      b[k] = dkeypoints(i, 0, k, 1) * inv;
      c[k] = -(a[k] * keypoints(i, 0, k, 0) + b[k] * keypoints(i, 0, k, 1)) + d_mu[k] / T(HW);
    }
    for (int r = 0; r < H; ++r) {
      const T gy = T(gridCoordinate(r, H, 1.0, -1.0));
      for (int col = 0; col < W; ++col) {
        const T gx = T(gridCoordinate(col, W, -1.0, 1.0));
        T* d = &dmaps(i, r, col, 0);
        for (int k = 0; k < K; ++k) d[k] = a[k] * gx + b[k] * gy + c[k];
      }
    }
  }
}

template <class T>
void keypointsToGaussianMaps(const Tensor<T>& keypoints, int H, int W, double sigma, Tensor<T>& maps) {
  KINEGRAD_CHECK(keypoints.h() == 1 && keypoints.c() == 3, SizeError,
                 "keypointsToGaussianMaps: keypoints: expected shape [n, 1, K, 3], got ", keypoints.shape().str());
  KINEGRAD_CHECK(sigma > 0, ValueError, "keypointsToGaussianMaps: sigma must be positive, got ", sigma);
  const int K = keypoints.w();
  maps.resize(keypoints.n(), H, W, K);
  const GaussianKernel<T> kernel = GaussianKernel<T>::forGrid(sigma, W);
  for (int i = 0; i < keypoints.n(); ++i)
    for (int r = 0; r < H; ++r) {
      const T gy = T(gridCoordinate(r, H, 1.0, -1.0));
      for (int c = 0; c < W; ++c) {
        const T gx = T(gridCoordinate(c, W, -1.0, 1.0));
        for (int k = 0; k < K; ++k) {
          const T dx = gx - keypoints(i, 0, k, 0), dy = gy - keypoints(i, 0, k, 1);
          maps(i, r, c, k) = keypoints(i, 0, k, 2) * kernel(dx * dx + dy * dy);
        }
      }
    }
}

/// dL/dkeypoints from dL/dmaps (overwrites dkeypoints). With g = exp(-d^2/w):
/// dmap/dI = g, dmap/dx = I g 2 (gx - x) / w, dmap/dy = I g 2 (gy - y) / w (GaussianKernel::dLocation).
template <class T>
void keypointsToGaussianMapsBackward(const Tensor<T>& keypoints, double sigma, const Tensor<T>& dmaps,
                                     Tensor<T>& dkeypoints) {
  const int K = keypoints.w(), H = dmaps.h(), W = dmaps.w();
  KINEGRAD_CHECK(keypoints.h() == 1 && keypoints.c() == 3, SizeError,
                 "keypointsToGaussianMapsBackward: keypoints: expected shape [n, 1, K, 3], got ", keypoints.shape().str());
  KINEGRAD_CHECK(sigma > 0, ValueError, "keypointsToGaussianMapsBackward: sigma must be positive, got ", sigma);
  checkShape("keypointsToGaussianMapsBackward", "map gradient", dmaps.shape(), Shape{keypoints.n(), H, W, K});
  dkeypoints.resize(keypoints.shape());
  dkeypoints.setZero();
  const GaussianKernel<T> kernel = GaussianKernel<T>::forGrid(sigma, W);
  for (int i = 0; i < keypoints.n(); ++i)
    for (int r = 0; r < H; ++r) {
      const T gy = T(gridCoordinate(r, H, 1.0, -1.0));
      for (int c = 0; c < W; ++c) {
        const T gx = T(gridCoordinate(c, W, -1.0, 1.0));
        for (int k = 0; k < K; ++k) {
          const T dx = gx - keypoints(i, 0, k, 0), dy = gy - keypoints(i, 0, k, 1);
          const T g = kernel(dx * dx + dy * dy) * dmaps(i, r, c, k);
          const T s = keypoints(i, 0, k, 2);
          dkeypoints(i, 0, k, 0) += kernel.dLocation(s * g, dx);
          dkeypoints(i, 0, k, 1) += kernel.dLocation(s * g, dy);
          dkeypoints(i, 0, k, 2) += g;
        }
      }
    }
}

}  // namespace nn
}  // namespace kinegrad
