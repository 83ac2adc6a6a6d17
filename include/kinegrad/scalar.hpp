#pragma once
// The plain double value of any kinegrad scalar: arithmetic types as they are,
// dual numbers (which keep their value in the public member `a`) recursively.
// Used for boundary checks and branching on values inside generic code.

#include <type_traits>

namespace kinegrad {

template <class T>
inline double toDouble(const T& x) {
  if constexpr (std::is_arithmetic<T>::value) {
    return static_cast<double>(x);
  } else {
    return toDouble(x.a);
  }
}

}  // namespace kinegrad
