// tests/support/small_detector.hpp's detector.

#include "support/small_detector.hpp"

#include <utility>

#include "kinegrad/perception/detector.hpp"

namespace kgtest {

SmallDetector::SmallDetector(const kinegrad::Dataset& train, const kinegrad::Model<double>& robot, int image_size,
                             std::uint64_t seed) {
  using namespace kinegrad;
  perception::TrainDetectorOptions o;
  o.network.image_size = image_size;
  o.network.feature_map_size = image_size / 4;
  o.network.initial_filters = 4;
  o.network.layers_per_scale = 0;
  o.network.num_keypoints = 3;
  o.multimodal = true;
  o.steps = 300;
  o.batch_size = 4;
  o.learning_rate = 3e-3;
  o.sparsity_weight = 0.002;
  o.kinematic_weight = 2.0;
  o.seed = seed;
  perception::TrainDetectorResult tr = perception::trainDetector(train, o, &robot);
  detector_ = std::make_unique<perception::KeypointDetector>(std::move(tr.detector));
}

SmallDetector::~SmallDetector() = default;

kinegrad::schema::KeypointDataset SmallDetector::detect(const std::vector<kinegrad::Sample>& frames) {
  using namespace kinegrad;
  schema::KeypointDataset out;
  for (const Sample& s : frames) {
    const auto kp = detector_->detect(s.rgb, s.depth);
    schema::KeypointSample k;
    k.q = s.q;
    k.z.resize(3, static_cast<Eigen::Index>(kp.size()));
    k.visible.assign(kp.size(), true);
    for (size_t i = 0; i < kp.size(); ++i) {
      k.z.col(static_cast<Eigen::Index>(i)) << kp[i].u, kp[i].v, kp[i].depth;
      k.visible[i] = kp[i].valid;
    }
    out.push_back(std::move(k));
  }
  return out;
}

}  // namespace kgtest
