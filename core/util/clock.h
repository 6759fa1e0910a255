#pragma once
// Elapsed wall time, for the stage and phase timings jobs report.

#include <chrono>

namespace stun {

// Seconds since `t0` on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace stun
