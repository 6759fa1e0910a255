#include "core/util/error.h"

namespace stun {

void fail_check(const char* expr, const char* file, int line, const std::string& msg) {
  throw std::logic_error(std::string("internal error at ") + file + ":" + std::to_string(line) +
                         ": check '" + expr + "' failed" + (msg.empty() ? "" : ": " + msg));
}

}  // namespace stun
