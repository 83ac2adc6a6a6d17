#pragma once
// The one Gaussian kernel of kinegrad's heat maps, in whatever frame the caller
// measures offsets in:
//
//   G(d) = exp(−|d|² / w),   d = p − c (sample point minus centre),  w = 2σ²,
//   ∂G/∂c_i = G · 2 d_i / w   (the derivative with respect to the centre).
//
// The two users differ only in the frame, and each maps to it explicitly:
//  - camera/heatmap.hpp: pixel frame, pixel (0, 0) centred at (0, 0), σ in pixels
//    (GaussianKernel<S>::fromSigma(σ_px)).
//  - nn/keypoint_ops.hpp: the video_structure grid, x, y ∈ [−1, 1] with y up, and
//    σ in map pixels taken as σ / W grid units (GaussianKernel<T>::forGrid(σ, W)).
// Derivative-first: dLocation(scale, d) = scale · 2 d / w, so a caller's chain-rule
// factor (e.g. intensity · dL/dmap) multiplies in the same order everywhere.

#include <cmath>

#include "kinegrad/errors.hpp"

namespace kinegrad {

template <class S>
struct GaussianKernel {
  S width;  ///< w = 2σ² in the caller's units

  /// σ in the caller's units (pixels for camera heat maps).
  static GaussianKernel fromSigma(double sigma) { return checked(sigma, 2.0 * sigma * sigma); }
  /// σ in map pixels on a W-wide [−1, 1] grid, as video_structure: w = 2 (σ / W)².
  static GaussianKernel forGrid(double sigma, int W) { return checked(sigma, 2.0 * (sigma / W) * (sigma / W)); }
  /// σ > 0 and finite is not enough: a σ of 1e-200 makes w underflow to 0 and the centre
  /// exp(−0/0) = NaN. w must be finite and at least 1e-30 (a normal number in float too).
  static GaussianKernel checked(double sigma, double w) {
    KINEGRAD_CHECK(std::isfinite(sigma) && sigma > 0 && std::isfinite(w) && w >= 1e-30, ValueError,
                   "Gaussian heat map: sigma = ", sigma, " gives the kernel width 2 sigma^2 = ", w,
                   " (grid units); expected a finite sigma > 0 whose width is at least 1e-30");
    return GaussianKernel{S(w)};
  }

  /// G for a squared offset |d|².
  S operator()(const S& d_squared) const {
    using std::exp;
    return exp(-d_squared / width);
  }
  /// scale · ∂G/∂c_i / G = scale · 2 d_i / w (pass scale = G·(chain factor) for the full derivative).
  S dLocation(const S& scale, const S& d) const { return scale * S(2) * d / width; }
};

}  // namespace kinegrad
