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
#include <utility>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/optim/first_order_method.hpp"
#include "kinegrad/optim/least_squares.hpp"
#include "kinegrad/optim/trust_region.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/regression_problem.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad {
namespace schema {

enum class RegressionMethod { LevenbergMarquardt, GaussNewton, GradientDescent, Adam };

struct RegressionOptions {
  std::string parent_link;          ///< link the points hang from; "" = the robot's one leaf link (a chain's
                                    ///< end-effector; a branched robot must name it: ValueError otherwise)
  RegressionMethod method = RegressionMethod::LevenbergMarquardt;
  bool use_depth = true;            ///< fit (u, v, depth); false: (u, v) only
  Eigen::Vector3d sigma{1.0, 1.0, 0.01};  ///< noise std. dev. per coordinate: px, px, m (residual weights 1/σ)
  optim::RobustLoss loss;           ///< per keypoint observation, on the σ-normalised residual
  /// Start (3×K); empty = all zeros (the parent link origin), or, when that puts a prediction at
  /// or behind the camera and depth is used, each point's median unprojected observation in the
  /// parent frame.
  Eigen::Matrix3Xd initial_phi;
  Eigen::Matrix3Xd true_phi;        ///< optional ground truth: mse_to_truth is recorded per step
  /// Flag observations with |W r| > threshold · s (σ units), s = max(1, robust scale of |W r|):
  /// s is the median of |W r| over its expected median under the σ (so a wrong σ scale or the
  /// smearing of gross errors by a non-robust fit does not flag everything). Use a robust loss
  /// for the fit when outliers are expected: the flags are then reliable.
  double outlier_threshold = 4.0;
  double rank_tolerance = 1e-10;    ///< point k is undetermined if λ_min/λ_max of its 3×3 information < tol
  /// LM/GN: solve the block-diagonal normal equations (K 3×3 blocks, no m×3K Jacobian;
  /// the same iterates as the dense solver). false: the generic dense optim::solveLeastSquares.
  bool block_normal_equations = true;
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
    // On noisy data the gradient left at the minimum is rounding (~1e-6), above any absolute
    // tolerance worth having: a cost that no longer changes relative to itself ends the fit.
    o.function_tolerance = 1e-12;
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

/// The solver's status, message and costs (½ Σ |W r|²), and the fit they describe.
struct RegressionResult : optim::SolverResult {
  VirtualLinks links;                 ///< φ with its covariance: ready for extendModel / saveVirtualLinks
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

/// Checks the dataset against the model and precomputes the problem: the parent pose
/// per sample (forward kinematics once, in double) and the visible observations.
inline RegressionProblem buildRegressionProblem(const Model<double>& model, const PinholeCamera& camera,
                                                const KeypointDataset& dataset, const RegressionOptions& options,
                                                int K, int parent, const char* fn) {
  RegressionProblem prob;
  prob.camera = &camera;
  prob.K = K;
  prob.rows_per_obs = options.use_depth ? 3 : 2;
  prob.w = options.sigma.cwiseInverse();
  Data<double> data(model);
  prob.world_T_parent.reserve(dataset.size());
  prob.obs.reserve(dataset.size() * static_cast<size_t>(K));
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

  return prob;
}

/// Fills the report at the final x: covariance, residuals and outlier flags when the
/// solver stopped at a point it could evaluate (`ne` holds it when `ne_at_x`), else NaN covariances.
inline void reportFit(const RegressionProblem& prob, const RegressionOptions& options, size_t num_samples,
                      const Eigen::VectorXd& x, RegressionProblem::Normal& ne, bool ne_at_x, RegressionResult& res) {
  const int K = prob.K;
  const int n = 3 * K;
  if (ne_at_x || prob.evaluateBlocks(x, options.loss, ne, true)) {
    const Eigen::VectorXd& r = ne.r;
    const double c = ne.cost;
    // A is block diagonal (φ_k only moves keypoint k): invert 3×3 blocks.
    res.covariance = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < K; ++k) {
      Eigen::LDLT<Eigen::Matrix3d> ldlt(ne.A[static_cast<size_t>(k)]);
      res.covariance.block<3, 3>(3 * k, 3 * k) =
          ldlt.info() == Eigen::Success ? Eigen::Matrix3d(ldlt.solve(Eigen::Matrix3d::Identity()))
                                        : Eigen::Matrix3d::Constant(std::numeric_limits<double>::infinity());
    }
    const int dof = res.num_residuals - n;
    res.reduced_chi_square = dof > 0 ? 2 * c / dof : std::numeric_limits<double>::quiet_NaN();
    res.scaled_covariance = res.covariance * res.reduced_chi_square;
    res.links.covariance = res.covariance;
    res.observations.reserve(prob.obs.size());
    double sq_px = 0;
    std::vector<bool> flagged(num_samples, false);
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
    norms.reserve(res.observations.size());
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
    // The solver stopped at a point it could not evaluate (reported in the status).
    res.covariance = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
    res.scaled_covariance = res.covariance;
  }
}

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
      options.parent_link.empty() ? model.link(defaultParentLink(model, fn)).name : options.parent_link;
  const int parent = model.linkIndex(parent_name);
  KINEGRAD_CHECK(options.sigma.allFinite() && (options.sigma.array() > 0).all(), ValueError, fn,
                 ": sigma must be finite and positive, got (", options.sigma.transpose(), ")");
  KINEGRAD_CHECK(options.initial_phi.size() == 0 || options.initial_phi.cols() == K, SizeError, fn,
                 ": initial_phi: expected 3x", K, ", got 3x", options.initial_phi.cols());
  KINEGRAD_CHECK(options.initial_phi.allFinite(), ValueError, fn, ": initial_phi is not finite");
  KINEGRAD_CHECK(options.true_phi.size() == 0 || options.true_phi.cols() == K, SizeError, fn,
                 ": true_phi: expected 3x", K, ", got 3x", options.true_phi.cols());
  KINEGRAD_CHECK(options.true_phi.allFinite(), ValueError, fn, ": true_phi is not finite");

  detail::RegressionProblem prob = detail::buildRegressionProblem(model, camera, dataset, options, K, parent, fn);
  Eigen::VectorXd x(3 * K);
  if (options.initial_phi.size()) {
    x = Eigen::Map<const Eigen::VectorXd>(options.initial_phi.data(), 3 * K);
  } else {
    x.setZero();
  }
  // Start: every prediction in front of the camera, and every point determined
  // (the rank check is on the unweighted JᵀJ blocks).
  const bool trivial_loss = options.loss.kind == optim::RobustLoss::Kind::Trivial;
  detail::RegressionProblem::Normal ne;
  bool start_ok = prob.evaluateBlocks(x, optim::RobustLoss::trivial(), ne, true);
  if (!start_ok && options.initial_phi.size() == 0 && options.use_depth) {
    // φ = 0 (the parent link's origin) is behind the camera in some frame, e.g. a camera close to
    // the hand. With depth, every observation is a point of the object: unproject it, move it into
    // the parent link's frame, and start each point at the median of its observations.
    Eigen::VectorXd from_depth(3 * K);
    for (int k = 0; k < K; ++k) {
      std::vector<double> c[3];
      for (const auto& o : prob.obs)
        if (o.keypoint == k) {
          const Eigen::Vector3d p = prob.world_T_parent[static_cast<size_t>(o.sample)].inverse() *
                                    camera.unproject(o.z[0], o.z[1], o.z[2]);
          for (int a = 0; a < 3; ++a) c[a].push_back(p[a]);
        }
      for (int a = 0; a < 3; ++a) {
        std::nth_element(c[a].begin(), c[a].begin() + c[a].size() / 2, c[a].end());
        from_depth[3 * k + a] = c[a][c[a].size() / 2];
      }
    }
    if (from_depth.allFinite() && prob.evaluateBlocks(from_depth, optim::RobustLoss::trivial(), ne, true)) {
      x = from_depth;
      start_ok = true;
    }
  }
  if (!start_ok) {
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
  for (int k = 0; k < K; ++k) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(ne.A[static_cast<size_t>(k)], Eigen::EigenvaluesOnly);
    const Eigen::Vector3d ev = es.eigenvalues();
    KINEGRAD_CHECK(ev[0] > options.rank_tolerance * ev[2] && ev[2] > 0, ValueError, fn, ": keypoint ", k,
                   " is not determined by the data (information eigenvalues ", ev.transpose(),
                   "): rank-deficient; add samples with different orientations of the parent link",
                   options.use_depth ? "" : " or use depth");
  }
  // From here on ne is loss-weighted; `ne_at_x` says whether it is the evaluation at x.
  bool ne_at_x = trivial_loss || prob.evaluateBlocks(x, options.loss, ne, true);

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
  detail::RegressionProblem::Normal ne_cost;
  auto cost = [&](const Eigen::VectorXd& at, Eigen::VectorXd* g) {
    if (!prob.evaluateBlocks(at, options.loss, ne_cost, g != nullptr)) return std::numeric_limits<double>::quiet_NaN();
    if (g) {
      g->resize(3 * K);
      for (int k = 0; k < K; ++k) g->segment<3>(3 * k) = ne_cost.g[static_cast<size_t>(k)];
    }
    return ne_cost.cost;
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
      if (options.block_normal_equations) {
        detail::BlockNormalEquations system(prob, o.loss, ne, ne_at_x);
        ne_at_x = optim::minimizeTrustRegion(system, x, o, res);
      } else {
        static_cast<optim::SolverResult&>(res) = optim::solveLeastSquares(residuals, x, o);
        ne_at_x = false;
      }
      break;
    }
    case RegressionMethod::GradientDescent:
    case RegressionMethod::Adam: {
      optim::FirstOrderMethodOptions fo;
      fo.method = options.method == RegressionMethod::Adam ? optim::FirstOrderMethod::Adam
                                                           : optim::FirstOrderMethod::GradientDescent;
      fo.gradient_descent = options.gradient_descent;
      fo.adam = options.adam;
      optim::GradientDescentOptions& o = fo.gradient_descent;
      if (fo.method == optim::FirstOrderMethod::GradientDescent && o.step_size <= 0) {
        double lmax = 0;
        for (int k = 0; k < K; ++k)
          lmax = std::max(lmax, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(ne.A[static_cast<size_t>(k)],
                                                                               Eigen::EigenvaluesOnly)
                                    .eigenvalues()[2]);
        o.step_size = 1.0 / lmax;
      }
      user_cb = fo.selected().callback;
      fo.selected().callback = [&](const optim::IterationInfo& info) {
        record(*info.x);
        return user_cb ? user_cb(info) : true;
      };
      static_cast<optim::SolverResult&>(res) = optim::minimizeFirstOrder(cost, x, fo);
      ne_at_x = false;
      break;
    }
  }

  // Report: covariance, residuals, outliers at the final φ.
  res.links.parent_link = parent_name;
  res.links.phi = Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, K);
  res.num_residuals = prob.numResiduals();
  detail::reportFit(prob, options, dataset.size(), x, ne, ne_at_x, res);
  return res;
}

}  // namespace schema
}  // namespace kinegrad
