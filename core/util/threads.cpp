#include "core/util/threads.h"

#include <omp.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace stun {
namespace {

std::atomic<int> g_threads{0};  // 0: not set yet

std::mutex& listener_mutex() {
  static std::mutex m;
  return m;
}

std::vector<void (*)(int)>& listeners() {
  static std::vector<void (*)(int)> l;
  return l;
}

}  // namespace

int hardware_threads() {
  unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : int(n);
}

int set_thread_count(int n) {
  if (n <= 0) n = hardware_threads();
  omp_set_num_threads(n);
  g_threads = n;
  std::vector<void (*)(int)> fns;
  {
    std::lock_guard<std::mutex> lock(listener_mutex());
    fns = listeners();
  }
  for (auto* fn : fns) fn(n);
  return n;
}

int thread_count() {
  const int n = g_threads;
  return n > 0 ? n : omp_get_max_threads();
}

void add_thread_count_listener(void (*fn)(int)) {
  {
    std::lock_guard<std::mutex> lock(listener_mutex());
    for (auto* f : listeners())
      if (f == fn) return;
    listeners().push_back(fn);
  }
  if (g_threads > 0) fn(g_threads);
}

bool keep_freed_memory() {
#if defined(__GLIBC__)
  // The largest mmap threshold glibc accepts on 64-bit (its
  // DEFAULT_MMAP_THRESHOLD_MAX); blocks below it come from the heap, which is
  // then never trimmed. Called once, at start-up, before any thread.
  // NOLINTNEXTLINE(concurrency-mt-unsafe)
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024) == 1;
  // NOLINTNEXTLINE(concurrency-mt-unsafe)
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, -1) == 1;
  // And no block of the main heap from mmap at all: above the threshold
  // every training step's activations (hundreds of MB at 200 px) would
  // otherwise come back as fresh pages that the kernel zero-fills, page by
  // page, each step. The heap keeps them instead, as PyTorch's caching
  // allocators do; its size stays at the run's peak.
  // NOLINTNEXTLINE(concurrency-mt-unsafe)
  const bool mmap_max_ok = mallopt(M_MMAP_MAX, 0) == 1;
  return mmap_ok && trim_ok && mmap_max_ok;
#else
  return false;
#endif
}

}  // namespace stun
