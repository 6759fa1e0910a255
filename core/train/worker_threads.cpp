#include "core/train/worker_threads.h"

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

namespace stun {

struct WorkerThreads::State {
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<std::function<void(const std::function<void()>&)>> queue;
  int threads = 0;
  int idle = 0;
};

WorkerThreads& WorkerThreads::shared() {
  // Never destroyed: its threads wait on it until the process ends.
  static WorkerThreads* pool = [] {
    auto* p = new WorkerThreads;
    p->state_ = std::make_shared<State>();
    return p;
  }();
  return *pool;
}

void WorkerThreads::post(std::function<void(const std::function<void()>&)> job) {
  std::shared_ptr<State> s = state_;
  bool grow = false;
  {
    std::lock_guard<std::mutex> lock(s->mutex);
    s->queue.push_back(std::move(job));
    // Every thread busy (or about to take an earlier job): one more thread.
    if (s->idle < int(s->queue.size())) {
      grow = true;
      ++s->threads;
    }
  }
  if (grow) {
    std::thread([s] {
      std::unique_lock<std::mutex> lock(s->mutex);
      bool counted = false;  // already counted idle by the last job's free_thread
      for (;;) {
        if (!counted) ++s->idle;
        s->cv.wait(lock, [&] { return !s->queue.empty(); });
        --s->idle;
        auto next = std::move(s->queue.front());
        s->queue.pop_front();
        lock.unlock();
        bool freed = false;
        next([&] {
          if (freed) return;
          std::lock_guard<std::mutex> g(s->mutex);
          ++s->idle;
          freed = true;
        });  // run() catches the job's exceptions for its future
        next = nullptr;
        lock.lock();
        counted = freed;
      }
    }).detach();
  }
  s->cv.notify_one();
}

int WorkerThreads::threads_started() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->threads;
}

}  // namespace stun
