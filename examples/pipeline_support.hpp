#pragma once
// Pieces shared by the paper's experiment programs (iiwa_pipeline.cpp, placing_table.cpp):
// detecting keypoints on recorded frames, the placing metrics, feedforward execution in the
// scene, the schema's prediction errors. Not a library header: example code.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"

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
inline std::vector<const Sample*> framesOf(const Dataset& ds, int first_sequence, int end_sequence) {
  std::vector<const Sample*> f;
  for (const Sample& s : ds.samples)
    if (s.sequence >= first_sequence && s.sequence < end_sequence) f.push_back(&s);
  return f;
}

/// Detections as a schema sample: z = (u, v, depth); a keypoint without valid depth is marked missing.
inline schema::KeypointSample keypointSample(const Eigen::VectorXd& q,
                                             const std::vector<perception::DetectedKeypoint>& det) {
  schema::KeypointSample ks;
  ks.q = q;
  ks.z.resize(3, static_cast<Eigen::Index>(det.size()));
  ks.visible.assign(det.size(), true);
  for (size_t k = 0; k < det.size(); ++k) {
    ks.z.col(static_cast<Eigen::Index>(k)) << det[k].u, det[k].v, det[k].depth;
    if (!det[k].valid) ks.visible[k] = false;
  }
  return ks;
}

/// Runs the detector on recorded frames (batches of 64), vision only.
inline schema::KeypointDataset detectFrames(perception::KeypointDetector& detector,
                                            const std::vector<const Sample*>& frames) {
  schema::KeypointDataset out;
  for (size_t start = 0; start < frames.size(); start += 64) {
    std::vector<const RgbImage*> rgb;
    std::vector<const DepthImage*> depth;
    for (size_t i = start; i < std::min(frames.size(), start + 64); ++i) {
      rgb.push_back(&frames[i]->rgb);
      depth.push_back(&frames[i]->depth);
    }
    const auto det = detector.detectBatch(rgb, depth);
    for (size_t i = 0; i < det.size(); ++i) out.push_back(keypointSample(frames[start + i]->q, det[i]));
  }
  return out;
}

/// Feedforward execution with perfect joint tracking, clamped to the joint limits.
inline std::vector<Eigen::VectorXd> executeClamped(const Model<double>& model, const Eigen::VectorXd& q0,
                                                   const Eigen::MatrixXd& actions) {
  Eigen::VectorXd lo, hi;
  control::detail::limitsWithMargin(model, 0.0, lo, hi);
  return control::executeFeedforward(q0, actions, [&](const Eigen::VectorXd& q, const Eigen::VectorXd& u) {
    return Eigen::VectorXd((q + u).cwiseMax(lo).cwiseMin(hi));
  });
}

/// |(u, v) − h_φ(θ)| in pixels for every visible keypoint of `frames`, sorted.
inline std::vector<double> predictionErrors(const Model<double>& model, const PinholeCamera& cam,
                                            const schema::VirtualLinks& links, const schema::KeypointDataset& frames) {
  Data<double> data(model);
  const int parent = model.linkIndex(links.parent_link);
  std::vector<double> e;
  Matrix3X<double> h;
  for (const auto& f : frames) {
    schema::projectVirtualPoints(model, data, cam, parent, links.phi, f.q, h);
    for (int k = 0; k < links.size(); ++k)
      if (f.isVisible(k)) e.push_back((f.z.col(k).head<2>() - h.col(k).head<2>()).norm());
  }
  std::sort(e.begin(), e.end());
  return e;
}

inline double quantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  return sorted[static_cast<size_t>(std::min<double>(double(sorted.size() - 1), std::floor(p * double(sorted.size()))))];
}

inline double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / double(v.size()));
}

}  // namespace kinegrad_examples
