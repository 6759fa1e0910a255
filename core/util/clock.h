#pragma once
// Elapsed wall time, for the stage and phase timings jobs report, and the
// time of day files record.

#include <chrono>
#include <ctime>
#include <string>

namespace stun {

// Seconds since `t0` on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Now, in UTC, as ISO 8601 ("2026-12-22T09:19:51Z"): a run file's
// `created`, an output folder's record.
inline std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace stun
