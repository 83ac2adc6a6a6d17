#pragma once
// A dataset for the virtual-link regression: pairs (θ_t, z_t) of a joint
// configuration and the K keypoints observed in the image at that
// configuration, z_t = 3×K (u, v, depth) with column k = keypoint k. A
// keypoint that was not detected is marked in `visible` (empty = all
// visible); its z entries are then ignored (they may be NaN).

#include <Eigen/Core>
#include <vector>

namespace kinegrad {
namespace schema {

struct KeypointSample {
  Eigen::VectorXd q;          ///< θ_t (model.nq())
  Eigen::Matrix3Xd z;         ///< (u [px], v [px], depth [m]) per keypoint
  std::vector<bool> visible;  ///< K flags, or empty: every keypoint observed

  bool isVisible(int k) const { return visible.empty() || visible.at(static_cast<size_t>(k)); }
};

using KeypointDataset = std::vector<KeypointSample>;

}  // namespace schema
}  // namespace kinegrad
