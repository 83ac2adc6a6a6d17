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

/// Below this many multiply-adds per thread a parallel region costs more than it saves.
constexpr double kMinWorkPerThread = 2e5;

/// Threads parallelChunks uses for `count` items of total cost `work`.
inline int chunkThreads(int count, double work) {
  const int byWork = int(std::min(1e6, work / kMinWorkPerThread));
  return std::max(1, std::min({numThreads(), count, byWork}));
}

/// Runs body(thread, begin, end) over [0, count) split in contiguous static
/// chunks, on min(numThreads(), count) threads. The nn module does its own
/// threading, so it sets Eigen's GEMM threads to 1 (a global Eigen setting):
/// "1 thread" then really means one core.
/// `work` (e.g. multiply-adds) limits the threads to one per
/// kMinWorkPerThread units, so tiny ops do not pay for a parallel region.
template <class Body>
void parallelChunks(int count, double work, Body&& body) {
  Eigen::setNbThreads(1);
  const int nt = chunkThreads(count, work);
  if (nt == 1) {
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


}  // namespace nn
}  // namespace kinegrad
