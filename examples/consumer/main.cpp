// Uses only the core headers: builds a two-joint arm in code and projects its tip.
#include <iostream>

#include <kinegrad/kinegrad.hpp>  // the umbrella: the core, Eigen only

int main() {
  using namespace kinegrad;
  ModelBuilder<double> builder("planar2");
  builder.addLink("base").addLink("upper").addLink("fore");
  builder.addJoint("shoulder", JointType::Revolute, "base", "upper", RigidTransform<double>::Identity(),
                   Eigen::Vector3d::UnitZ(), -3.0, 3.0);
  builder.addJoint("elbow", JointType::Revolute, "upper", "fore",
                   RigidTransform<double>::fromTranslation(Eigen::Vector3d(0.5, 0, 0)), Eigen::Vector3d::UnitZ(),
                   -3.0, 3.0);
  const Model<double> model = builder.build();
  Data<double> data(model);
  forwardKinematics(model, data, Eigen::Vector2d(0.3, -0.2));
  const auto camera = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 64, 64), Eigen::Vector3d(0, 0, 3),
                                            Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  const auto uvd = camera.projectOrThrow(data.world_T_link[2].t);
  std::cout << "elbow pixel: " << uvd.transpose() << "\n";
  return uvd.allFinite() ? 0 : 1;
}
