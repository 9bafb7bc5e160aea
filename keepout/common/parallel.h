#pragma once

// The one fork-join helper of the library: selection, stereo, the point-set volume, the Poisson
// solver and the study all split their work with it, sized from the machine. Threads are
// std::thread (ThreadSanitizer sees every hand-over; OpenCV's pool is TBB, which it cannot).
// Never on the haptic thread: starting threads allocates.

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace keepout {

/// The cores this process may run on (its CPU affinity, so `taskset` and container limits
/// count), at least 1.
int MachineThreads() noexcept;

/// `requested` threads, or the machine's when it is 0 or less; never more than `most`.
inline int ResolveThreads(int requested, int most = 1 << 10) noexcept {
  return std::clamp(requested > 0 ? requested : MachineThreads(), 1, std::max(1, most));
}

namespace parallel_internal {

// Runs each of tasks(0), ..., tasks(n - 1) on its own thread, task 0 on the calling one; joins
// them all, then rethrows the first exception any of them threw.
template <typename Task>
void RunTasks(int n, const Task& task) {
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto guarded = [&](int i) {
    try {
      task(i);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  workers.reserve(static_cast<std::size_t>(std::max(0, n - 1)));
  for (int i = 1; i < n; ++i) workers.emplace_back(guarded, i);
  guarded(0);
  for (std::thread& worker : workers) worker.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace parallel_internal

/// body(part, begin, end) over [0, count) split into `parts` contiguous ranges of nearly equal
/// size (part 0 on the calling thread, in order of the index within each part). For work whose
/// parts write their own outputs, merged afterwards in part order (deterministic whatever the
/// thread count). Rethrows the first exception after every part has finished.
template <typename Body>
void ForEachPart(int parts, std::size_t count, const Body& body) {
  parts = std::max(1, parts);
  parallel_internal::RunTasks(parts, [&](int part) {
    const std::size_t p = static_cast<std::size_t>(part), n = static_cast<std::size_t>(parts);
    body(part, count * p / n, count * (p + 1) / n);
  });
}

/// body(i) for every i in [0, count), taken in chunks of `chunk` by `threads` threads (the
/// calling thread one of them) as each finishes its last: for items of uneven cost. body must be
/// safe to call concurrently for different i. After an exception no new chunk is started; the
/// first is rethrown once every thread has stopped.
template <typename Body>
void ParallelFor(int threads, std::size_t count, std::size_t chunk, const Body& body) {
  chunk = std::max<std::size_t>(1, chunk);
  threads = static_cast<int>(std::clamp<std::size_t>((count + chunk - 1) / chunk, 1,
                                                     static_cast<std::size_t>(std::max(1, threads))));
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  parallel_internal::RunTasks(threads, [&](int /*thread*/) {
    try {
      for (std::size_t begin; !failed.load(std::memory_order_relaxed) &&
                              (begin = next.fetch_add(chunk, std::memory_order_relaxed)) < count;) {
        const std::size_t end = std::min(count, begin + chunk);
        for (std::size_t i = begin; i < end; ++i) body(i);
      }
    } catch (...) {
      failed.store(true, std::memory_order_relaxed);
      throw;
    }
  });
}

}  // namespace keepout
