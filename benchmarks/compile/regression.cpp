// Compile-time benchmark (scripts/compile_times.sh): a newcomer's virtual-link
// regression — synthetic noisy keypoints of two points on the iiwa's hand, then
// fitVirtualLinks.
#include <cstdio>
#include <random>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/regression.hpp"

int main() {
  using namespace kinegrad;
  const Model<double> model = robots::iiwa14();
  const PinholeCamera camera = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 256, 256),
                                                     Eigen::Vector3d(2.0, 0.0, 1.0), Eigen::Vector3d(0.0, 0.0, 0.6));
  Matrix3X<double> phi(3, 2);
  phi << 0.05, -0.05, 0.0, 0.02, 0.1, 0.12;
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::uniform_real_distribution<double> joint(-0.5, 0.5);
  Data<double> data(model);
  const int ee = model.linkIndex("iiwa_link_ee");
  schema::KeypointDataset dataset;
  for (int t = 0; t < 20; ++t) {
    schema::KeypointSample s;
    s.q = Eigen::VectorXd::Zero(7);
    for (int i = 0; i < 7; ++i) s.q[i] = joint(rng);
    s.q[3] -= 1.2;
    Matrix3X<double> z;
    if (!schema::projectVirtualPoints(model, data, camera, ee, phi, s.q, z)) continue;
    z.topRows<2>() += Eigen::Matrix2Xd::NullaryExpr(2, z.cols(), [&] { return noise(rng); });
    s.z = z;
    dataset.push_back(s);
  }
  schema::RegressionOptions options;
  options.parent_link = "iiwa_link_ee";
  options.use_depth = false;
  const schema::RegressionResult fit = schema::fitVirtualLinks(model, camera, dataset, options);
  std::printf("%s, rms %.3f px, max phi error %.4f m\n", optim::toString(fit.status), fit.rms_pixel_error,
              (fit.links.phi - phi).colwise().norm().maxCoeff());
  return 0;
}
