#pragma once
// Gaussian heat maps of pixel locations: the paper's kinematic feature maps.
//
//   H(u_px, v_px) = exp(−((u_px − u)² + (v_px − v)²) / (2σ²))   (GaussianKernel, gaussian_kernel.hpp)
//
// evaluated at pixel centres (u_px = column, v_px = row; the same pixel
// convention as PinholeCamera: pixel (0, 0) is centred at (0, 0)). Images are
// row-major height×width Eigen matrices, H(row, col). The optional
// derivatives with respect to the location are
//   ∂H/∂u = H · (u_px − u) / σ²,  ∂H/∂v = H · (v_px − v) / σ².
// The map is separable, H = g_v g_uᵀ, so rendering costs width + height
// exponentials and one outer product.

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "kinegrad/camera/gaussian_kernel.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/scalar.hpp"

namespace kinegrad {

/// A height×width heat map (an Eigen matrix, so it can carry dual numbers), row-major:
/// map(row, col) = map(v, u). Pixel images are kinegrad::Image (data/image.hpp).
template <class S>
using HeatMap = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <class S>
using Vector2 = Eigen::Matrix<S, 2, 1>;
template <class S>
using Matrix2X = Eigen::Matrix<S, 2, Eigen::Dynamic>;

namespace detail {

inline void checkHeatmapArguments(double sigma, int width, int height, const char* fn) {
  KINEGRAD_CHECK(std::isfinite(sigma) && sigma > 0, ValueError, fn, ": sigma must be finite and positive, got ",
                 sigma);
  KINEGRAD_CHECK(width > 0 && height > 0, SizeError, fn, ": image size must be positive, got ", width, "x", height);
}

}  // namespace detail

/// Renders the Gaussian heat map of the location uv = (u, v) (pixels) into
/// `out` (resized to height×width). Optionally writes ∂out/∂u and ∂out/∂v.
/// Throws ValueError for a non-finite uv or sigma ≤ 0, SizeError for an empty image.
template <class S>
void renderGaussianHeatmap(const Vector2<S>& uv, double sigma, int width, int height, HeatMap<S>& out,
                           HeatMap<S>* d_out_du = nullptr, HeatMap<S>* d_out_dv = nullptr) {
  detail::checkHeatmapArguments(sigma, width, height, "renderGaussianHeatmap");
  KINEGRAD_CHECK(std::isfinite(value(uv.x())) && std::isfinite(value(uv.y())), ValueError,
                 "renderGaussianHeatmap: location is not finite: (", value(uv.x()), ", ", value(uv.y()), ")");
  const GaussianKernel<S> kernel = GaussianKernel<S>::fromSigma(sigma);
  // Separable: G(d_u, d_v) = G(d_u) G(d_v), and ∂H/∂u = H · 2 (u_px − u) / w.
  Eigen::Matrix<S, 1, Eigen::Dynamic> gu(width), du(width);
  Eigen::Matrix<S, Eigen::Dynamic, 1> gv(height), dv(height);
  for (int c = 0; c < width; ++c) {
    const S d = S(double(c)) - uv.x();
    gu[c] = kernel(d * d);
    du[c] = kernel.dLocation(S(1), d);
  }
  for (int r = 0; r < height; ++r) {
    const S d = S(double(r)) - uv.y();
    gv[r] = kernel(d * d);
    dv[r] = kernel.dLocation(S(1), d);
  }
  out.resize(height, width);
  out.noalias() = gv * gu;
  if (d_out_du) {
    d_out_du->resize(height, width);
    d_out_du->noalias() = gv * gu.cwiseProduct(du);
  }
  if (d_out_dv) {
    d_out_dv->resize(height, width);
    d_out_dv->noalias() = gv.cwiseProduct(dv) * gu;
  }
}

/// One heat map per column of `uvs` (2×K pixel locations): out[k] is the map
/// of keypoint k; derivative images likewise, when requested.
template <class S>
void renderGaussianHeatmaps(const Matrix2X<S>& uvs, double sigma, int width, int height, std::vector<HeatMap<S>>& out,
                            std::vector<HeatMap<S>>* d_out_du = nullptr, std::vector<HeatMap<S>>* d_out_dv = nullptr) {
  detail::checkHeatmapArguments(sigma, width, height, "renderGaussianHeatmaps");
  const size_t K = static_cast<size_t>(uvs.cols());
  out.resize(K);
  if (d_out_du) d_out_du->resize(K);
  if (d_out_dv) d_out_dv->resize(K);
  for (size_t k = 0; k < K; ++k) {
    const Vector2<S> uv = uvs.col(static_cast<Eigen::Index>(k));
    renderGaussianHeatmap(uv, sigma, width, height, out[k], d_out_du ? &(*d_out_du)[k] : nullptr,
                          d_out_dv ? &(*d_out_dv)[k] : nullptr);
  }
}

}  // namespace kinegrad
