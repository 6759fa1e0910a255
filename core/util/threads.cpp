#include "core/util/threads.h"

#include <ATen/Parallel.h>
#include <omp.h>

#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace stun {

int hardware_threads() {
  unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : int(n);
}

int set_thread_count(int n) {
  if (n <= 0) n = hardware_threads();
  at::set_num_threads(n);
  omp_set_num_threads(n);
  return at::get_num_threads();
}

int thread_count() { return at::get_num_threads(); }

bool keep_freed_memory() {
#if defined(__GLIBC__)
  // The largest mmap threshold glibc accepts on 64-bit (its
  // DEFAULT_MMAP_THRESHOLD_MAX); blocks below it come from the heap, which is
  // then never trimmed.
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, -1) == 1;
  return mmap_ok && trim_ok;
#else
  return false;
#endif
}

}  // namespace stun
