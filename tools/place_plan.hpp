#pragma once
// The planning half of `kinegrad place` (tools/place_plan.cpp), behind a plain function so
// that cmd_place.cpp (arguments, detection, output) does not instantiate the planner: each
// of the two translation units then stays well under the compiler memory the one file needed.

#include <string>

#include <Eigen/Core>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad_cli {

struct PlacePlan {
  std::string status;         ///< optim::toString of the solver status
  int iterations = 0;
  int restarts = 0;
  Eigen::MatrixXd actions;    ///< nq x T
  Eigen::VectorXd final_q;    ///< θ_T
  Eigen::Matrix3Xd predicted; ///< the keypoints (u, v, depth) predicted at θ_T
  double max_pixel_error = 0;
};

/// Plans T = `horizon` actions from `q0` towards the keypoints `goal` (3 x K, u v depth) with
/// the schema `links` on `model` seen by `camera`: the paper's first-order planner, with
/// seeded restarts while the predicted error stays above 0.1 px.
PlacePlan planPlace(const kinegrad::Model<double>& model, const kinegrad::PinholeCamera& camera,
                    const kinegrad::schema::VirtualLinks& links, const Eigen::VectorXd& q0,
                    const Eigen::Matrix3Xd& goal, int horizon);

}  // namespace kinegrad_cli
