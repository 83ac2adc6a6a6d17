// Uses the URDF loader target: loads the built-in iiwa and prints its joints.
#include <iostream>

#include <kinegrad/io/builtin_robots.hpp>

int main() {
  const auto model = kinegrad::robots::iiwa14();
  for (int i = 0; i < model.nq(); ++i) std::cout << model.coordinateName(i) << "\n";
  return model.nq() == 7 ? 0 : 1;
}
