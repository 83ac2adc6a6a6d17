#pragma once
// Thread control for the nn module: the thread count is an explicit argument
// (ConvWorkspace::num_threads), there is no global setting. Work is split over the batch with a static
// schedule, each thread accumulating into its own buffers that are summed in
// thread order afterwards: results are bit-identical for a fixed seed and a
// fixed thread count (no racy reductions), and differ only by float rounding
// between thread counts. With OpenMP (-fopenmp) the threads are OpenMP's; without it
// they are std::threads started per parallel op (the same static split, so the same
// results), so that a thread count means the same in every build.

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace kinegrad {
namespace nn {

/// The threads an nn op runs on for a requested count: `requested` > 0 as given,
/// 0 = OpenMP's maximum (without OpenMP: the hardware's thread count). The count is explicit: it comes
/// from ConvWorkspace::num_threads (KeypointAutoencoderOptions::num_threads for the
/// autoencoder), never from global state.
inline int resolveThreads(int requested) {
#ifdef _OPENMP
  return requested > 0 ? requested : omp_get_max_threads();
#else
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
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
  // Threads 1..nt-1 on std::threads, thread 0 on the caller; an exception in any of them is
  // rethrown here after all have joined (the first by thread index).
  std::vector<std::exception_ptr> errors(static_cast<size_t>(nt));
  auto run = [&](int t) {
    const int begin = int(std::ptrdiff_t(count) * t / nt);
    const int end = int(std::ptrdiff_t(count) * (t + 1) / nt);
    try {
      body(t, begin, end);
    } catch (...) {
      errors[static_cast<size_t>(t)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(nt - 1));
  for (int t = 1; t < nt; ++t) pool.emplace_back(run, t);
  run(0);
  for (std::thread& th : pool) th.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
#endif
}


}  // namespace nn
}  // namespace kinegrad
