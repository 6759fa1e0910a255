#pragma once
// One place that sets how many threads the numeric libraries use. LibTorch on
// this platform starts at one thread, so the CLI always calls this. Torch-free:
// LibTorch's pool follows through a listener (use_thread_count_in_torch() in
// core/model/device_choice.h), so the light `stun` never loads LibTorch.

namespace stun {

// Sets OpenMP's thread count (OpenBLAS's too: it is the OpenMP build) and
// tells every listener. n <= 0 means all cores. Returns the count in effect.
int set_thread_count(int n);

// The count in effect: the last one set, else OpenMP's default.
int thread_count();

// Calls `fn` with every later count, and with the current one now if a
// count was set. Registering the same function twice registers it once.
void add_thread_count_listener(void (*fn)(int));

// Number of hardware threads.
int hardware_threads();

// Makes glibc's malloc keep freed memory for reuse instead of handing it back
// to the kernel. By default it serves blocks above its mmap threshold with
// fresh mappings and trims the heap's top whenever enough is free, so every
// training step's activations fault in new zero-filled pages: on the demo's
// teacher that was a fifth of the CPU time in the kernel, and keeping the
// memory made an epoch 1.7x faster with identical results (docs/benchmarks.md,
// "Where a train-teacher epoch goes"). Raising the threshold to its maximum
// (32 MiB) is not enough at 200 px, where one activation is hundreds of MB:
// the main heap serves every block (M_MMAP_MAX 0), which made a ResNet-50
// student step 2x faster in PyTorch and here alike (bench_train). The cost
// is that the process keeps its peak heap.
// Call once, first thing in main(). Returns false where it cannot (not glibc).
bool keep_freed_memory();

}  // namespace stun
