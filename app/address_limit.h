#pragma once
// An address-space limit (ulimit -v, RLIMIT_AS), as shared clusters set:
// OpenBLAS reserves 128 MiB per thread when it is loaded and, when the limit
// leaves no room for that, retries forever. Before the BLAS is loaded (the
// light binary loads it lazily, app/lazy_blas.cpp; stun-full is exec'd with
// it), the thread count it starts with is fitted to the limit, or the
// program stops with a message that names the limit and what it needs.

#include <string>

namespace stun::cli {

// `full`: the command runs in stun-full (LibTorch, Qt). `threads`: the
// threads asked for (0: all cores). Without a limit, does nothing and
// returns `threads`. With one, sets OMP_NUM_THREADS, OPENBLAS_NUM_THREADS and
// STUN_MAX_THREADS (which stun-full obeys, max_threads()) to the threads that
// fit, saying so on stderr when that is fewer than asked, and returns them;
// throws StunError when not even one fits. Call while the process has one
// thread.
int fit_threads_to_address_limit(bool full, int threads);

// "; the address-space limit (ulimit -v) is N MiB: raise it" when there is
// one, else "" (for an out-of-memory message).
std::string address_limit_note();

// `threads` (0: all cores) capped at STUN_MAX_THREADS when set.
int max_threads(int threads);

}  // namespace stun::cli
