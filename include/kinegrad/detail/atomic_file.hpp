#pragma once
// The one atomic file write every kinegrad writer uses (images, data-set index,
// weights, virtual links): a crash or a failed write leaves either the old file
// or the new one at `path`, never half of one, and never a stray temporary.
//
// 1. The bytes go to a temporary in the same folder (so the rename cannot cross
//    file systems) named "<path>.tmp.<pid>.<n>.<salt>": the process id, a
//    per-process atomic counter and a per-process salt make it unique per
//    process, thread and call, so concurrent writers of one path never collide.
// 2. The temporary is flushed and, where the platform has fsync (POSIX), synced.
// 3. It is renamed over `path` (atomic on POSIX; std::rename elsewhere).
// On any failure the temporary is removed and IoError is thrown, its message
// starting with `who` (e.g. "saveWeights(model.kgw)") or else with the path.
//
// POSIX calls (getpid, open, write, fsync) are confined to this header, behind
// __has_include guards, with a portable std::FILE fallback.

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>
#include <system_error>
#include <utility>

#include "kinegrad/errors.hpp"

#if defined(__has_include)
#if __has_include(<unistd.h>) && __has_include(<fcntl.h>)
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>
#define KINEGRAD_DETAIL_HAVE_POSIX_FILES 1
#endif
#endif
#if !defined(KINEGRAD_DETAIL_HAVE_POSIX_FILES)
#define KINEGRAD_DETAIL_HAVE_POSIX_FILES 0
#if defined(_WIN32)
#include <process.h>
#endif
#endif

namespace kinegrad {
namespace detail {

inline long processId() {
#if KINEGRAD_DETAIL_HAVE_POSIX_FILES
  return static_cast<long>(::getpid());
#elif defined(_WIN32)
  return static_cast<long>(::_getpid());
#else
  return 0;  // the salt below still separates processes
#endif
}

/// A name for the temporary of `path`, unique per process, thread and call.
inline std::string uniqueTemporaryPath(const std::string& path) {
  static std::atomic<std::uint64_t> counter{0};
  // Salt: the start time of the first write in this process, so that two
  // processes with the same pid (containers, pid reuse) still differ.
  static const std::uint64_t salt =
      static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
      (reinterpret_cast<std::uintptr_t>(&counter) >> 4);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%08llx", static_cast<unsigned long long>(salt & 0xffffffffULL));
  return path + ".tmp." + std::to_string(processId()) + "." + std::to_string(counter.fetch_add(1)) + "." + hex;
}

/// True when `name` (a file name without folder) is a temporary of uniqueTemporaryPath for a
/// file called `base` whose writing process is gone (POSIX: kill(pid, 0) says ESRCH). A
/// temporary of a live process, or of this one, is never stale.
inline bool isStaleTemporary(const std::string& name, const std::string& base) {
  const std::string prefix = base + ".tmp.";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return false;
  long pid = 0;
  size_t i = prefix.size();
  for (; i < name.size() && name[i] >= '0' && name[i] <= '9' && pid < 100000000L; ++i) pid = pid * 10 + (name[i] - '0');
  if (i == prefix.size() || i >= name.size() || name[i] != '.' || pid == processId()) return false;
#if KINEGRAD_DETAIL_HAVE_POSIX_FILES
  return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
#else
  return false;
#endif
}

/// Removes the temporaries of `path` left by writers that were killed mid-write (see
/// isStaleTemporary). Best effort: errors are ignored. Linear in the folder's entries, so the
/// single-file writers (weights, virtual links, CSV) call it once per save.
inline void removeStaleTemporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string base = p.filename().string();
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (isStaleTemporary(it->path().filename().string(), base)) stale.push_back(it->path());
  for (const fs::path& s : stale) fs::remove(s, ec);
}

/// An advisory lock on `lock_path`, held for the object's lifetime; the OS releases it when the
/// process dies, so a killed writer or reader never leaves it held (POSIX flock; elsewhere a
/// no-op).
/// - `Exclusive` creates the file if needed: it serialises the writers of one data-set folder.
/// - `SharedIfPresent` opens an existing file read-only (so read-only folders still read) and
///   takes a shared lock: readers of a folder exclude its writers, not each other. When the file
///   does not exist (no writer has run there) no lock is taken, and held() is false.
class FileLock {
 public:
  enum class Mode { Exclusive, SharedIfPresent };
  explicit FileLock(const std::string& lock_path, Mode mode = Mode::Exclusive) {
#if KINEGRAD_DETAIL_HAVE_POSIX_FILES
    const bool shared = mode == Mode::SharedIfPresent;
    fd_ = shared ? ::open(lock_path.c_str(), O_RDONLY) : ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd_ < 0 && shared) return;  // absent or unreadable: the reader falls back to retrying
    KINEGRAD_CHECK(fd_ >= 0, IoError, lock_path, ": cannot open the lock file: ", errnoMessageOf(errno));
    while (::flock(fd_, shared ? LOCK_SH : LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      if (shared) return;
      KINEGRAD_THROW(IoError, lock_path, ": cannot lock: ", errnoMessageOf(err));
    }
#else
    (void)lock_path;
    (void)mode;
#endif
  }
  ~FileLock() {
#if KINEGRAD_DETAIL_HAVE_POSIX_FILES
    if (fd_ >= 0) ::close(fd_);  // closing releases the flock
#endif
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  static std::string errnoMessageOf(int err) { return std::error_code(err, std::generic_category()).message(); }
  int fd_ = -1;
};

inline std::string errnoMessage(int err) { return std::error_code(err, std::generic_category()).message(); }

/// Writes `size` bytes to a new temporary file next to `path`, flushed to disk, and returns its
/// name; commitTemporary then renames it over `path`. Throws IoError (the temporary removed).
inline std::string writeTemporary(const std::string& path, const void* data, std::size_t size, const std::string& who = "") {
  const std::string prefix = who.empty() ? path : who;
  const std::string tmp = uniqueTemporaryPath(path);
  const char* bytes = static_cast<const char*>(data);
  bool ok = true;
  std::string reason;
#if KINEGRAD_DETAIL_HAVE_POSIX_FILES
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  KINEGRAD_CHECK(fd >= 0, IoError, prefix, ": cannot open temporary file '", tmp,
                 "' for writing (does the folder exist?): ", errnoMessage(errno));
  std::size_t done = 0;
  while (ok && done < size) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      reason = "write error (disk full?): " + errnoMessage(errno);
    } else {
      done += static_cast<std::size_t>(n);
    }
  }
  if (ok && ::fsync(fd) != 0) {
    ok = false;
    reason = "fsync failed: " + errnoMessage(errno);
  }
  if (::close(fd) != 0 && ok) {
    ok = false;
    reason = "close failed: " + errnoMessage(errno);
  }
#else
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  KINEGRAD_CHECK(f != nullptr, IoError, prefix, ": cannot open temporary file '", tmp,
                 "' for writing (does the folder exist?)");
  ok = (size == 0 || std::fwrite(bytes, 1, size, f) == size) && std::fflush(f) == 0;
  if (!ok) reason = "write error (disk full?)";
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    reason = "close failed";
  }
#endif
  if (!ok) {
    std::remove(tmp.c_str());
    KINEGRAD_THROW(IoError, prefix, ": writing '", tmp, "' failed: ", reason);
  }
  return tmp;
}

/// Renames the temporary `tmp` (from writeTemporary) over `path`. Throws IoError (tmp removed).
inline void commitTemporary(const std::string& tmp, const std::string& path, const std::string& who = "") {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    KINEGRAD_THROW(IoError, who.empty() ? path : who, ": cannot rename the temporary file '", tmp, "' to '", path,
                   "': ", errnoMessage(err));
  }
}

/// Writes `size` bytes atomically to `path` (see the file comment). Throws IoError.
inline void writeFileAtomic(const std::string& path, const void* data, std::size_t size, const std::string& who = "") {
  commitTemporary(writeTemporary(path, data, size, who), path, who);
}

/// Writes several files as one: every file goes to its temporary first, and only when all of
/// them are written and flushed are they renamed into place. If one cannot be written, no file
/// is touched (the temporaries are removed), so existing files under those names survive a
/// failed write. (A rename failing after the first one succeeded, e.g. a file system going
/// read-only between the renames, leaves the earlier files replaced.) Throws IoError.
inline void writeFilesAtomic(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> tmps;
  try {
    for (const auto& [path, bytes] : files) {
      removeStaleTemporaries(path);  // left by a killed earlier write
      tmps.push_back(writeTemporary(path, bytes.data(), bytes.size()));
    }
  } catch (...) {
    for (const std::string& t : tmps) std::remove(t.c_str());
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      commitTemporary(tmps[i], files[i].first);
    } catch (...) {
      for (std::size_t k = i + 1; k < tmps.size(); ++k) std::remove(tmps[k].c_str());
      throw;
    }
  }
}

inline void writeFileAtomic(const std::string& path, const std::string& text, const std::string& who = "") {
  writeFileAtomic(path, text.data(), text.size(), who);
}

}  // namespace detail
}  // namespace kinegrad
