#pragma once
// Robust losses for least squares, applied to the squared norm s = |r_b|² of
// each residual block (as in Ceres): cost = ½ Σ_b ρ(s_b).
//   Trivial: ρ(s) = s
//   Huber:   ρ(s) = s for s <= a², 2a√s − a² otherwise   (ρ' = min(1, a/√s))
//   Cauchy:  ρ(s) = a² log(1 + s/a²)                    (ρ' = 1 / (1 + s/a²))
// `a` (scale) is the residual size where the loss departs from the quadratic,
// in the units of the (weighted) residuals.

#include <cmath>

#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace optim {

struct RobustLoss {
  enum class Kind { Trivial, Huber, Cauchy };
  Kind kind = Kind::Trivial;
  double scale = 1.0;  ///< a > 0

  static RobustLoss trivial() { return {}; }
  static RobustLoss huber(double a) { return {Kind::Huber, a}; }
  static RobustLoss cauchy(double a) { return {Kind::Cauchy, a}; }

  void validate() const {
    KINEGRAD_CHECK(kind == Kind::Trivial || (std::isfinite(scale) && scale > 0), ValueError,
                   "RobustLoss: scale must be finite and positive, got ", scale);
  }
  /// ρ(s).
  double rho(double s) const {
    const double a2 = scale * scale;
    switch (kind) {
      case Kind::Trivial: return s;
      case Kind::Huber: return s <= a2 ? s : 2 * scale * std::sqrt(s) - a2;
      case Kind::Cauchy: return a2 * std::log1p(s / a2);
    }
    return s;
  }
  /// ρ'(s): the weight of the block in iteratively reweighted least squares.
  double weight(double s) const {
    const double a2 = scale * scale;
    switch (kind) {
      case Kind::Trivial: return 1;
      case Kind::Huber: return s <= a2 ? 1 : scale / std::sqrt(s);
      case Kind::Cauchy: return 1 / (1 + s / a2);
    }
    return 1;
  }
};

inline const char* toString(RobustLoss::Kind k) {
  switch (k) {
    case RobustLoss::Kind::Trivial: return "trivial";
    case RobustLoss::Kind::Huber: return "huber";
    case RobustLoss::Kind::Cauchy: return "cauchy";
  }
  return "unknown";
}

}  // namespace optim
}  // namespace kinegrad
