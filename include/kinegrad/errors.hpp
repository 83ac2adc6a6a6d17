#pragma once
// kinegrad's exceptions and the boundary-check macro.
//
// Every error kinegrad raises derives from kinegrad::Error (itself a
// std::invalid_argument), so `catch (const kinegrad::Error&)` catches them all.
// Checks at API boundaries are always on: they run once per call, not per
// scalar operation. Hot-path invariants use KINEGRAD_ASSERT, which compiles to
// nothing under NDEBUG unless KINEGRAD_ASSERT_THROWS is defined (tests define it).

#include <sstream>
#include <stdexcept>
#include <string>

namespace kinegrad {

/// Base class of all kinegrad errors.
class Error : public std::invalid_argument {
 public:
  explicit Error(const std::string& what) : std::invalid_argument(what) {}
};

/// Wrong vector/matrix/tensor sizes ("expected N, got M").
class SizeError : public Error {
 public:
  using Error::Error;
};

/// A value that is NaN, infinite or outside its domain.
class ValueError : public Error {
 public:
  using Error::Error;
};

/// A malformed or inconsistent file (URDF, dataset, weights, schema).
class FileError : public Error {
 public:
  using Error::Error;
};

/// A name (link, joint, frame, tensor) that does not exist.
class LookupError : public Error {
 public:
  using Error::Error;
};

namespace detail {

// Cold, out-of-line throw helpers keep the checking call sites small.
template <class E>
[[noreturn]] __attribute__((noinline, cold)) inline void throwError(const std::string& msg) {
  throw E(msg);
}

template <class... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

}  // namespace detail
}  // namespace kinegrad

/// Throws `ExceptionType` with the streamed message when `cond` is false.
/// Usage: KINEGRAD_CHECK(q.size() == nq, SizeError, "forwardKinematics: q: expected ", nq, ", got ", q.size());
#define KINEGRAD_CHECK(cond, ExceptionType, ...)                                        \
  do {                                                                                  \
    if (__builtin_expect(!(cond), 0))                                                   \
      ::kinegrad::detail::throwError<::kinegrad::ExceptionType>(                        \
          ::kinegrad::detail::concat(__VA_ARGS__));                                     \
  } while (false)

/// Unconditionally throws `ExceptionType` with the streamed message.
#define KINEGRAD_THROW(ExceptionType, ...) \
  ::kinegrad::detail::throwError<::kinegrad::ExceptionType>(::kinegrad::detail::concat(__VA_ARGS__))

#if defined(KINEGRAD_ASSERT_THROWS)
#define KINEGRAD_ASSERT(cond, ...) KINEGRAD_CHECK(cond, Error, "assertion failed: " #cond ": ", __VA_ARGS__)
#elif defined(NDEBUG)
#define KINEGRAD_ASSERT(cond, ...) ((void)0)
#else
#include <cassert>
#define KINEGRAD_ASSERT(cond, ...) assert(cond)
#endif
