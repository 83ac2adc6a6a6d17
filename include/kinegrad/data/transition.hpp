#pragma once
// One transition (θ_t, u_t, θ_{t+1}) of a joint-space motion, as used to train
// the neural dynamics baselines; u_t = θ_{t+1} − θ_t is the commanded joint
// displacement. Made by scene/data_collection.hpp (sine motion), stored by
// io/transitions_csv.hpp.

#include <Eigen/Core>

namespace kinegrad {

/// One transition of the sine-motion data set.
struct Transition {
  Eigen::VectorXd theta, u, theta_next;
};

}  // namespace kinegrad
