#pragma once
// value(x): the innermost plain value of any kinegrad scalar — arithmetic types
// as they are, dual numbers (which keep their value in the public member `a`)
// recursively, so value(Dual<Dual<float>>) is a float. The one name for it
// (ad/dual.hpp uses it too); used for boundary checks and branching on values
// inside generic code. Use `x.a` for the one-level value of a dual.

#include <type_traits>

#include "kinegrad/port.hpp"

namespace kinegrad {

template <class T>
KINEGRAD_ALWAYS_INLINE auto value(const T& x) {
  if constexpr (std::is_arithmetic<T>::value) {
    return x;
  } else {
    return value(x.a);
  }
}

}  // namespace kinegrad
