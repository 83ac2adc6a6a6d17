#pragma once
// The one first-order entry point: minimizeFirstOrder runs gradient descent or
// Adam (one loop, detail::runFirstOrder) as FirstOrderMethodOptions says. schema's
// regression and control's action optimisation call it instead of switching on
// the method themselves.

#include <Eigen/Core>

#include "kinegrad/optim/adam.hpp"
#include "kinegrad/optim/gradient_descent.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad {
namespace optim {

enum class FirstOrderMethod { GradientDescent, Adam };

struct FirstOrderMethodOptions {
  FirstOrderMethod method = FirstOrderMethod::GradientDescent;  ///< which of the two runs
  GradientDescentOptions gradient_descent;                      ///< used when method == GradientDescent
  AdamOptions adam;                                             ///< used when method == Adam

  /// The shared part (stopping rules, bounds, callback) of the selected method's options.
  FirstOrderOptions& selected() {
    return method == FirstOrderMethod::Adam ? static_cast<FirstOrderOptions&>(adam) : gradient_descent;
  }
};

/// Minimises f (the gradientDescent/adam cost interface) from x with the selected method.
template <class F>
SolverResult minimizeFirstOrder(F&& f, Eigen::VectorXd& x, const FirstOrderMethodOptions& options) {
  return options.method == FirstOrderMethod::Adam ? adam(f, x, options.adam)
                                                  : gradientDescent(f, x, options.gradient_descent);
}

}  // namespace optim
}  // namespace kinegrad
