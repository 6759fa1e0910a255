#pragma once
// The terminal side of a job: a progress bar with rate and ETA on a terminal
// (plain lines otherwise), and Ctrl-C, SIGTERM and SIGHUP turned into a stop
// request.

#include <chrono>
#include <string>

#include "core/util/progress.h"

namespace stun::cli {

// Installs the handler of SIGINT, SIGTERM and SIGHUP: stop_requested()
// turns true on the first (the job stops at its next check, saving what
// --resume needs and removing its temporaries); a second one exits at once.
void install_interrupt_handler();
bool stop_requested();
// The signal that asked to stop (0: none), and its name ("SIGTERM").
int stop_signal();
const char* signal_name(int sig);

// A JobContext that reports nothing and stops on Ctrl-C (a data-parallel
// job's ranks other than 0).
JobContext quiet_context();

class TerminalProgress {
 public:
  TerminalProgress();
  ~TerminalProgress();
  void update(const Progress& p);
  void finish();
  // A JobContext that reports here and stops on Ctrl-C.
  JobContext context();

 private:
  bool tty_;
  std::string stage_;
  std::chrono::steady_clock::time_point stage_start_, last_draw_;
  int last_percent_ = -1;
  bool line_open_ = false;
};

}  // namespace stun::cli
