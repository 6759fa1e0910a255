#pragma once
// The tests' one way to assert a clear error: the expression throws a
// StunError whose message names the file (or folder) at fault and says what
// is wrong.

#include <QtTest>

#include <functional>
#include <string>

#include "core/util/error.h"

namespace stun::testing {

// The message of the StunError `fn` throws, or "" when it returns normally.
inline std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const StunError& e) {
    return e.what();
  }
  return {};
}

}  // namespace stun::testing

// `expr` throws a StunError naming `name` and containing `part`.
#define EXPECT_STUN_ERROR(expr, name, part)                                      \
  do {                                                                           \
    const std::string msg_ = ::stun::testing::error_of([&] { expr; });           \
    const std::string name_ = (name);                                            \
    QVERIFY2(!msg_.empty(), "no StunError thrown");                              \
    QVERIFY2(msg_.find(name_) != std::string::npos,                              \
             ("does not name '" + name_ + "': " + msg_).c_str());                \
    QVERIFY2(msg_.find(part) != std::string::npos,                               \
             ("does not mention '" + std::string(part) + "': " + msg_).c_str()); \
  } while (0)

// The same, with the message starting with `name` ("FILE: problem").
#define EXPECT_STUN_ERROR_AT(expr, name, part)                                                     \
  do {                                                                                             \
    const std::string msg_ = ::stun::testing::error_of([&] { expr; });                             \
    const std::string name_ = (name);                                                              \
    QVERIFY2(!msg_.empty(), "no StunError thrown");                                                \
    QVERIFY2(msg_.rfind(name_, 0) == 0, ("does not start with '" + name_ + "': " + msg_).c_str()); \
    QVERIFY2(msg_.find(part) != std::string::npos,                                                 \
             ("does not mention '" + std::string(part) + "': " + msg_).c_str());                   \
  } while (0)
