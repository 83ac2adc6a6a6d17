// iiwa_pipeline, step 4: the virtual-link regression (see stages.hpp).

#include "iiwa_pipeline/stages.hpp"
#include "kinegrad/schema/regression.hpp"

namespace kinegrad_examples::pipeline {

SchemaFit fitSchema(const scene::Scene& sc, const schema::KeypointDataset& frames, double depth_sigma,
                    const Eigen::Matrix3Xd* initial_phi) {
  schema::RegressionOptions fo;
  fo.parent_link = sc.eeLinkName();
  fo.sigma = Eigen::Vector3d(kSigmaPx, kSigmaPx, depth_sigma);
  fo.loss = optim::RobustLoss::cauchy(3.0);
  if (initial_phi) fo.initial_phi = *initial_phi;
  const Clock::time_point t0 = Clock::now();
  schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, sc.camera, frames, fo);
  SchemaFit out;
  out.seconds = secondsSince(t0);
  out.links = std::move(fit.links);
  out.status = fit.status;
  out.message = fit.message;
  out.iterations = fit.iterations;
  out.rms_pixel_error = fit.rms_pixel_error;
  out.outlier_samples = fit.outlier_samples;
  return out;
}

}  // namespace kinegrad_examples::pipeline
