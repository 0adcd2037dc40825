#pragma once
// Every core for an experiment, with the same result for any number of them. The work is a
// list of items 0..n-1 (a run, a block of episodes), each a function of its index alone: its
// own seeded stream, its own world, its own policies. Each item writes its own slot, and the
// caller merges the slots in index order, never in the order they finished, so that sums of
// doubles come out to the same bits with 1 thread or 64.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace sanrl::experiments {

// What --threads accepts.
inline constexpr std::size_t k_max_threads = 256;

// The machine's cores (std::thread::hardware_concurrency), at least 1, at most k_max_threads.
inline std::size_t default_threads() {
  return std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, k_max_threads);
}

// task(state, i) for every i in [0, n), on up to `threads` threads (the caller's one of them;
// 0 counts as 1), each thread with a state of its own from make_state() (a world, a policy:
// what an item uses but does not own). Items are taken in index order by whichever thread is
// free, so an item must not depend on what its thread ran before. When tasks throw, the rest
// are skipped and the exception of the lowest index is rethrown once all have stopped.
template <class MakeState, class Task>
void parallel_for(std::size_t n, std::size_t threads, MakeState&& make_state, Task&& task) {
  const std::size_t workers = std::min(std::max<std::size_t>(threads, 1), n);
  if (workers <= 1) {
    if (n == 0) return;
    auto state = make_state();
    for (std::size_t i = 0; i < n; ++i) task(state, i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::vector<std::exception_ptr> errors(n);
  std::mutex state_error_mutex;
  std::exception_ptr state_error;
  auto work = [&] {
    try {
      auto state = make_state();
      while (!failed.load(std::memory_order_relaxed)) {
        const std::size_t i = next.fetch_add(1);
        if (i >= n) return;
        try {
          task(state, i);
        } catch (...) {
          errors[i] = std::current_exception();
          failed = true;
        }
      }
    } catch (...) {  // make_state
      const std::scoped_lock lock(state_error_mutex);
      if (!state_error) state_error = std::current_exception();
      failed = true;
    }
  };
  {
    std::vector<std::jthread> pool;
    pool.reserve(workers - 1);
    for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work);
    work();
  }  // joined
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  if (state_error) std::rethrow_exception(state_error);
}

// task(i) for every i in [0, n), as above, with no state of the thread's own.
template <class Task>
void parallel_for(std::size_t n, std::size_t threads, Task&& task) {
  parallel_for(n, threads, [] { return 0; }, [&](int, std::size_t i) { task(i); });
}

// The results of task(i), i in [0, n), in index order.
template <class T, class Task>
std::vector<T> parallel_map(std::size_t n, std::size_t threads, Task&& task) {
  std::vector<T> out(n);
  parallel_for(n, threads, [&](std::size_t i) { out[i] = task(i); });
  return out;
}

// The results of task(state, i), i in [0, n), in index order, a state per thread.
template <class T, class MakeState, class Task>
std::vector<T> parallel_map(std::size_t n, std::size_t threads, MakeState&& make_state, Task&& task) {
  std::vector<T> out(n);
  parallel_for(n, threads, make_state, [&](auto& state, std::size_t i) { out[i] = task(state, i); });
  return out;
}

}  // namespace sanrl::experiments
