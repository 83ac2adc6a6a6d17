// tests/support/pipeline_fit.hpp's regression.

#include "support/pipeline_fit.hpp"

#include "kinegrad/optim/robust_loss.hpp"
#include "kinegrad/schema/regression.hpp"

namespace kgtest {

PipelineFit fitDetectedKeypoints(const kinegrad::Model<double>& robot, const kinegrad::PinholeCamera& camera,
                                 const kinegrad::schema::KeypointDataset& frames, const std::string& parent_link) {
  using namespace kinegrad;
  schema::RegressionOptions fo;
  fo.parent_link = parent_link;
  fo.sigma = Eigen::Vector3d(0.5, 0.5, 0.02);
  fo.loss = optim::RobustLoss::cauchy(3.0);
  const schema::RegressionResult fit = schema::fitVirtualLinks(robot, camera, frames, fo);
  PipelineFit out;
  out.links = fit.links;
  out.converged = fit.converged();
  out.rms_pixel_error = fit.rms_pixel_error;
  return out;
}

}  // namespace kgtest
