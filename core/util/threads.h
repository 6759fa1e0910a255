#pragma once
// One place that sets how many threads the numeric libraries use. LibTorch on
// this platform starts at one thread, so the CLI always calls this.

namespace stun {

// Sets LibTorch's intra-op and OpenMP thread counts. n <= 0 means all cores.
// Returns the count in effect.
int set_thread_count(int n);

// The count in effect (LibTorch's view).
int thread_count();

// Number of hardware threads.
int hardware_threads();

}  // namespace stun
