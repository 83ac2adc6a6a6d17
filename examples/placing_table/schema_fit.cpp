// placing_table, ours: the virtual links from the multimodal detections (see stages.hpp).

#include "kinegrad/schema/regression.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {

schema::VirtualLinks fitJobSchema(const scene::Scene& sc, const schema::KeypointDataset& obs, Json& info) {
  schema::RegressionOptions fo;
  fo.parent_link = sc.eeLinkName();
  fo.sigma = Eigen::Vector3d(1.0, 1.0, 0.02);
  fo.loss = optim::RobustLoss::cauchy(3.0);
  schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, sc.camera, obs, fo);
  info = {{"status", optim::toString(fit.status)}, {"rms_pixel_error", fit.rms_pixel_error}};
  return std::move(fit.links);
}

}  // namespace kinegrad_examples::placing
