// libFuzzer harness: the URDF string loader (validator, TinyXML, urdfdom, ModelBuilder) and FK
// of what it accepts.
#include "fuzz_common.hpp"

#include "kinegrad/io/urdf.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"

#include <cmath>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kgfuzz::expectCleanRefusal([&] {
    const kinegrad::UrdfModel u = kinegrad::loadUrdfStringWithGeometry(kgfuzz::asString(data, size), "fuzz.urdf");
    kinegrad::Data<double> d(u.model);
    kinegrad::forwardKinematics(u.model, d, Eigen::VectorXd::Zero(u.model.nq()));
    for (const auto& T : d.world_T_link)
      if (!T.t.allFinite() || !T.R.allFinite()) std::abort();  // an accepted model must have finite FK
  });
  return 0;
}
