#pragma once
// The one whole-file read every kinegrad reader uses (images, weights and
// detectors, URDF, transitions, virtual links): only a regular file of at most
// `max_bytes` is read, and its size is checked before anything is allocated, so
// a device (/dev/zero) is not read without end, a FIFO does not hang, and a
// folder is named as one. Errors are IoError, the message starting with `who`
// (e.g. "loadWeights(model.kgw)") or, when `who` is empty, with the path.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace detail {

/// The largest file readRegularFile accepts by default (1 GiB).
constexpr std::uint64_t kMaxReadFileBytes = std::uint64_t(1) << 30;

/// Reads the whole of `path` into a container of bytes (std::string or
/// std::vector of a 1-byte type). IoError for a missing, non-regular, too large
/// or unreadable file.
template <class Bytes = std::string>
Bytes readRegularFile(const std::string& path, const std::string& who = "",
                      std::uint64_t max_bytes = kMaxReadFileBytes) {
  static_assert(sizeof(typename Bytes::value_type) == 1, "readRegularFile reads bytes");
  namespace fs = std::filesystem;
  const std::string& w = who.empty() ? path : who;
  KINEGRAD_CHECK(path.find('\0') == std::string::npos, IoError, w.c_str(),
                 ": cannot open file for reading: the name contains a NUL byte");
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  KINEGRAD_CHECK(!ec && fs::exists(st), IoError, w, ": cannot open file for reading (missing?)");
  KINEGRAD_CHECK(fs::is_regular_file(st), IoError, w, ": cannot read: not a regular file (",
                 fs::is_directory(st) ? "a directory" : "a device, socket or pipe", ")");
  const std::uintmax_t size = fs::file_size(path, ec);
  KINEGRAD_CHECK(!ec, IoError, w, ": cannot determine the file size: ", ec.message());
  KINEGRAD_CHECK(size <= max_bytes, IoError, w, ": file is ", size, " bytes, more than the ", max_bytes,
                 " this reader accepts");
  std::ifstream in(path, std::ios::binary);
  KINEGRAD_CHECK(in.good(), IoError, w, ": cannot open file for reading (permission?)");
  Bytes bytes(static_cast<size_t>(size), typename Bytes::value_type(0));
  if (size > 0) in.read(reinterpret_cast<char*>(&bytes[0]), static_cast<std::streamsize>(size));
  KINEGRAD_CHECK(size == 0 || (!in.bad() && static_cast<std::uintmax_t>(in.gcount()) == size), IoError, w,
                 ": read error (the file shrank while being read?)");
  return bytes;
}

}  // namespace detail
}  // namespace kinegrad
