// placing_table, ours: planning and prediction through the learned schema (see stages.hpp).

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/control/keypoint_model.hpp"
#include "kinegrad/control/placing.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {
namespace {

class SchemaModel final : public PlacingModel {
 public:
  SchemaModel(const scene::Scene& sc, const schema::VirtualLinks& links) : km_(sc.robot, sc.camera, links) {}

  PlanOutcome plan(const Eigen::VectorXd& start, const Eigen::Matrix3Xd& /*z_start*/, const Eigen::Matrix3Xd& goal,
                   std::uint64_t seed) const override {
    control::HorizonCost cost;
    cost.goal = costGoal(goal, false);
    control::PlanRestartOptions pr;
    pr.seed = seed;
    const control::ActionOptimizationOptions oo;  // the one optimiser, for every model
    PlanOutcome out;
    auto ws = km_.makeWorkspace();
    const control::ActionResult p = control::planWithRestarts(
        [&](const Eigen::MatrixXd* init) { return control::optimizeActions(km_, ws, start, cost, kHorizon, oo, init); },
        km_.nq(), kHorizon, pr, &out.restarts);
    out.actions = p.actions;
    out.predicted_max_px = p.max_pixel_error;
    out.status = optim::toString(p.status);
    return out;
  }

  std::vector<Eigen::Matrix3Xd> predict(const std::vector<Eigen::VectorXd>& qs, const Eigen::Matrix3Xd& /*z0*/,
                                        const Eigen::MatrixXd& /*U*/) const override {
    auto ws = km_.makeWorkspace();
    std::vector<Eigen::Matrix3Xd> z;
    for (size_t t = 1; t < qs.size(); ++t) z.push_back(km_.keypoints(ws, qs[t]));
    return z;
  }

 private:
  control::KeypointModel km_;
};

}  // namespace

std::unique_ptr<PlacingModel> makeSchemaModel(const scene::Scene& sc, const schema::VirtualLinks& links) {
  return std::make_unique<SchemaModel>(sc, links);
}

}  // namespace kinegrad_examples::placing
