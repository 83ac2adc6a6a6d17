// Uses the URDF loader target: loads the built-in iiwa's URDF text and prints its joints.
#include <iostream>

#include <kinegrad/io/builtin_robots.hpp>
#include <kinegrad/io/urdf.hpp>

int main() {
  using namespace kinegrad;  // must not make urdfdom's ::urdf ambiguous
  const Model<double> model = loadUrdfString(robots::iiwa14Urdf(), "iiwa14.urdf");
  for (int i = 0; i < model.nq(); ++i) std::cout << model.coordinateName(i) << "\n";
  return model.nq() == 7 ? 0 : 1;
}
