#pragma once
// kinegrad's exceptions and the boundary-check macro.
//
// Every error kinegrad raises derives from kinegrad::Error, so
// `catch (const kinegrad::Error&)` catches them all. Error is a
// std::runtime_error: bad arguments (SizeError, ValueError, LookupError) and
// file problems (FileError: malformed content; IoError: the disk or the
// operating system failed: cannot open, read, write or rename) share it.
// Checks at API boundaries are always on: they run once per call, not per
// scalar operation. Hot-path invariants use KINEGRAD_ASSERT, which compiles to
// nothing under NDEBUG unless KINEGRAD_ASSERT_THROWS is defined (tests define it).

#include <sstream>
#include <stdexcept>
#include <string>

#include "kinegrad/port.hpp"

namespace kinegrad {

/// Base class of all kinegrad errors.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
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

/// The operating system could not open, read, write, sync or rename a file
/// (missing file, missing folder, permissions, full disk). A FileError, so code
/// that catches FileError for "this file is unusable" keeps working.
class IoError : public FileError {
 public:
  using FileError::FileError;
};

/// A name (link, joint, frame, tensor) that does not exist.
class LookupError : public Error {
 public:
  using Error::Error;
};

namespace detail {

// Cold, out-of-line throw helpers keep the checking call sites small.
template <class E>
[[noreturn]] KINEGRAD_NOINLINE KINEGRAD_COLD inline void throwError(const std::string& msg) {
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
    if (KINEGRAD_UNLIKELY(!(cond)))                                                      \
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
