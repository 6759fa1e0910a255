#pragma once
// The process's resident memory, for benchmarks that report what a stage
// needs (Linux: /proc/self/status and /proc/self/clear_refs).

#include <cstdint>

namespace stun {

// Resident set size now, in bytes (0 where unknown).
int64_t current_rss_bytes();

// The peak resident set size since the process began or since the last
// reset_peak_rss(), in bytes (getrusage's lifetime peak where /proc is absent).
int64_t peak_rss_bytes();

// Resets the peak to the current resident size, so that peak_rss_bytes()
// then measures the stage that follows. Returns false where the kernel
// does not support it (before Linux 4.0); the peak then keeps its history.
bool reset_peak_rss();

}  // namespace stun
