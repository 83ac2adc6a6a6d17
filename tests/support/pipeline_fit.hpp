// The pipeline test's virtual-link regression (tests/test_pipeline.cpp), in its own
// translation unit (pipeline_fit.cpp) for the same reason as small_detector.hpp: the
// regression's solvers, the planner and the detector in one file needed 2.2 GB of compiler
// memory under ASan + UBSan.
#pragma once

#include <string>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kgtest {

struct PipelineFit {
  kinegrad::schema::VirtualLinks links;
  bool converged = false;
  double rms_pixel_error = 0;
};

/// fitVirtualLinks on `parent_link` with the pipeline's settings for detected keypoints:
/// sigma (0.5 px, 0.5 px, 0.02 m) and a Cauchy loss of scale 3.
PipelineFit fitDetectedKeypoints(const kinegrad::Model<double>& robot, const kinegrad::PinholeCamera& camera,
                                 const kinegrad::schema::KeypointDataset& frames, const std::string& parent_link);

}  // namespace kgtest
