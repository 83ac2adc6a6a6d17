#pragma once
// Thread control for the nn module: the thread count is an explicit argument
// (ConvWorkspace::num_threads), there is no global setting. Work is split over the batch with a static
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

/// The threads an nn op runs on for a requested count: `requested` > 0 as given,
/// 0 = OpenMP's maximum (always 1 without OpenMP). The count is explicit: it comes
/// from ConvWorkspace::num_threads (KeypointAutoencoderOptions::num_threads for the
/// autoencoder), never from global state.
inline int resolveThreads(int requested) {
#ifdef _OPENMP
  return requested > 0 ? requested : omp_get_max_threads();
#else
  (void)requested;
  return 1;
#endif
}

namespace detail {
/// Eigen's own GEMM threads off for the duration of an nn op, restored after: the
/// nn module threads over the batch itself, so "1 thread" really means one core.
class EigenSingleThreaded {
 public:
  EigenSingleThreaded() : previous_(Eigen::nbThreads()) {
    if (previous_ != 1) Eigen::setNbThreads(1);
  }
  ~EigenSingleThreaded() {
    if (previous_ != 1) Eigen::setNbThreads(previous_);
  }
  EigenSingleThreaded(const EigenSingleThreaded&) = delete;
  EigenSingleThreaded& operator=(const EigenSingleThreaded&) = delete;

 private:
  int previous_;
};
}  // namespace detail

/// Below this many multiply-adds per thread a parallel region costs more than it saves.
constexpr double kMinWorkPerThread = 2e5;

/// Threads parallelChunks uses for `count` items of total cost `work` (`threads` as in resolveThreads).
inline int chunkThreads(int threads, int count, double work) {
  const int by_work = int(std::min(1e6, work / kMinWorkPerThread));
  return std::max(1, std::min({resolveThreads(threads), count, by_work}));
}

/// Runs body(thread, begin, end) over [0, count) split in contiguous static
/// chunks, on min(resolveThreads(threads), count) threads. The nn module does its
/// own threading, so Eigen's GEMM threads are 1 while the op runs (restored after).
/// `work` (e.g. multiply-adds) limits the threads to one per
/// kMinWorkPerThread units, so tiny ops do not pay for a parallel region.
template <class Body>
void parallelChunks(int threads, int count, double work, Body&& body) {
  detail::EigenSingleThreaded eigen_single_threaded;
  const int nt = chunkThreads(threads, count, work);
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
