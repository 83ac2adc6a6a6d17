#pragma once
// Pieces shared by the paper's experiment programs (iiwa_pipeline, placing_table): detecting
// keypoints on recorded frames, the placing metrics, feedforward execution in the scene, the
// schema's prediction errors. Not a library header: example code.
//
// Only declarations here: the functions that instantiate the detector's network (detection.cpp),
// the planner's limits and the schema's projection (kinematics.cpp) are compiled once, in the
// kinegrad_example_support library, so that a program's own files stay small translation units
// (issue 14: no TU above 1.5 GB of compiler memory in any build).

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <vector>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad::perception {
class KeypointDetector;
struct DetectedKeypoint;
}  // namespace kinegrad::perception

namespace kinegrad_examples {

using namespace kinegrad;
using Clock = std::chrono::steady_clock;
inline double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

inline Eigen::Matrix3Xd toMatrix(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(points.size()));
  for (size_t k = 0; k < points.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = points[k];
  return m;
}

/// The paper's placing metric: RMSE over keypoints of the (u, v) distance, in pixels.
inline double pixelRmse(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  return std::sqrt((a.topRows(2) - b.topRows(2)).colwise().squaredNorm().mean());
}

/// The frames of sequences [first, end).
std::vector<const Sample*> framesOf(const Dataset& ds, int first_sequence, int end_sequence);

/// Detections as a schema sample: z = (u, v, depth); a keypoint without valid depth is marked missing.
schema::KeypointSample keypointSample(const Eigen::VectorXd& q, const std::vector<perception::DetectedKeypoint>& det);

/// Runs the detector on recorded frames (batches of 64), vision only.
schema::KeypointDataset detectFrames(perception::KeypointDetector& detector, const std::vector<const Sample*>& frames);

/// The keypoints detected on one image, vision only, as a 3 × K matrix (u, v, depth); a keypoint
/// without valid depth has NaN depth.
Eigen::Matrix3Xd detectKeypoints(perception::KeypointDetector& detector, const RgbImage& rgb, const DepthImage& depth,
                                 const Eigen::VectorXd& q);

/// The detector's number of keypoints.
int numKeypoints(const perception::KeypointDetector& detector);

/// The joint limits less `margin` (continuous joints: ±inf), as the planners use them.
void jointLimits(const Model<double>& model, double margin, Eigen::VectorXd& lo, Eigen::VectorXd& hi);

/// Feedforward execution with perfect joint tracking, clamped to the joint limits.
std::vector<Eigen::VectorXd> executeClamped(const Model<double>& model, const Eigen::VectorXd& q0,
                                            const Eigen::MatrixXd& actions);

/// |(u, v) − h_φ(θ)| in pixels for every visible keypoint of `frames`, sorted.
std::vector<double> predictionErrors(const Model<double>& model, const PinholeCamera& cam,
                                     const schema::VirtualLinks& links, const schema::KeypointDataset& frames);

/// The p-quantile of sorted values (NaN when empty).
double quantile(const std::vector<double>& sorted, double p);

/// Root mean square (0 when empty).
double rms(const std::vector<double>& v);

}  // namespace kinegrad_examples
