#include "core/util/threads.h"

#include <ATen/Parallel.h>
#include <omp.h>

#include <thread>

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

}  // namespace stun
