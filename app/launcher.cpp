#include "app/launcher.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "app/full_binary.h"
#include "app/terminal.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace stun::cli {
namespace {

// A port on 127.0.0.1 that nothing listens on now ($MASTER_PORT when set).
int free_port() {
  if (const char* p = std::getenv("MASTER_PORT"); p && *p) return std::atoi(p);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw StunError("--nproc: cannot open a socket: " + errno_text(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const int err = errno;
    ::close(fd);
    throw StunError("--nproc: cannot find a free port on 127.0.0.1: " + errno_text(err));
  }
  ::close(fd);
  return ntohs(addr.sin_port);
}

// The command line of a rank: this one without --nproc, with --threads.
std::vector<std::string> rank_arguments(int threads) {
  const auto& all = remembered_arguments();
  std::vector<std::string> out;
  bool threads_given = false;
  for (size_t i = 0; i < all.size(); ++i) {
    const std::string& a = all[i];
    if (a == "--nproc") {
      ++i;  // and its value
      continue;
    }
    if (a.rfind("--nproc=", 0) == 0) continue;
    if (a == "--threads" || a.rfind("--threads=", 0) == 0) threads_given = true;
    out.push_back(a);
  }
  if (!threads_given) {
    out.push_back("--threads");
    out.push_back(std::to_string(threads));
  }
  return out;
}

std::string how_it_ended(int status) {
  if (WIFSIGNALED(status))
    return std::string("was killed by ") + strsignal(WTERMSIG(status)) + " (signal " +
           std::to_string(WTERMSIG(status)) + ")";
  return "exited with status " + std::to_string(WEXITSTATUS(status));
}

int exit_code(int status) {
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
}

}  // namespace

void show_dist_defaults(CLI::App& cmd) {
  cmd.get_option("--nproc")->default_str("0: no launcher");
  cmd.get_option("--dist-url")->default_str("env:// when $WORLD_SIZE is set");
  cmd.get_option("--rank")->default_str("$RANK");
  cmd.get_option("--world-size")->default_str("$WORLD_SIZE, else one process");
}

void refuse_distributed_environment(const std::string& command) {
  const char* world = std::getenv("WORLD_SIZE");
  if (!world || !*world || std::string(world) == "1") return;
  throw StunError(command + " runs in one process, but $WORLD_SIZE is " + std::string(world) +
                  ": it would run once per rank into the same folder. Distribute its training "
                  "and embedding commands instead (docs/commands/distributed.md), or unset "
                  "$WORLD_SIZE");
}

int launch_local_ranks(int nproc, double grace_seconds) {
  if (nproc < 1) throw StunError("--nproc must be at least 1");
  const int threads = std::max(1, thread_count() / nproc);
  const int port = free_port();
  const std::vector<std::string> args = rank_arguments(threads);
  std::vector<pid_t> pids(size_t(nproc), -1);
  for (int r = 0; r < nproc; ++r) {
    const pid_t pid = ::fork();
    if (pid < 0)
      throw StunError("--nproc: cannot start rank " + std::to_string(r) + ": " + errno_text(errno));
    if (pid == 0) {
      // Its own process group: a Ctrl-C reaches the launcher alone, which
      // passes it on once (a second one would end a rank at once).
      ::setpgid(0, 0);
      ::setenv("RANK", std::to_string(r).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(r).c_str(), 1);
      ::setenv("WORLD_SIZE", std::to_string(nproc).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(nproc).c_str(), 1);
      ::setenv("MASTER_ADDR", "127.0.0.1", 1);
      ::setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      std::vector<char*> argv;
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv("/proc/self/exe", argv.data());
      std::cerr << "stun: rank " << r << ": cannot start: " << errno_text(errno) << "\n";
      std::_Exit(127);
    }
    pids[size_t(r)] = pid;
  }
  // Wait for every rank. The first failure stops the others.
  int code = 0, running = nproc;
  bool stopping = false, forwarded = false;
  auto since_stop = std::chrono::steady_clock::now();
  while (running > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      int rank = -1;
      for (int r = 0; r < nproc; ++r)
        if (pids[size_t(r)] == pid) rank = r;
      if (rank < 0) continue;
      pids[size_t(rank)] = -1;
      --running;
      const bool failed = !WIFEXITED(status) || WEXITSTATUS(status) != 0;
      if (failed && code == 0) {
        code = exit_code(status);
        if (!stop_signal() && running > 0) {
          std::cerr << "stun: rank " << rank << " " << how_it_ended(status)
                    << "; stopping the other ranks\n";
        }
        if (running > 0 && !stopping) {
          stopping = true;
          since_stop = std::chrono::steady_clock::now();
          for (pid_t p : pids)
            if (p > 0) ::kill(p, SIGTERM);
        }
      }
      continue;
    }
    // A stop signal (Ctrl-C, a scheduler's SIGTERM) goes on to every rank.
    if (stop_signal() && !forwarded) {
      forwarded = true;
      for (pid_t p : pids)
        if (p > 0) ::kill(p, stop_signal());
    }
    if (stopping && std::chrono::steady_clock::now() - since_stop >
                        std::chrono::duration<double>(grace_seconds)) {
      for (pid_t p : pids)
        if (p > 0) ::kill(p, SIGKILL);
      stopping = false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return code;
}

}  // namespace stun::cli
