#include "core/util/isolated.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>

#include "core/util/error.h"

namespace stun {
namespace {

// A signal's description ("Segmentation fault"): strsignal's text without
// its shared buffer, so safe from any thread.
std::string signal_text(int sig) {
  const char* d = sigdescr_np(sig);
  return d ? d : "unknown signal";
}

bool g_in_child = false;

// The process's current address-space size, from /proc/self/statm.
uint64_t current_address_space() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long long pages = 0;
  const int n = std::fscanf(f, "%llu", &pages);
  std::fclose(f);
  return n == 1 ? uint64_t(pages) * uint64_t(sysconf(_SC_PAGESIZE)) : 0;
}

void write_all(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += size_t(n);
  }
}

[[noreturn]] void child(int fd, const std::function<void()>& probe, const IsolationLimits& limits,
                        uint64_t base) {
  g_in_child = true;
  const uint64_t cap = base + limits.extra_memory_bytes;
  const struct rlimit as = {rlim_t(cap), rlim_t(cap)};
  setrlimit(RLIMIT_AS, &as);
  const struct rlimit core = {0, 0};
  setrlimit(RLIMIT_CORE, &core);  // a crash here is expected: no core dump
  alarm(unsigned(limits.seconds));
  int code = 0;
  try {
    probe();
  } catch (const StunError& e) {
    write_all(fd, std::string("E") + e.what());
    code = 1;
  } catch (const std::bad_alloc&) {
    write_all(fd, "M");
    code = 1;
  } catch (const std::exception& e) {
    write_all(fd, std::string("X") + e.what());
    code = 1;
  } catch (...) {
    write_all(fd, "X");
    code = 1;
  }
  ::close(fd);
  _exit(code);  // no atexit handlers, no stdio flush: the parent owns those
}

}  // namespace

bool in_isolated_child() { return g_in_child; }

void run_isolated(const std::string& file, const std::string& library,
                  const std::function<void()>& probe, const IsolationLimits& limits) {
  if (g_in_child) {
    probe();
    return;
  }
  int fds[2];
  if (pipe(fds) != 0) {
    probe();
    return;
  }
  const uint64_t base = current_address_space();
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    probe();
    return;
  }
  if (pid == 0) {
    ::close(fds[0]);
    child(fds[1], probe, limits, base);
  }
  ::close(fds[1]);
  std::string message;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (message.size() < 65536) message.append(buf, size_t(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGALRM)
      throw StunError(file + ": damaged: reading it with " + library + " took longer than " +
                      std::to_string(limits.seconds) + " s");
    throw StunError(file + ": damaged: reading it crashed " + library + " (signal " +
                    std::to_string(sig) + ", " + signal_text(sig) +
                    "); stun read it in a separate process and is unharmed");
  }
  if (!message.empty() && message[0] == 'E') throw StunError(message.substr(1));
  if (message == "M" || (WIFEXITED(status) && message.empty()))
    throw StunError(file + ": damaged: reading it with " + library + " needed more than " +
                    std::to_string(limits.extra_memory_bytes >> 20) +
                    " MB (sizes it declares are absurd)");
  throw StunError(file + ": damaged: " + library + " failed reading it" +
                  (message.size() > 1 ? ": " + message.substr(1) : std::string()));
}

}  // namespace stun
