#pragma once
// Long-lived threads for the image loaders and the trainers' batch prefetch.
//
// Why not a thread per batch: the first ATen operation on a thread runs
// at::init_num_threads(), which in LibTorch 1.13 calls set_num_threads() and
// so re-creates the global pthreadpool (PThreadPool::set_thread_count). Its
// new worker then spins for about 20 ms on one of the two cores, beside the
// training step's OpenMP threads. With three fresh threads per batch (the
// prefetch and two loaders), that spinning took 12% of a `train-teacher`
// run's CPU samples and slowed its steps by a third (docs/benchmarks.md,
// "Where a train-teacher epoch goes"). A thread kept here meets that cost once.
//
// The pool grows when every thread is busy, so a task that waits for other
// tasks (a batch waiting for its loaders) never deadlocks; threads are never
// retired. Torch-free.

#include <functional>
#include <future>
#include <memory>
#include <type_traits>
#include <utility>

namespace stun {

class WorkerThreads {
 public:
  // The process's pool.
  static WorkerThreads& shared();

  // Runs `fn` on a pool thread; its result or exception arrives through the
  // future.
  // The thread counts itself free before the result is delivered, so a
  // caller that submits its next task on the result never makes the pool
  // grow.
  template <class F>
  auto run(F&& fn) -> std::future<decltype(fn())> {
    using R = decltype(fn());
    auto promise = std::make_shared<std::promise<R>>();
    std::future<R> result = promise->get_future();
    auto job = std::make_shared<std::decay_t<F>>(std::forward<F>(fn));
    post([promise, job](const std::function<void()>& free_thread) {
      try {
        if constexpr (std::is_void_v<R>) {
          (*job)();
          free_thread();
          promise->set_value();
        } else {
          R value = (*job)();
          free_thread();
          promise->set_value(std::move(value));
        }
      } catch (...) {
        free_thread();
        promise->set_exception(std::current_exception());
      }
    });
    return result;
  }

  // Threads started so far (for tests).
  int threads_started() const;

 private:
  WorkerThreads() = default;
  // `job` calls its argument once its work is done, before it delivers.
  void post(std::function<void(const std::function<void()>&)> job);
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace stun
