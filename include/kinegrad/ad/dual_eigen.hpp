#pragma once
// kinegrad::Dual as a first-class Eigen scalar and its std::numeric_limits
// (include ad/dual.hpp; this file is part of it, as autodiff's dual/eigen.hpp).

#include "kinegrad/ad/dual.hpp"

// -----------------------------------------------------------------------------
// Eigen and std integration: Dual is a first-class Eigen scalar.
// -----------------------------------------------------------------------------

namespace Eigen {

template <typename T, int N>
struct NumTraits<kinegrad::Dual<T, N>> {
  using Real = kinegrad::Dual<T, N>;
  using NonInteger = kinegrad::Dual<T, N>;
  using Nested = kinegrad::Dual<T, N>;
  using Literal = kinegrad::Dual<T, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    // Costs as for a plain scalar (as ceres::Jet does): Eigen then fully
    // unrolls small fixed-size products of duals, which is what makes them
    // fast. Dynamic lanes allocate, so there the true cost is reported.
    ReadCost = N == Eigen::Dynamic ? Eigen::HugeCost : 1,
    AddCost = N == Eigen::Dynamic ? Eigen::HugeCost : 1,
    MulCost = N == Eigen::Dynamic ? Eigen::HugeCost : 3
  };
  static inline Real epsilon() { return Real(NumTraits<T>::epsilon()); }
  static inline Real dummy_precision() { return Real(NumTraits<T>::dummy_precision()); }
  static inline Real highest() { return Real(NumTraits<T>::highest()); }
  static inline Real lowest() { return Real(NumTraits<T>::lowest()); }
  static inline Real infinity() { return Real(NumTraits<T>::infinity()); }
  static inline Real quiet_NaN() { return Real(NumTraits<T>::quiet_NaN()); }
  static inline int digits10() { return NumTraits<T>::digits10(); }
  static inline int digits() { return NumTraits<T>::digits(); }
  static inline int min_exponent() { return NumTraits<T>::min_exponent(); }
  static inline int max_exponent() { return NumTraits<T>::max_exponent(); }
};

// Dual (op) T and T (op) Dual give Dual, for T the lane type and, for nested
// duals, the innermost real type as well.
template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<kinegrad::Dual<T, N>, T, BinaryOp> {
  using ReturnType = kinegrad::Dual<T, N>;
};
template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<T, kinegrad::Dual<T, N>, BinaryOp> {
  using ReturnType = kinegrad::Dual<T, N>;
};
template <typename T, int M, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<kinegrad::Dual<kinegrad::Dual<T, M>, N>, T, BinaryOp> {
  using ReturnType = kinegrad::Dual<kinegrad::Dual<T, M>, N>;
};
template <typename T, int M, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<T, kinegrad::Dual<kinegrad::Dual<T, M>, N>, BinaryOp> {
  using ReturnType = kinegrad::Dual<kinegrad::Dual<T, M>, N>;
};

}  // namespace Eigen

namespace std {

template <typename T, int N>
struct numeric_limits<kinegrad::Dual<T, N>> : numeric_limits<T> {
  using D = kinegrad::Dual<T, N>;
  static constexpr bool is_specialized = true;
  static D min() noexcept { return D(numeric_limits<T>::min()); }
  static D max() noexcept { return D(numeric_limits<T>::max()); }
  static D lowest() noexcept { return D(numeric_limits<T>::lowest()); }
  static D epsilon() noexcept { return D(numeric_limits<T>::epsilon()); }
  static D round_error() noexcept { return D(numeric_limits<T>::round_error()); }
  static D infinity() noexcept { return D(numeric_limits<T>::infinity()); }
  static D quiet_NaN() noexcept { return D(numeric_limits<T>::quiet_NaN()); }
  static D signaling_NaN() noexcept { return D(numeric_limits<T>::signaling_NaN()); }
  static D denorm_min() noexcept { return D(numeric_limits<T>::denorm_min()); }
};

}  // namespace std
