#include "app/full_binary.h"

#include <pthread.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "app/address_limit.h"
#include "app/terminal.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

std::vector<std::string>& arguments() {
  static std::vector<std::string> a;
  return a;
}

fs::path own_folder() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) return self.parent_path();
  return {};
}

}  // namespace

void remember_arguments(int argc, char** argv) { arguments().assign(argv, argv + argc); }

const std::vector<std::string>& remembered_arguments() { return arguments(); }

fs::path full_binary_path() {
  const fs::path dir = own_folder();
  if (dir.empty()) return {};
  std::error_code ec;
  for (const fs::path& candidate :
       {dir / "stun-full", dir.parent_path() / "libexec" / "stun" / "stun-full"}) {
    if (fs::is_regular_file(candidate, ec) && access(candidate.c_str(), X_OK) == 0)
      return candidate;
  }
  return {};
}

void run_in_full_binary(const std::string& what) {
  const fs::path full = full_binary_path();
  const fs::path dir = own_folder();
  if (full.empty()) {
    throw StunError(what +
                    " runs in stun-full (the part of stun with LibTorch and Qt), which is "
                    "neither beside this stun (" +
                    (dir / "stun-full").string() + ") nor in " +
                    (dir.parent_path() / "libexec" / "stun").string() +
                    "; reinstall, or run stun from its build folder");
  }
  std::vector<std::string> args = arguments();
  if (args.empty()) args.emplace_back("stun");
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // stun-full loads LibTorch and OpenBLAS at start: fit its threads to an
  // address-space limit now, or say what it needs (app/address_limit.h).
  fit_threads_to_address_limit(true, thread_count());
  // A stop signal (SIGINT, SIGTERM, SIGHUP) that arrives while stun-full
  // starts (LibTorch's initialisers take most of a second) stays pending
  // until stun-full has installed its handler, which unblocks them: it then
  // stops at its first check instead of dying mid-start.
  sigset_t stops, before;
  sigemptyset(&stops);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&stops, sig);
  pthread_sigmask(SIG_BLOCK, &stops, &before);
  if (stop_requested()) {  // asked to stop before the hand-over: nothing started
    pthread_sigmask(SIG_SETMASK, &before, nullptr);
    throw Cancelled();
  }
  execv(full.c_str(), argv.data());
  const int err = errno;
  pthread_sigmask(SIG_SETMASK, &before, nullptr);
  throw StunError("cannot start " + full.string() + " for " + what + ": " + errno_text(err));
}

bool display_available() {
  const char* platform = std::getenv("QT_QPA_PLATFORM");
  if (platform &&
      (std::strcmp(platform, "offscreen") == 0 || std::strcmp(platform, "minimal") == 0))
    return false;
  return std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY");
}

}  // namespace stun::cli
