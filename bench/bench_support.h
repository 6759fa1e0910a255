#pragma once
// What the benchmarks that run a PyTorch reference share: the interpreter
// and running a command for its output.

#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/util/error.h"

namespace stun::bench {

// The Python with python3-torch: $STUN_PYTHON, else Debian's.
inline std::string python() {
  const char* env = std::getenv("STUN_PYTHON");
  return env && *env ? env : "/usr/bin/python3";
}

// Runs a shell command and returns its standard output; throws StunError
// when it cannot start or exits non-zero.
inline std::string run(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw StunError("cannot run: " + cmd);
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  if (pclose(p) != 0) throw StunError("failed (exit status non-zero): " + cmd);
  return out;
}

}  // namespace stun::bench
