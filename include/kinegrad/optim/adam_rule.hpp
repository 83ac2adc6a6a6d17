#pragma once
// Adam's update rule and its constants (Kingma & Ba 2015), shared by the solver
// optim::adam (AdamOptions adds the stopping rules) and the network optimiser
// nn::Adam (nn::AdamStepOptions adds gradient clipping). No Eigen, no solver.

namespace kinegrad {
namespace optim {

struct AdamRule {
  double learning_rate = 1e-3;  ///< α
  double beta1 = 0.9;           ///< first-moment decay
  double beta2 = 0.999;         ///< second-moment decay
  double epsilon = 1e-8;        ///< added to √v̂
};

}  // namespace optim
}  // namespace kinegrad
