// Compile-time benchmark (scripts/compile_times.sh): a newcomer's "FK only"
// program — forward kinematics and the analytic Jacobian of a link by name.
#include <cstdio>

#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"

int main() {
  using namespace kinegrad;
  const Model<double> model = robots::iiwa14();
  Data<double> data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq(), 0.3);
  forwardKinematics(model, data, q);
  const int ee = model.linkIndex("iiwa_link_ee");
  const Matrix6X<double> J = linkJacobian(model, data, ee);
  const Eigen::Vector3d p = data.world_T_link[static_cast<size_t>(ee)].t;
  std::printf("ee at (%.4f, %.4f, %.4f), |J| = %.4f\n", p.x(), p.y(), p.z(), J.norm());
  return 0;
}
