#include "app/terminal.h"

#include <pthread.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>

namespace stun::cli {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

// SIGINT (Ctrl-C), SIGTERM (kill, timeout, systemd, a batch scheduler's
// first notice) and SIGHUP (the terminal closed) all ask the job to stop at
// its next check; a second one leaves at once.
extern "C" void on_stop_signal(int sig) {
  if (g_stop.exchange(true)) std::_Exit(128 + sig);
  g_signal.store(sig);
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 0 || s > 1e7) return "--:--";
  const int t = int(std::lround(s));
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%d:%02d:%02d", t / 3600, (t / 60) % 60, t % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%02d:%02d", t / 60, t % 60);
  }
  return buf;
}

}  // namespace

void install_interrupt_handler() {
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction action = {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;
    sigaction(sig, &action, nullptr);
  }
  // `stun` blocks them while it hands a command to stun-full: one that
  // arrived meanwhile is delivered now.
  sigset_t stops;
  sigemptyset(&stops);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&stops, sig);
  pthread_sigmask(SIG_UNBLOCK, &stops, nullptr);
}

bool stop_requested() { return g_stop.load(); }

int stop_signal() { return g_signal.load(); }

const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
    default:
      return "a signal";
  }
}

TerminalProgress::TerminalProgress() : tty_(::isatty(STDERR_FILENO) == 1) {}
TerminalProgress::~TerminalProgress() { finish(); }

void TerminalProgress::update(const Progress& p) {
  const auto now = std::chrono::steady_clock::now();
  if (p.stage != stage_) {
    finish();
    stage_ = p.stage;
    stage_start_ = now;
    last_percent_ = -1;
  }
  const double frac = p.total > 0 ? std::min(1.0, p.done / p.total) : 0.0;
  const int percent = int(frac * 100.0);
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  const double rate = elapsed > 0 ? p.done / elapsed : 0.0;
  const double eta = (rate > 0 && p.total > 0) ? (p.total - p.done) / rate : -1.0;
  if (tty_) {
    if (percent == last_percent_ && std::chrono::duration<double>(now - last_draw_).count() < 0.2 &&
        frac < 1.0) {
      return;
    }
    const int width = 30, filled = int(frac * width);
    std::fprintf(stderr, "\r%-10s [%s%s] %3d%%  %.0f/%.0f  %.1f/s  ETA %s%s%s ", stage_.c_str(),
                 std::string(size_t(filled), '#').c_str(),
                 std::string(size_t(width - filled), '.').c_str(), percent, p.done, p.total, rate,
                 format_duration(eta).c_str(), p.detail.empty() ? "" : "  ", p.detail.c_str());
    std::fflush(stderr);
    line_open_ = true;
  } else if (percent / 25 != last_percent_ / 25 || last_percent_ < 0) {
    std::fprintf(stderr, "%s: %d%% (%.0f/%.0f)%s%s\n", stage_.c_str(), percent, p.done, p.total,
                 p.detail.empty() ? "" : "  ", p.detail.c_str());
  }
  last_percent_ = percent;
  last_draw_ = now;
}

void TerminalProgress::finish() {
  if (line_open_) {
    std::fprintf(stderr, "\n");
    line_open_ = false;
  }
}

JobContext quiet_context() {
  JobContext ctx;
  ctx.stop = [] { return stop_requested(); };
  return ctx;
}

JobContext TerminalProgress::context() {
  JobContext ctx;
  ctx.progress = [this](const Progress& p) { update(p); };
  ctx.stop = [] { return stop_requested(); };
  return ctx;
}

}  // namespace stun::cli
