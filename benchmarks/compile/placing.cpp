// Compile-time benchmark (scripts/compile_times.sh): a newcomer's placing
// program — a keypoint model of the iiwa with two virtual points and
// control::placeObject to a goal from a reachable configuration.
#include <cstdio>

#include "kinegrad/control/action_optimization.hpp"
#include "kinegrad/robots/iiwa14.hpp"

int main() {
  using namespace kinegrad;
  const Model<double> model = robots::iiwa14();
  const PinholeCamera camera = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 256, 256),
                                                     Eigen::Vector3d(2.0, 0.0, 1.0), Eigen::Vector3d(0.0, 0.0, 0.6));
  schema::VirtualLinks links;
  links.parent_link = "iiwa_link_ee";
  links.phi.resize(3, 2);
  links.phi << 0.05, -0.05, 0.0, 0.02, 0.1, 0.12;
  const control::KeypointModel km(model, camera, links);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(7), q_goal = Eigen::VectorXd::Zero(7);
  q0 << 0.0, 0.4, 0.0, -1.2, 0.0, 0.8, 0.0;
  q_goal << 0.3, 0.5, -0.2, -1.0, 0.2, 0.6, 0.1;
  const Eigen::Matrix3Xd goal = control::goalKeypointsAt(km, q_goal);
  const control::ActionResult plan = control::placeObject(km, q0, goal);
  std::printf("%s: max error %.4f px\n", optim::toString(plan.status), plan.max_pixel_error);
  return 0;
}
