#pragma once
// Two error channels (architecture.md): StunError carries a message a user can
// act on and is caught at the CLI/GUI boundary; STUN_CHECK guards invariants
// of the program itself and reports file:line.

#include <stdexcept>
#include <string>

namespace stun {

// Bad input: a file, an option or a value the user can fix.
class StunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The user asked a job to stop (Ctrl-C, Cancel).
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

// The system's message for an errno value, e.g. "No such file or directory".
// Thread-safe, unlike std::strerror.
std::string errno_text(int err);

[[noreturn]] void fail_check(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace stun

#define STUN_CHECK(cond, msg)                                          \
  do {                                                                 \
    if (!(cond)) ::stun::fail_check(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)
