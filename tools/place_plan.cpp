// The planning half of `kinegrad place`; see place_plan.hpp.

#include "place_plan.hpp"

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/control/placing.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad_cli {

PlacePlan planPlace(const kinegrad::Model<double>& model, const kinegrad::PinholeCamera& camera,
                    const kinegrad::schema::VirtualLinks& links, const Eigen::VectorXd& q0,
                    const Eigen::Matrix3Xd& goal, int horizon) {
  using namespace kinegrad;
  const control::KeypointModel km(model, camera, links);
  control::PlacingOptions po;
  po.horizon = horizon;
  control::HorizonCost cost;
  cost.goal = goal;
  auto ws = km.makeWorkspace();
  PlacePlan out;
  const control::ActionResult plan = control::planWithRestarts(
      [&](const Eigen::MatrixXd* init) {
        return control::optimizeActions(km, ws, q0, cost, horizon, po.optimization, init);
      },
      model.nq(), horizon, {}, &out.restarts);
  out.status = optim::toString(plan.status);
  out.iterations = plan.iterations;
  out.actions = plan.actions;
  out.final_q = plan.predicted.theta.col(plan.predicted.theta.cols() - 1);
  out.predicted = plan.predicted.keypoints.back();
  out.max_pixel_error = plan.max_pixel_error;
  return out;
}

}  // namespace kinegrad_cli
