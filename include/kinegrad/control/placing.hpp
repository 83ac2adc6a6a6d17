#pragma once
// Restarts for a first-order planner, whatever the model: gradient descent from
// u = 0 can stall in a local minimum (against a joint limit, say), so when the
// plan's *predicted* error stays above `replan_px` it is rerun from seeded random
// action sequences and the plan with the lowest predicted cost is kept — judged
// by the model only. The schema planner and the network-dynamics planner use the
// same restarts, so they differ only in the model.

#include <Eigen/Core>
#include <cstdint>
#include <utility>

#include "kinegrad/errors.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace control {

struct PlanRestartOptions {
  int max_restarts = 8;        ///< extra plans from random actions at most
  double replan_px = 0.1;      ///< restart while the best plan's predicted max pixel error is above this
  double max_total_angle = 0.8;  ///< each joint's random initial motion over the horizon: uniform in ± this (rad)
  std::uint64_t seed = 1;      ///< the random initial actions
};

/// plan_from(init) returns a result (with max_pixel_error and final_cost) from the initial
/// actions `init` (nullptr: u = 0). Returns the best plan; *restarts gets the number of restarts run.
template <class PlanFn>
auto planWithRestarts(PlanFn&& plan_from, int nq, int horizon, const PlanRestartOptions& options = {},
                      int* restarts = nullptr) {
  KINEGRAD_CHECK(nq >= 1 && horizon >= 1 && options.max_restarts >= 0, ValueError,
                 "planWithRestarts: need nq >= 1, horizon >= 1 and max_restarts >= 0, got ", nq, ", ", horizon, ", ",
                 options.max_restarts);
  auto best = plan_from(static_cast<const Eigen::MatrixXd*>(nullptr));
  Rng rng(options.seed);
  int n = 0;
  while (!(best.max_pixel_error <= options.replan_px) && n < options.max_restarts) {
    ++n;
    Eigen::MatrixXd init(nq, horizon);
    for (int i = 0; i < nq; ++i)
      init.row(i).setConstant(rng.uniform(-options.max_total_angle, options.max_total_angle) / horizon);
    auto p = plan_from(&init);
    if (p.final_cost < best.final_cost) best = std::move(p);
  }
  if (restarts) *restarts = n;
  return best;
}

}  // namespace control
}  // namespace kinegrad
