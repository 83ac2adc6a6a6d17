// Compile-time benchmark (scripts/compile_times.sh): a newcomer's "Dual
// Jacobian" program — the end-effector position Jacobian through Dual<double, 7>
// compared with the analytic one.
#include <cstdio>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"

int main() {
  using namespace kinegrad;
  using D = Dual<double, 7>;
  const Model<double> model = robots::iiwa14();
  const Model<D> model_d = model.cast<D>();
  Data<double> data(model);
  Data<D> data_d(model_d);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.3);
  Eigen::Matrix<D, Eigen::Dynamic, 1> qd(7);
  for (int i = 0; i < 7; ++i) qd[i] = D(q[i], i, 7);
  forwardKinematics(model_d, data_d, qd);
  forwardKinematics(model, data, q);
  const int ee = model.linkIndex("iiwa_link_ee");
  const Vector3<D> p = data_d.world_T_link[static_cast<size_t>(ee)].t;
  Eigen::Matrix<double, 3, 7> J_dual;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 7; ++c) J_dual(r, c) = p[r].v[c];
  const Matrix6X<double> J = linkJacobian(model, data, ee, ReferenceFrame::WorldAligned);
  std::printf("max |J_dual - J_analytic| = %.3g\n", (J_dual - J.topRows<3>()).cwiseAbs().maxCoeff());
  return 0;
}
