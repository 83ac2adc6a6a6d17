#pragma once
// Virtual-link regression (the paper's phase 2, "extended body schema"):
// learn the K translations φ (3×K) on a parent link from observed keypoints,
//
//   min_φ ½ Σ_t Σ_k visible_tk · |W (h_φ(θ_t)_k − z_tk)|²,   W = diag(1/σ_u, 1/σ_v, 1/σ_d),
//
// by Levenberg-Marquardt / Gauss-Newton, or by gradient descent / Adam as in
// the paper. For fixed θ the world point is affine in φ, so the Jacobian is
// exact and cheap: J_z_φk = J_proj(p) · world_R_parent(θ_t), with forward
// kinematics run once per sample in double. (test_schema checks it against the
// dual-number Jacobian and finite differences.)
//
// Beyond the paper:
//  - the covariance of φ from the normal equations at the solution,
//    Σ = (JᵀWᵀWJ)⁻¹ with the given σ (σ are then the noise standard
//    deviations), and the same scaled by the reduced chi-square when the σ are
//    only relative weights;
//  - a per-observation residual report that flags outliers (bad detections):
//    normalised residual |W r| above `outlier_threshold`;
//  - a robust loss (Huber, Cauchy) per keypoint observation.
// Bad input (empty dataset, size mismatches, NaN keypoints, keypoints at or
// behind the camera, too few observations to determine a point) throws a
// SizeError/ValueError that says what is wrong; solver non-convergence is a
// status in the result.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/optim/adam.hpp"
#include "kinegrad/optim/gradient_descent.hpp"
#include "kinegrad/optim/least_squares.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad {
namespace schema {

enum class RegressionMethod { LevenbergMarquardt, GaussNewton, GradientDescent, Adam };

struct RegressionOptions {
  std::string parent_link;          ///< link the points hang from; "" = the last link (the end-effector)
  RegressionMethod method = RegressionMethod::LevenbergMarquardt;
  bool use_depth = true;            ///< fit (u, v, depth); false: (u, v) only
  Eigen::Vector3d sigma{1.0, 1.0, 0.01};  ///< noise std. dev. per coordinate: px, px, m (residual weights 1/σ)
  optim::RobustLoss loss;           ///< per keypoint observation, on the σ-normalised residual
  Eigen::Matrix3Xd initial_phi;     ///< start (3×K); empty = all zeros (the parent link origin)
  Eigen::Matrix3Xd true_phi;        ///< optional ground truth: mse_to_truth is recorded per step
  /// Flag observations with |W r| > threshold · s (σ units), s = max(1, robust scale of |W r|):
  /// s is the median of |W r| over its expected median under the σ (so a wrong σ scale or the
  /// smearing of gross errors by a non-robust fit does not flag everything). Use a robust loss
  /// for the fit when outliers are expected: the flags are then reliable.
  double outlier_threshold = 4.0;
  double rank_tolerance = 1e-10;    ///< point k is undetermined if λ_min/λ_max of its 3×3 information < tol
  /// Solver settings. For LM/GN the loss and block size are set from the fields above.
  /// GD: step_size <= 0 selects α = 1/λ_max(JᵀJ) at the start (the Lipschitz step); with
  /// line_search (the default) it is the first trial step.
  optim::LeastSquaresOptions least_squares;
  optim::GradientDescentOptions gradient_descent = defaultGradientDescent();
  optim::AdamOptions adam = defaultAdam();

  static optim::GradientDescentOptions defaultGradientDescent() {
    optim::GradientDescentOptions o;
    o.step_size = 0;  // automatic: 1/λ_max at the start
    // The curvature grows as points approach the camera, so a fixed 1/λ_max step
    // can diverge on some datasets; the Armijo backtracking (first trial = the
    // last accepted step · 2) keeps the paper's plain descent direction safe.
    o.line_search = true;
    o.max_iterations = 2000;
    o.gradient_tolerance = 1e-9;
    return o;
  }
  static optim::AdamOptions defaultAdam() {
    optim::AdamOptions o;
    o.learning_rate = 0.01;  // metres per step, early on
    o.max_iterations = 3000;
    o.gradient_tolerance = 1e-9;
    o.keep_best = true;
    return o;
  }
};

/// One (sample, keypoint) observation after the fit.
struct ObservationResidual {
  int sample = 0;
  int keypoint = 0;
  Eigen::Vector3d residual = Eigen::Vector3d::Zero();  ///< h_φ(θ) − z (depth 0 when not fitted)
  double pixel_error = 0;                              ///< |(du, dv)| in pixels
  double normalised = 0;                               ///< |W r| (σ units)
  bool outlier = false;                                ///< normalised > outlier_threshold
};

struct RegressionResult {
  VirtualLinks links;                 ///< φ with its covariance: ready for extendModel / saveVirtualLinks
  optim::Summary summary;             ///< the solver's status and costs (½ Σ |W r|²)
  Eigen::MatrixXd covariance;         ///< 3K×3K, Σ = (JᵀWᵀWJ)⁻¹ taking σ as the noise (= links.covariance)
  Eigen::MatrixXd scaled_covariance;  ///< Σ · reduced_chi_square (σ taken as relative weights only)
  double reduced_chi_square = std::numeric_limits<double>::quiet_NaN();  ///< 2·cost / (m − 3K)
  int num_residuals = 0;              ///< m
  double rms_pixel_error = 0;         ///< over the visible observations
  std::vector<ObservationResidual> observations;  ///< every visible observation
  std::vector<int> outlier_samples;   ///< samples with at least one flagged observation
  std::vector<double> mse_to_truth;   ///< per accepted step (incl. the start), mean over 3K coords of (φ − φ̄)²
};

namespace detail {

/// Precomputed problem: per sample the parent pose (double) and the observations.
struct RegressionProblem {
  const PinholeCamera* camera = nullptr;
  std::vector<RigidTransform<double>> world_T_parent;
  struct Obs {
    int sample, keypoint;
    Eigen::Vector3d z;
  };
  std::vector<Obs> obs;
  int K = 0, rows_per_obs = 3;
  Eigen::Vector3d w = Eigen::Vector3d::Ones();

  int numResiduals() const { return static_cast<int>(obs.size()) * rows_per_obs; }

  /// r (m) and J (m × 3K) at x = vec(φ). False when a point is not in front of the camera.
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) const {
    const int m = numResiduals();
    r.resize(m);
    if (J) J->setZero(m, 3 * K);
    Eigen::Matrix3d J_uvd_p;
    bool ok = true;
    for (size_t i = 0; i < obs.size(); ++i) {
      const Obs& o = obs[i];
      const RigidTransform<double>& T = world_T_parent[static_cast<size_t>(o.sample)];
      const Eigen::Vector3d p = T.R * x.segment<3>(3 * o.keypoint) + T.t;
      const Projection<double> pr = camera->project<double>(p, J ? &J_uvd_p : nullptr);
      ok = ok && pr.in_front;
      const int row = static_cast<int>(i) * rows_per_obs;
      const Eigen::Vector3d e = (pr.uvd - o.z).cwiseProduct(w);
      r.segment(row, rows_per_obs) = e.head(rows_per_obs);
      if (J)
        J->block(row, 3 * o.keypoint, rows_per_obs, 3).noalias() =
            (w.asDiagonal() * J_uvd_p * T.R).topRows(rows_per_obs);
    }
    return ok;
  }
};

}  // namespace detail

/// Fits K = dataset[0].z.cols() virtual points on options.parent_link. See the file comment.
inline RegressionResult fitVirtualLinks(const Model<double>& model, const PinholeCamera& camera,
                                        const KeypointDataset& dataset, const RegressionOptions& options = {}) {
  const char* fn = "fitVirtualLinks";
  KINEGRAD_CHECK(!dataset.empty(), SizeError, fn, ": the dataset is empty (expected at least 1 sample, got 0)");
  const int K = static_cast<int>(dataset[0].z.cols());
  KINEGRAD_CHECK(K > 0, SizeError, fn, ": sample 0 has no keypoints (z: expected 3xK with K >= 1, got 3x0)");
  KINEGRAD_CHECK(model.numLinks() > 0, ValueError, fn, ": the model has no links");
  const std::string parent_name =
      options.parent_link.empty() ? model.links().back().name : options.parent_link;
  const int parent = model.linkIndex(parent_name);
  KINEGRAD_CHECK(options.sigma.allFinite() && (options.sigma.array() > 0).all(), ValueError, fn,
                 ": sigma must be finite and positive, got (", options.sigma.transpose(), ")");
  KINEGRAD_CHECK(options.initial_phi.size() == 0 || options.initial_phi.cols() == K, SizeError, fn,
                 ": initial_phi: expected 3x", K, ", got 3x", options.initial_phi.cols());
  KINEGRAD_CHECK(options.initial_phi.allFinite(), ValueError, fn, ": initial_phi is not finite");
  KINEGRAD_CHECK(options.true_phi.size() == 0 || options.true_phi.cols() == K, SizeError, fn,
                 ": true_phi: expected 3x", K, ", got 3x", options.true_phi.cols());

  detail::RegressionProblem prob;
  prob.camera = &camera;
  prob.K = K;
  prob.rows_per_obs = options.use_depth ? 3 : 2;
  prob.w = options.sigma.cwiseInverse();
  Data<double> data(model);
  std::vector<int> count(static_cast<size_t>(K), 0);
  for (size_t t = 0; t < dataset.size(); ++t) {
    const KeypointSample& s = dataset[t];
    KINEGRAD_CHECK(s.q.size() == model.nq(), SizeError, fn, ": sample ", t, ": q: expected ", model.nq(),
                   " coordinates, got ", s.q.size());
    KINEGRAD_CHECK(s.q.allFinite(), ValueError, fn, ": sample ", t, ": q is not finite");
    KINEGRAD_CHECK(s.z.cols() == K, SizeError, fn, ": sample ", t, ": z: expected 3x", K, " keypoints, got 3x",
                   s.z.cols());
    KINEGRAD_CHECK(s.visible.empty() || static_cast<int>(s.visible.size()) == K, SizeError, fn, ": sample ", t,
                   ": visible: expected ", K, " flags (or none), got ", s.visible.size());
    forwardKinematics(model, data, s.q);
    prob.world_T_parent.push_back(data.world_T_link[static_cast<size_t>(parent)]);
    for (int k = 0; k < K; ++k) {
      if (!s.isVisible(k)) continue;
      const Eigen::Vector3d z = s.z.col(k);
      KINEGRAD_CHECK(std::isfinite(z[0]) && std::isfinite(z[1]) && (!options.use_depth || std::isfinite(z[2])),
                     ValueError, fn, ": sample ", t, ", keypoint ", k, ": observation (", z.transpose(),
                     ") is not finite; mark missing detections in `visible` instead");
      KINEGRAD_CHECK(!options.use_depth || z[2] > PinholeCamera::kMinDepth, ValueError, fn, ": sample ", t,
                     ", keypoint ", k, ": observed depth ", z[2], " is at or behind the camera");
      prob.obs.push_back({static_cast<int>(t), k, z});
      ++count[static_cast<size_t>(k)];
    }
  }
  for (int k = 0; k < K; ++k)
    KINEGRAD_CHECK(count[static_cast<size_t>(k)] * prob.rows_per_obs >= 3, ValueError, fn, ": keypoint ", k,
                   " is observed ", count[static_cast<size_t>(k)], " time(s), which gives ",
                   count[static_cast<size_t>(k)] * prob.rows_per_obs,
                   " equations for its 3 unknowns: too few samples to determine it");

  Eigen::VectorXd x(3 * K);
  if (options.initial_phi.size()) {
    x = Eigen::Map<const Eigen::VectorXd>(options.initial_phi.data(), 3 * K);
  } else {
    x.setZero();
  }
  // Start: every prediction in front of the camera, and every point determined.
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  if (!prob.evaluate(x, r, &J)) {
    int behind = 0;
    for (size_t i = 0; i < prob.obs.size(); ++i) {
      const auto& o = prob.obs[i];
      const Eigen::Vector3d p = prob.world_T_parent[o.sample] * x.segment<3>(3 * o.keypoint);
      behind += camera.project<double>(p).in_front ? 0 : 1;
    }
    KINEGRAD_THROW(ValueError, fn, ": at the initial phi, ", behind, " of ", prob.obs.size(),
                   " predicted keypoints are at or behind the camera",
                   behind == static_cast<int>(prob.obs.size()) ? " (all of them: is the camera looking at the robot?)"
                                                               : "; give an initial_phi in front of the camera");
  }
  {
    const Eigen::MatrixXd A = J.transpose() * J;
    for (int k = 0; k < K; ++k) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A.block<3, 3>(3 * k, 3 * k));
      const Eigen::Vector3d ev = es.eigenvalues();
      KINEGRAD_CHECK(ev[0] > options.rank_tolerance * ev[2] && ev[2] > 0, ValueError, fn, ": keypoint ", k,
                     " is not determined by the data (information eigenvalues ", ev.transpose(),
                     "): rank-deficient; add samples with different orientations of the parent link",
                     options.use_depth ? "" : " or use depth");
    }
  }

  RegressionResult res;
  auto record = [&](const Eigen::VectorXd& at) {
    if (options.true_phi.size())
      res.mse_to_truth.push_back(
          (at - Eigen::Map<const Eigen::VectorXd>(options.true_phi.data(), 3 * K)).squaredNorm() / (3.0 * K));
  };
  auto residuals = [&](const Eigen::VectorXd& at, Eigen::VectorXd& rr, Eigen::MatrixXd* JJ) {
    return prob.evaluate(at, rr, JJ);
  };
  // ½ Σ ρ(|W r|²) and its gradient Σ ρ' Jᵀ r, for the first-order methods.
  auto cost = [&](const Eigen::VectorXd& at, Eigen::VectorXd* g) {
    Eigen::VectorXd rr;
    Eigen::MatrixXd JJ;
    if (!prob.evaluate(at, rr, g ? &JJ : nullptr)) return std::numeric_limits<double>::quiet_NaN();
    const double c = optim::detail::robustCost(options.loss, prob.rows_per_obs, rr, g ? &JJ : nullptr, true);
    if (g) *g = JJ.transpose() * rr;
    return c;
  };
  optim::IterationCallback user_cb;
  switch (options.method) {
    case RegressionMethod::LevenbergMarquardt:
    case RegressionMethod::GaussNewton: {
      optim::LeastSquaresOptions o = options.least_squares;
      o.method = options.method == RegressionMethod::GaussNewton ? optim::LeastSquaresMethod::GaussNewton
                                                                 : optim::LeastSquaresMethod::LevenbergMarquardt;
      o.loss = options.loss;
      o.residual_block_size = prob.rows_per_obs;
      user_cb = o.callback;
      o.callback = [&](const optim::IterationInfo& info) {
        record(*info.x);
        return user_cb ? user_cb(info) : true;
      };
      res.summary = optim::solveLeastSquares(residuals, x, o).summary;
      break;
    }
    case RegressionMethod::GradientDescent: {
      optim::GradientDescentOptions o = options.gradient_descent;
      if (o.step_size <= 0) {
        Eigen::VectorXd rw = r;
        Eigen::MatrixXd Jw = J;
        optim::detail::robustCost(options.loss, prob.rows_per_obs, rw, &Jw, true);
        const Eigen::MatrixXd A = Jw.transpose() * Jw;
        double lmax = 0;
        for (int k = 0; k < K; ++k)
          lmax = std::max(lmax, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A.block<3, 3>(3 * k, 3 * k),
                                                                               Eigen::EigenvaluesOnly)
                                    .eigenvalues()[2]);
        o.step_size = 1.0 / lmax;
      }
      user_cb = o.callback;
      o.callback = [&](const optim::IterationInfo& info) {
        record(*info.x);
        return user_cb ? user_cb(info) : true;
      };
      res.summary = optim::gradientDescent(cost, x, o);
      break;
    }
    case RegressionMethod::Adam: {
      optim::AdamOptions o = options.adam;
      user_cb = o.callback;
      o.callback = [&](const optim::IterationInfo& info) {
        record(*info.x);
        return user_cb ? user_cb(info) : true;
      };
      res.summary = optim::adam(cost, x, o);
      break;
    }
  }

  // Report: covariance, residuals, outliers at the final φ.
  res.links.parent_link = parent_name;
  res.links.phi = Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, K);
  res.num_residuals = prob.numResiduals();
  const int n = 3 * K;
  if (prob.evaluate(x, r, &J)) {
    Eigen::VectorXd rw = r;
    Eigen::MatrixXd Jw = J;
    const double c = optim::detail::robustCost(options.loss, prob.rows_per_obs, rw, &Jw, true);
    const Eigen::MatrixXd A = Jw.transpose() * Jw;
    // A is block diagonal (φ_k only moves keypoint k): invert 3×3 blocks.
    res.covariance = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < K; ++k) {
      Eigen::LDLT<Eigen::Matrix3d> ldlt(A.block<3, 3>(3 * k, 3 * k));
      res.covariance.block<3, 3>(3 * k, 3 * k) =
          ldlt.info() == Eigen::Success ? Eigen::Matrix3d(ldlt.solve(Eigen::Matrix3d::Identity()))
                                        : Eigen::Matrix3d::Constant(std::numeric_limits<double>::infinity());
    }
    const int dof = res.num_residuals - n;
    res.reduced_chi_square = dof > 0 ? 2 * c / dof : std::numeric_limits<double>::quiet_NaN();
    res.scaled_covariance = res.covariance * res.reduced_chi_square;
    res.links.covariance = res.covariance;
    double sq_px = 0;
    std::vector<bool> flagged(dataset.size(), false);
    for (size_t i = 0; i < prob.obs.size(); ++i) {
      const auto& o = prob.obs[i];
      ObservationResidual orr;
      orr.sample = o.sample;
      orr.keypoint = o.keypoint;
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e.head(prob.rows_per_obs) = r.segment(static_cast<Eigen::Index>(i) * prob.rows_per_obs, prob.rows_per_obs);
      orr.normalised = e.norm();
      orr.residual = e.cwiseQuotient(prob.w);
      orr.pixel_error = orr.residual.head<2>().norm();
      sq_px += orr.pixel_error * orr.pixel_error;
      res.observations.push_back(orr);
    }
    // Robust scale: median |W r| relative to the median of a chi distribution with 2 or 3 dof.
    std::vector<double> norms;
    for (const auto& orr : res.observations) norms.push_back(orr.normalised);
    double scale = 1;
    if (!norms.empty()) {
      std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
      const double expected_median = prob.rows_per_obs == 3 ? std::sqrt(2.3660) : std::sqrt(1.3863);
      scale = std::max(1.0, norms[norms.size() / 2] / expected_median);
    }
    for (auto& orr : res.observations) {
      orr.outlier = orr.normalised > options.outlier_threshold * scale;
      if (orr.outlier) flagged[static_cast<size_t>(orr.sample)] = true;
    }
    res.rms_pixel_error = prob.obs.empty() ? 0 : std::sqrt(sq_px / prob.obs.size());
    for (size_t t = 0; t < flagged.size(); ++t)
      if (flagged[t]) res.outlier_samples.push_back(static_cast<int>(t));
  } else {
    // The solver stopped at a point it could not evaluate (reported in summary).
    res.covariance = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
    res.scaled_covariance = res.covariance;
  }
  return res;
}

}  // namespace schema
}  // namespace kinegrad
