#pragma once
// Thread control for the nn module. Work is split over the batch with a static
// schedule, each thread accumulating into its own buffers that are summed in
// thread order afterwards: results are bit-identical for a fixed seed and a
// fixed thread count (no racy reductions), and differ only by float rounding
// between thread counts.

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace kinegrad {
namespace nn {

namespace detail {
inline int& configuredThreads() {
  static int n = 0;
  return n;
}
}  // namespace detail

/// Number of threads nn ops use (default: OpenMP's maximum, 1 without OpenMP).
inline int numThreads() {
#ifdef _OPENMP
  const int n = detail::configuredThreads();
  return n > 0 ? n : omp_get_max_threads();
#else
  return 1;
#endif
}

/// Sets the number of threads nn ops use; 0 restores the default.
inline void setNumThreads(int n) { detail::configuredThreads() = n < 0 ? 0 : n; }

/// Runs body(thread, begin, end) over [0, count) split in contiguous static
/// chunks, on min(numThreads(), count) threads. With one chunk it runs inline
/// and lets Eigen's GEMM use the threads instead (single-image inference).
template <class Body>
void parallelChunks(int count, Body&& body) {
  const int nt = std::max(1, std::min(numThreads(), count));
  if (nt == 1) {
    Eigen::setNbThreads(numThreads());
    body(0, 0, count);
    return;
  }
#ifdef _OPENMP
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int begin = int(std::ptrdiff_t(count) * t / nt);
    const int end = int(std::ptrdiff_t(count) * (t + 1) / nt);
    body(t, begin, end);
  }
#else
  body(0, 0, count);
#endif
}

/// Threads parallelChunks would use for `count` items.
inline int chunkThreads(int count) { return std::max(1, std::min(numThreads(), count)); }

}  // namespace nn
}  // namespace kinegrad
