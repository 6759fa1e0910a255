#include "app/address_limit.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string>

#include "core/util/error.h"

namespace stun::cli {

namespace {

// Measured on Debian 12 (OpenBLAS 0.3.21, LibTorch 1.13): the smallest limit
// at which each binary starts is about base + per_thread * threads.
constexpr int64_t kLightBaseMiB = 96;
constexpr int64_t kFullBaseMiB = 720;
constexpr int64_t kPerThreadMiB = 136;

}  // namespace

int fit_threads_to_address_limit(bool full, int threads) {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return threads;
  const int64_t mib = int64_t(limit.rlim_cur >> 20);
  const int64_t base = full ? kFullBaseMiB : kLightBaseMiB;
  const int64_t fit = (mib - base) / kPerThreadMiB;
  if (fit < 1) {
    throw StunError("the address-space limit (ulimit -v) is " + std::to_string(mib) +
                    " MiB; this command needs at least " + std::to_string(base + kPerThreadMiB) +
                    " MiB to start (" + (full ? "LibTorch, and " : "") +
                    "OpenBLAS, which reserves 128 MiB per thread): raise it with 'ulimit -v', "
                    "e.g. to " +
                    std::to_string((base + 2 * kPerThreadMiB) << 10) + " (KiB)");
  }
  const int64_t cores = std::max<int64_t>(1, sysconf(_SC_NPROCESSORS_ONLN));
  int64_t wanted = threads > 0 ? threads : cores;
  // A thread count the user set for OpenMP or OpenBLAS is what starts.
  for (const char* name : {"OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"}) {
    if (const char* v = std::getenv(name)) {  // NOLINT(concurrency-mt-unsafe): one thread yet
      const int64_t n = std::atoll(v);
      if (n > 0) wanted = n;
      break;
    }
  }
  if (wanted <= fit) return threads;
  std::cerr << "stun: the address-space limit (ulimit -v) of " << mib << " MiB leaves room for "
            << fit << " BLAS thread" << (fit == 1 ? "" : "s") << " of the " << wanted
            << " asked for; using " << fit << "\n";
  const std::string n = std::to_string(fit);
  // NOLINTNEXTLINE(concurrency-mt-unsafe): the process has one thread yet
  setenv("OMP_NUM_THREADS", n.c_str(), 1);
  // NOLINTNEXTLINE(concurrency-mt-unsafe): the process has one thread yet
  setenv("OPENBLAS_NUM_THREADS", n.c_str(), 1);
  // NOLINTNEXTLINE(concurrency-mt-unsafe): the process has one thread yet
  setenv("STUN_MAX_THREADS", n.c_str(), 1);
  return int(fit);
}

std::string address_limit_note() {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return {};
  return "; the address-space limit (ulimit -v) is " + std::to_string(limit.rlim_cur >> 20) +
         " MiB: raise it, or use fewer --threads or a smaller --batch";
}

int max_threads(int threads) {
  const char* cap = std::getenv("STUN_MAX_THREADS");
  const int64_t n = cap ? std::atoll(cap) : 0;
  if (n <= 0) return threads;
  return threads > 0 ? int(std::min<int64_t>(threads, n)) : int(n);
}

}  // namespace stun::cli
