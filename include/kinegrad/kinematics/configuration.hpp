#pragma once
// Configurations and joint limits: random configurations, clamping, limit checks.
//
// forwardKinematics accepts any finite q (q = 100 rad on a revolute joint is a valid
// pose, the limits are not applied); these functions are what to use when the limits
// matter. Limits are per coordinate (model.lowerLimits(), model.upperLimits()):
// continuous joints, and joints without limits, have ±inf.

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace detail {

template <class S, class Derived>
void checkLimitArgument(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, const char* fn) {
  KINEGRAD_CHECK(q.rows() == model.nq() && q.cols() == 1, SizeError, fn, ": q: expected ", model.nq(),
                 " coordinates, got ", q.rows(), "x", q.cols());
}

}  // namespace detail

/// A configuration drawn uniformly within the limits, one rng draw per coordinate:
/// coordinate i is uniform in [lower_i, upper_i). A rotational coordinate (revolute or
/// continuous) with an infinite limit is drawn in a 2π-wide interval instead: [−π, π)
/// when both limits are infinite (continuous joints), [lower, lower + 2π) or
/// [upper − 2π, upper) when only one is. A prismatic coordinate needs finite limits
/// (ValueError naming the joint otherwise).
template <class S>
Eigen::VectorXd randomConfiguration(const Model<S>& model, Rng& rng) {
  Eigen::VectorXd q(model.nq());
  for (int i = 0; i < model.nq(); ++i) {
    double lo = model.lowerLimits()[i], hi = model.upperLimits()[i];
    const JointType type = model.joint(model.coordinateJoint(i)).type;
    if (type == JointType::Prismatic) {
      KINEGRAD_CHECK(std::isfinite(lo) && std::isfinite(hi), ValueError, "randomConfiguration: prismatic joint '",
                     model.coordinateName(i), "' has no finite limits (lower ", lo, ", upper ", hi,
                     "); give it limits or draw that coordinate yourself");
    } else if (!std::isfinite(lo) && !std::isfinite(hi)) {
      lo = -kPi;
      hi = kPi;
    } else if (!std::isfinite(lo)) {
      lo = hi - 2 * kPi;
    } else if (!std::isfinite(hi)) {
      hi = lo + 2 * kPi;
    }
    q[i] = rng.uniform(lo, hi);
  }
  return q;
}

/// q with every coordinate clamped into [lower_i, upper_i] (continuous joints unchanged).
template <class S, class Derived>
Eigen::VectorXd clampToLimits(const Model<S>& model, const Eigen::MatrixBase<Derived>& q) {
  detail::checkLimitArgument(model, q, "clampToLimits");
  Eigen::VectorXd out = q.template cast<double>();
  out = out.cwiseMax(model.lowerLimits()).cwiseMin(model.upperLimits());
  return out;
}

/// True when lower_i − tolerance <= q_i <= upper_i + tolerance for every coordinate
/// (false for a NaN coordinate).
template <class S, class Derived>
bool withinLimits(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, double tolerance = 0.0) {
  detail::checkLimitArgument(model, q, "withinLimits");
  for (int i = 0; i < model.nq(); ++i) {
    const double x = static_cast<double>(q[i]);
    if (!(x >= model.lowerLimits()[i] - tolerance && x <= model.upperLimits()[i] + tolerance)) return false;
  }
  return true;
}

/// The names of the coordinates of q outside their limits (empty when withinLimits), for messages.
template <class S, class Derived>
std::string limitViolations(const Model<S>& model, const Eigen::MatrixBase<Derived>& q, double tolerance = 0.0) {
  detail::checkLimitArgument(model, q, "limitViolations");
  std::string out;
  for (int i = 0; i < model.nq(); ++i) {
    const double x = static_cast<double>(q[i]);
    if (x >= model.lowerLimits()[i] - tolerance && x <= model.upperLimits()[i] + tolerance) continue;
    out += detail::concat(out.empty() ? "" : ", ", model.coordinateName(i), " = ", x, " (limits [",
                          model.lowerLimits()[i], ", ", model.upperLimits()[i], "])");
  }
  return out;
}

}  // namespace kinegrad
