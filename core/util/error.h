#pragma once
// Two error channels (docs/architecture.md "Errors and files"): StunError
// carries a message a user can act on and is caught at the CLI/GUI boundary;
// STUN_CHECK guards invariants of the program itself and reports file:line.

#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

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
// A failed comparison check: the expression and the values of both sides.
[[noreturn]] void fail_check_op(const char* expr, const std::string& lhs, const std::string& rhs,
                                const char* file, int line, const std::string& msg);

namespace detail {

// Whether `out << v` compiles, and whether T is a range (begin(), end()).
template <class T, class = void>
struct Printable : std::false_type {};
template <class T>
struct Printable<T,
                 std::void_t<decltype(std::declval<std::ostream&>() << std::declval<const T&>())>>
    : std::true_type {};

template <class T, class = void>
struct Range : std::false_type {};
template <class T>
struct Range<T, std::void_t<decltype(std::declval<const T&>().begin()),
                            decltype(std::declval<const T&>().end())>> : std::true_type {};

// A checked operand as the failure message shows it ("3", "true", "[4, 128]").
template <class T>
std::string check_operand(const T& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_same_v<T, char> || std::is_same_v<T, signed char> ||
                       std::is_same_v<T, unsigned char>) {
    return std::to_string(int(v));
  } else if constexpr (Printable<T>::value) {
    std::ostringstream out;
    out << v;
    return out.str();
  } else if constexpr (Range<T>::value) {
    std::string out = "[";
    for (const auto& x : v) out += (out.size() > 1 ? ", " : "") + check_operand(x);
    return out + "]";
  } else {
    return "(a value that cannot be printed)";
  }
}

}  // namespace detail
}  // namespace stun

#define STUN_CHECK(cond, msg)                                          \
  do {                                                                 \
    if (!(cond)) ::stun::fail_check(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)

// Comparison checks that print both sides when they fail, in the manner of
// COLMAP's THROW_CHECK_*: STUN_CHECK_EQ(a.rows, b.rows, "widths") fails with
// "check 'a.rows == b.rows' failed (3 vs 4): widths". Each operand is
// evaluated once.
#define STUN_CHECK_OP(op, a, b, msg)                                                          \
  do {                                                                                        \
    const auto& stun_check_a_ = (a);                                                          \
    const auto& stun_check_b_ = (b);                                                          \
    if (!(stun_check_a_ op stun_check_b_))                                                    \
      ::stun::fail_check_op(#a " " #op " " #b, ::stun::detail::check_operand(stun_check_a_),  \
                            ::stun::detail::check_operand(stun_check_b_), __FILE__, __LINE__, \
                            (msg));                                                           \
  } while (0)
#define STUN_CHECK_EQ(a, b, msg) STUN_CHECK_OP(==, a, b, msg)
#define STUN_CHECK_NE(a, b, msg) STUN_CHECK_OP(!=, a, b, msg)
#define STUN_CHECK_LT(a, b, msg) STUN_CHECK_OP(<, a, b, msg)
#define STUN_CHECK_LE(a, b, msg) STUN_CHECK_OP(<=, a, b, msg)
#define STUN_CHECK_GT(a, b, msg) STUN_CHECK_OP(>, a, b, msg)
#define STUN_CHECK_GE(a, b, msg) STUN_CHECK_OP(>=, a, b, msg)
