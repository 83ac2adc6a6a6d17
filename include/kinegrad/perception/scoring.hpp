#pragma once
// Scores of a keypoint detector on held-out frames (issue 10's goals), from
// plain data: detections, label images, end-effector poses and the camera.
//
//  * on_object: fraction of keypoints within 1 px (Chebyshev distance from the
//    keypoint to an object pixel's centre ≤ 1) of a pixel labelled `object_label`.
//  * rigid_rms_px: each keypoint k, back-projected with its depth and moved into
//    the end-effector frame, should be one fixed point φ_k of the object. φ_k is
//    the point minimising the reprojection error over the frames (Gauss-Newton
//    from the mean of the valid back-projections); rigid_rms_px is the RMS of
//    those reprojection errors over all keypoints and frames (pixels).
//  * distinct_m: the smallest distance between two fixed points (metres).
//  * centre_line_px: distance of each keypoint to the image segment of the
//    object's centre line (the paper's metric), mean and sd over keypoints × frames.

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace perception {

/// One held-out frame: the detections and its ground truth.
struct ScoringFrame {
  std::vector<DetectedKeypoint> keypoints;
  const LabelImage* labels = nullptr;        ///< may be null: the frame is left out of on_object
  RigidTransform<double> world_T_ee;         ///< from FK of the frame's joint angles
  std::array<Eigen::Vector2d, 2> centre_line_uv{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  bool has_centre_line = false;
};

struct ScoringOptions {
  int object_label = 2;          ///< the object's label value (docs/dataset_format.md)
  double on_object_radius = 1.0; ///< pixels
  int gauss_newton_iterations = 10;
};

struct DetectorScores {
  int frames = 0, keypoints = 0;
  double on_object = 0;        ///< fraction in [0, 1]
  double rigid_rms_px = 0;
  double distinct_m = 0;       ///< min pairwise distance of the fixed points (inf for K = 1)
  double centre_line_px = 0, centre_line_px_sd = 0;
  double valid_depth = 0;      ///< fraction of keypoints with a valid depth
  std::vector<Eigen::Vector3d> fixed_points_in_ee;  ///< φ_k
  std::vector<double> rigid_rms_px_per_keypoint;
};

/// Throws SizeError when frames disagree on K, ValueError for no frames.
inline DetectorScores scoreDetections(const std::vector<ScoringFrame>& frames, const PinholeCamera& camera,
                                      const ScoringOptions& options = {});

/// Scoring frames of `samples` of a data set (their labels, the end-effector pose from
/// the sample's ground truth and its centre line), with the detector's vision-only
/// detections (or with o_kin at the ground-truth end-effector when `with_kinematics`).
inline std::vector<ScoringFrame> detectOnSamples(KeypointDetector& detector, const Dataset& dataset,
                                                 const std::vector<int>& samples, bool with_kinematics = false);

// ---------------------------------------------------------------------------
// Implementation

namespace detail {

/// Distance from p to the segment [a, b].
inline double segmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double L2 = ab.squaredNorm();
  const double t = L2 > 0 ? std::min(1.0, std::max(0.0, (p - a).dot(ab) / L2)) : 0.0;
  return (a + t * ab - p).norm();
}

inline bool nearLabel(const LabelImage& labels, double u, double v, int label, double radius) {
  const int r = int(std::ceil(radius)) + 1;
  const int cx = int(std::lround(u)), cy = int(std::lround(v));
  for (int y = cy - r; y <= cy + r; ++y)
    for (int x = cx - r; x <= cx + r; ++x)
      if (labels.contains(x, y) && labels(x, y) == label && std::abs(x - u) <= radius && std::abs(y - v) <= radius)
        return true;
  return false;
}

}  // namespace detail

inline DetectorScores scoreDetections(const std::vector<ScoringFrame>& frames, const PinholeCamera& camera,
                                      const ScoringOptions& options) {
  KINEGRAD_CHECK(!frames.empty(), ValueError, "scoreDetections: no frames");
  const int K = int(frames.front().keypoints.size());
  KINEGRAD_CHECK(K > 0, SizeError, "scoreDetections: frame 0 has no keypoints");
  DetectorScores s;
  s.frames = int(frames.size());
  s.keypoints = K;
  int on = 0, labelled = 0, valid = 0, total = 0;
  double cl_sum = 0, cl_sq = 0;
  int cl_n = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const ScoringFrame& fr = frames[f];
    KINEGRAD_CHECK(int(fr.keypoints.size()) == K, SizeError, "scoreDetections: frame ", f, ": expected ", K,
                   " keypoints, got ", fr.keypoints.size());
    for (const DetectedKeypoint& k : fr.keypoints) {
      ++total;
      valid += k.valid ? 1 : 0;
      if (fr.labels) {
        ++labelled;
        on += detail::nearLabel(*fr.labels, k.u, k.v, options.object_label, options.on_object_radius) ? 1 : 0;
      }
      if (fr.has_centre_line) {
        const double d = detail::segmentDistance(Eigen::Vector2d(k.u, k.v), fr.centre_line_uv[0], fr.centre_line_uv[1]);
        cl_sum += d;
        cl_sq += d * d;
        ++cl_n;
      }
    }
  }
  s.on_object = labelled ? double(on) / labelled : std::numeric_limits<double>::quiet_NaN();
  s.valid_depth = double(valid) / total;
  s.centre_line_px = cl_n ? cl_sum / cl_n : std::numeric_limits<double>::quiet_NaN();
  s.centre_line_px_sd = cl_n > 1 ? std::sqrt(std::max(0.0, (cl_sq - cl_sum * cl_sum / cl_n) / (cl_n - 1))) : 0.0;

  // Rigid: per keypoint, the fixed point φ in the ee frame minimising Σ_f |π(world_T_ee_f φ) − (u, v)_f|².
  double sq_all = 0;
  int n_all = 0;
  for (int k = 0; k < K; ++k) {
    Eigen::Vector3d phi = Eigen::Vector3d::Zero();
    int nv = 0;
    for (const ScoringFrame& fr : frames) {
      const DetectedKeypoint& d = fr.keypoints[size_t(k)];
      if (!d.valid) continue;
      phi += fr.world_T_ee.inverse() * camera.unproject(d.u, d.v, d.depth);
      ++nv;
    }
    if (nv == 0) {
      // No depth anywhere: start on the end-effector, in front of the camera.
      phi.setZero();
    } else {
      phi /= nv;
    }
    for (int it = 0; it < options.gauss_newton_iterations; ++it) {
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (const ScoringFrame& fr : frames) {
        const DetectedKeypoint& d = fr.keypoints[size_t(k)];
        Eigen::Matrix3d J_uvd_p;
        const Projection<double> p = camera.project(Eigen::Vector3d(fr.world_T_ee * phi), &J_uvd_p);
        if (!p.in_front) continue;
        const Eigen::Matrix<double, 2, 3> J = J_uvd_p.topRows<2>() * fr.world_T_ee.R;
        const Eigen::Vector2d r(p.uvd.x() - d.u, p.uvd.y() - d.v);
        H += J.transpose() * J;
        g += J.transpose() * r;
      }
      H += 1e-9 * Eigen::Matrix3d::Identity();
      const Eigen::Vector3d step = H.ldlt().solve(g);
      if (!step.allFinite()) break;
      phi -= step;
      if (step.norm() < 1e-9) break;
    }
    double sq = 0;
    int n = 0;
    for (const ScoringFrame& fr : frames) {
      const DetectedKeypoint& d = fr.keypoints[size_t(k)];
      const Projection<double> p = camera.project(Eigen::Vector3d(fr.world_T_ee * phi));
      // A fixed point behind the camera in some frame cannot explain that frame: count it as the image diagonal.
      const double e2 = p.in_front ? (p.uvd.head<2>() - Eigen::Vector2d(d.u, d.v)).squaredNorm()
                                   : double(camera.width()) * camera.width() + double(camera.height()) * camera.height();
      sq += e2;
      ++n;
    }
    s.fixed_points_in_ee.push_back(phi);
    s.rigid_rms_px_per_keypoint.push_back(std::sqrt(sq / n));
    sq_all += sq;
    n_all += n;
  }
  s.rigid_rms_px = std::sqrt(sq_all / n_all);
  s.distinct_m = std::numeric_limits<double>::infinity();
  for (int a = 0; a < K; ++a)
    for (int b = a + 1; b < K; ++b)
      s.distinct_m = std::min(s.distinct_m, (s.fixed_points_in_ee[size_t(a)] - s.fixed_points_in_ee[size_t(b)]).norm());
  return s;
}

namespace detail {

using EndEffectorPixelOf = std::function<EndEffectorPixel(const Sample&)>;

/// Detects on the data set's samples `samples` (indices checked by the caller) in batches of 32 and
/// calls emit(sample, its detections) in order. With `ee_of` the detector gets the kinematic
/// feature map at the pixel it gives each sample; nullptr: vision alone.
template <class Emit>
inline void detectInChunks(KeypointDetector& detector, const Dataset& dataset, const std::vector<int>& samples,
                           const EndEffectorPixelOf* ee_of, Emit&& emit) {
  constexpr size_t chunk = 32;
  for (size_t b = 0; b < samples.size(); b += chunk) {
    const size_t e = std::min(samples.size(), b + chunk);
    std::vector<const RgbImage*> rgb;
    std::vector<const DepthImage*> depth;
    std::vector<EndEffectorPixel> ee;
    for (size_t j = b; j < e; ++j) {
      const Sample& s = dataset.samples[size_t(samples[j])];
      rgb.push_back(&s.rgb);
      depth.push_back(&s.depth);
      if (ee_of) ee.push_back((*ee_of)(s));
    }
    auto dets = detector.detectBatch(rgb, depth, ee_of ? &ee : nullptr);
    for (size_t j = b; j < e; ++j) emit(dataset.samples[size_t(samples[j])], std::move(dets[j - b]));
  }
}

}  // namespace detail

inline std::vector<ScoringFrame> detectOnSamples(KeypointDetector& detector, const Dataset& dataset,
                                                 const std::vector<int>& samples, bool with_kinematics) {
  for (const int i : samples) {
    KINEGRAD_CHECK(i >= 0 && i < int(dataset.samples.size()), LookupError, "detectOnSamples: sample ", i,
                   " out of range [0, ", dataset.samples.size(), ")");
    KINEGRAD_CHECK(dataset.samples[size_t(i)].has_ground_truth, ValueError, "detectOnSamples: sample ", i,
                   " has no ground truth");
  }
  const PinholeCamera camera = dataset.camera();
  const detail::EndEffectorPixelOf ee_pixel = [&camera](const Sample& s) {
    const Projection<double> p = camera.project(Eigen::Vector3d(s.ground_truth.world_T_ee.t));
    return EndEffectorPixel{p.uvd.x(), p.uvd.y(), p.uvd.z()};
  };
  std::vector<ScoringFrame> out;
  out.reserve(samples.size());
  detail::detectInChunks(detector, dataset, samples, with_kinematics ? &ee_pixel : nullptr,
                         [&](const Sample& s, std::vector<DetectedKeypoint> dets) {
                           ScoringFrame f;
                           f.keypoints = std::move(dets);
                           f.labels = s.labels.empty() ? nullptr : &s.labels;
                           f.world_T_ee = s.ground_truth.world_T_ee;
                           f.has_centre_line = dataset.has_object;
                           for (int e = 0; e < 2; ++e)
                             f.centre_line_uv[size_t(e)] = s.ground_truth.centre_line_uvd[size_t(e)].head<2>();
                           out.push_back(std::move(f));
                         });
  return out;
}

}  // namespace perception
}  // namespace kinegrad
