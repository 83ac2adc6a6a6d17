// support/pipeline_support.hpp, the detector half: keypoints from images (see the header).

#include "pipeline_support.hpp"

#include <algorithm>

#include "kinegrad/perception/detector.hpp"

namespace kinegrad_examples {

std::vector<const Sample*> framesOf(const Dataset& ds, int first_sequence, int end_sequence) {
  std::vector<const Sample*> f;
  for (const Sample& s : ds.samples)
    if (s.sequence >= first_sequence && s.sequence < end_sequence) f.push_back(&s);
  return f;
}

schema::KeypointSample keypointSample(const Eigen::VectorXd& q, const std::vector<perception::DetectedKeypoint>& det) {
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

schema::KeypointDataset detectFrames(perception::KeypointDetector& detector, const std::vector<const Sample*>& frames) {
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

Eigen::Matrix3Xd detectKeypoints(perception::KeypointDetector& detector, const RgbImage& rgb, const DepthImage& depth,
                                 const Eigen::VectorXd& q) {
  return keypointSample(q, detector.detect(rgb, depth)).z;
}

int numKeypoints(const perception::KeypointDetector& detector) { return detector.numKeypoints(); }

}  // namespace kinegrad_examples
