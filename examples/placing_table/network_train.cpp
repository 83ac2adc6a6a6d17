// placing_table, baselines a–d: training the network dynamics model (see stages.hpp).

#include "kinegrad/dynamics/network_dynamics.hpp"
#include "kinegrad/dynamics/training.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {
namespace {

dynamics::KeypointTransitions toTransitions(const std::vector<DetectedTransition>& d) {
  dynamics::KeypointTransitions out;
  out.reserve(d.size());
  for (const DetectedTransition& t : d) out.push_back({t.theta, t.u, t.theta_next, t.z, t.z_next});
  return out;
}

}  // namespace

std::unique_ptr<PlacingModel> trainNetworkModel(const scene::Scene& sc, int num_keypoints, bool three_d,
                                                std::uint64_t seed, int max_epochs,
                                                const std::vector<DetectedTransition>& train,
                                                const std::vector<DetectedTransition>& held_out, Json& info) {
  dynamics::NetworkDynamicsOptions no;
  no.keypoint_dims = three_d ? 3 : 2;
  no.seed = seed;
  auto net = std::make_unique<dynamics::NetworkDynamics>(sc.robot.nq(), num_keypoints, no);
  dynamics::NetworkTrainingOptions to;
  to.max_epochs = max_epochs;
  to.seed = no.seed;
  const dynamics::NetworkTrainingResult r =
      dynamics::trainNetworkDynamics(*net, toTransitions(train), toTransitions(held_out), to);
  Json curve = Json::array();
  for (const auto& p : r.curve) curve.push_back({p.epoch, p.train_loss, p.held_out.all, p.held_out.keypoints});
  info = {{"status", optim::toString(r.status)}, {"message", r.message},
          {"nmse", r.final_nmse.all},           {"nmse_keypoints", r.final_nmse.keypoints},
          {"constant_keypoint_coordinates", r.final_nmse.constant_keypoint_coordinates},
          {"epochs", r.epochs},                 {"best_epoch", r.best_epoch},
          {"seconds", r.seconds},
          {"curve", curve}};
  return makeNetworkModel(sc, std::move(net));
}

}  // namespace kinegrad_examples::placing
