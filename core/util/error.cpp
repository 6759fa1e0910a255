#include "core/util/error.h"

#include <cstring>

namespace stun {
namespace {

// strerror_r comes in two flavours: GNU's returns the message (possibly a
// static string, not the buffer), POSIX's fills the buffer and returns 0.
[[maybe_unused]] std::string message_of(const char* returned, const char*) { return returned; }
[[maybe_unused]] std::string message_of(int returned, const char* buffer) {
  return returned == 0 ? std::string(buffer) : "unknown error";
}

}  // namespace

std::string errno_text(int err) {
  char buffer[256] = {};
  return message_of(strerror_r(err, buffer, sizeof buffer), buffer);
}

void fail_check(const char* expr, const char* file, int line, const std::string& msg) {
  throw std::logic_error(std::string("internal error at ") + file + ":" + std::to_string(line) +
                         ": check '" + expr + "' failed" + (msg.empty() ? "" : ": " + msg));
}

void fail_check_op(const char* expr, const std::string& lhs, const std::string& rhs,
                   const char* file, int line, const std::string& msg) {
  throw std::logic_error(std::string("internal error at ") + file + ":" + std::to_string(line) +
                         ": check '" + expr + "' failed (" + lhs + " vs " + rhs + ")" +
                         (msg.empty() ? "" : ": " + msg));
}

}  // namespace stun
