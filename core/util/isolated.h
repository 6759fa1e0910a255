#pragma once
// Untrusted files whose parser is not ours (libmatio, the HDF5 library) are
// first read in a forked child process, under an address-space and a time
// limit. A crash, a runaway allocation or a hang inside the library then
// becomes a clear error in the parent, and stun (or the GUI) survives it.
// docs/formats.md (its opening notes) says which readers use it.

#include <cstdint>
#include <functional>
#include <string>

namespace stun {

struct IsolationLimits {
  // Address space the child may add to what it inherits from the parent.
  uint64_t extra_memory_bytes = uint64_t(2) << 30;
  int seconds = 120;
};

// Runs `probe` in a child process. Returns when it finished without an
// exception. Throws StunError with `file` and the reason otherwise: the
// child's own StunError message, or "reading it crashed <library> (signal
// ...)", "... needed more than N MB", "... took longer than N s". Where
// fork() is unavailable or fails, `probe` runs in this process.
void run_isolated(const std::string& file, const std::string& library,
                  const std::function<void()>& probe, const IsolationLimits& limits = {});

// True in the child process of run_isolated(): a reader that isolates
// itself calls its own body directly there.
bool in_isolated_child();

}  // namespace stun
