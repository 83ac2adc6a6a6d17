// placing_table, baselines a–d: planning and prediction through the network (see stages.hpp).

#include "kinegrad/control/placing.hpp"
#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/dynamics/planning.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {
namespace {

class NetworkModel final : public PlacingModel {
 public:
  NetworkModel(const scene::Scene& sc, std::unique_ptr<dynamics::NetworkDynamics> net) : net_(std::move(net)) {
    jointLimits(sc.robot, 0.0, lo_, hi_);
  }

  PlanOutcome plan(const Eigen::VectorXd& start, const Eigen::Matrix3Xd& z_start, const Eigen::Matrix3Xd& goal,
                   std::uint64_t seed) const override {
    control::HorizonCost cost;
    cost.goal = costGoal(goal, net_->keypointDims() == 3);
    control::PlanRestartOptions pr;
    pr.seed = seed;
    const control::ActionOptimizationOptions oo;  // the one optimiser, for every model
    PlanOutcome out;
    const dynamics::NetworkActionResult p = control::planWithRestarts(
        [&](const Eigen::MatrixXd* init) {
          return dynamics::planWithNetwork(*net_, start, networkKeypoints(z_start), lo_, hi_, cost, kHorizon, oo, init);
        },
        static_cast<int>(start.size()), kHorizon, pr, &out.restarts);
    out.actions = p.actions;
    out.predicted_max_px = p.max_pixel_error;
    out.status = optim::toString(p.status);
    return out;
  }

  std::vector<Eigen::Matrix3Xd> predict(const std::vector<Eigen::VectorXd>& qs, const Eigen::Matrix3Xd& z0,
                                        const Eigen::MatrixXd& U) const override {
    auto ws = net_->makeWorkspace();
    const dynamics::NetworkRollout r = dynamics::rolloutNetwork(*net_, ws, net_->state(qs[0], networkKeypoints(z0)), U);
    return std::vector<Eigen::Matrix3Xd>(r.keypoints.begin() + 1, r.keypoints.end());
  }

 private:
  std::unique_ptr<dynamics::NetworkDynamics> net_;
  Eigen::VectorXd lo_, hi_;
};

}  // namespace

std::unique_ptr<PlacingModel> makeNetworkModel(const scene::Scene& sc, std::unique_ptr<dynamics::NetworkDynamics> net) {
  return std::make_unique<NetworkModel>(sc, std::move(net));
}

}  // namespace kinegrad_examples::placing
