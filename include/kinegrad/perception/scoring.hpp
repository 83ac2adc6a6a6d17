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
#include <array>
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
inline std::vector<ScoringFrame> detectOnSamples(KeypointDetector& detector, const scene::Dataset& dataset,
                                                 const std::vector<int>& samples, bool with_kinematics = false);

}  // namespace perception
}  // namespace kinegrad
