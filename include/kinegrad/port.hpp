#pragma once
// Everything compiler- or platform-specific, so the rest of kinegrad is plain
// C++17 (as Ceres' port.h): attributes behind guarded macros, constants some
// standard libraries lack (M_PI is not standard C++).
//
//   KINEGRAD_NOINLINE, KINEGRAD_COLD, KINEGRAD_ALWAYS_INLINE, KINEGRAD_FLATTEN
//       function attributes; empty where the compiler has no equivalent.
//   KINEGRAD_LIKELY(x), KINEGRAD_UNLIKELY(x)
//       branch hints (__builtin_expect); plain (x) elsewhere.
//   KINEGRAD_RESTRICT
//       the compiler's restrict qualifier (no aliasing through this pointer); empty elsewhere.
//   kinegrad::kPi
//       π to double precision.

#if defined(__GNUC__) || defined(__clang__)
#define KINEGRAD_NOINLINE __attribute__((noinline))
#define KINEGRAD_COLD __attribute__((cold))
#define KINEGRAD_ALWAYS_INLINE inline __attribute__((always_inline))
#define KINEGRAD_FLATTEN __attribute__((flatten))
#define KINEGRAD_LIKELY(x) __builtin_expect(!!(x), 1)
#define KINEGRAD_UNLIKELY(x) __builtin_expect(!!(x), 0)
#define KINEGRAD_RESTRICT __restrict__
#elif defined(_MSC_VER)
#define KINEGRAD_NOINLINE __declspec(noinline)
#define KINEGRAD_COLD
#define KINEGRAD_ALWAYS_INLINE __forceinline
#define KINEGRAD_FLATTEN
#define KINEGRAD_LIKELY(x) (x)
#define KINEGRAD_UNLIKELY(x) (x)
#define KINEGRAD_RESTRICT __restrict
#else
#define KINEGRAD_NOINLINE
#define KINEGRAD_COLD
#define KINEGRAD_ALWAYS_INLINE inline
#define KINEGRAD_FLATTEN
#define KINEGRAD_LIKELY(x) (x)
#define KINEGRAD_UNLIKELY(x) (x)
#define KINEGRAD_RESTRICT
#endif

namespace kinegrad {

/// π (the double nearest to it).
constexpr double kPi = 3.141592653589793238462643383279502884;

}  // namespace kinegrad
