// iiwa_pipeline: keypoints from the detector or from the ground truth plus noise (see stages.hpp).

#include <cmath>
#include <limits>

#include "iiwa_pipeline/stages.hpp"
#include "kinegrad/perception/detector.hpp"

namespace kinegrad_examples::pipeline {

schema::KeypointDataset KeypointSource::observe(const std::vector<const Sample*>& frames, double bad_fraction,
                                                double miss_fraction) {
  if (detector_) return detectFrames(*detector_, frames);
  schema::KeypointDataset out;
  for (const Sample* s : frames) {
    schema::KeypointSample ks;
    ks.q = s->q;
    ks.z = toMatrix(s->ground_truth.keypoints_uvd);
    const int K = static_cast<int>(ks.z.cols());
    for (int k = 0; k < K; ++k)
      ks.z.col(k) += Eigen::Vector3d(kSigmaPx * rng_.normal(), kSigmaPx * rng_.normal(), kSigmaDepth * rng_.normal());
    const double r = rng_.uniform();
    const int k = static_cast<int>(rng_.uniform(0.0, double(K) - 1e-9));
    if (r < bad_fraction) {
      // A gross error: half the time two keypoints are confused, otherwise one lands 6–15 px away.
      if (rng_.uniform() < 0.5) {
        ks.z.col(k).head<2>() = ks.z.col((k + 1) % K).head<2>();
      } else {
        const double a = rng_.uniform(0.0, 2.0 * kPi), d = rng_.uniform(6.0, 15.0);
        ks.z(0, k) += d * std::cos(a);
        ks.z(1, k) += d * std::sin(a);
      }
    } else if (r < bad_fraction + miss_fraction) {
      ks.visible.assign(static_cast<size_t>(K), true);
      ks.visible[static_cast<size_t>(k)] = false;
      ks.z.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    out.push_back(std::move(ks));
  }
  return out;
}

Eigen::Matrix3Xd KeypointSource::keypointsOf(const scene::RenderResult& r, const Eigen::VectorXd& q) {
  if (!detector_) return toMatrix(r.ground_truth.keypoints_uvd);
  return detectKeypoints(*detector_, r.rgb, r.depth, q);
}

}  // namespace kinegrad_examples::pipeline
