#pragma once
// The terminal side of a job: a progress bar with rate and ETA on a terminal
// (plain lines otherwise), and Ctrl-C turned into a stop request.

#include <chrono>
#include <string>

#include "core/util/progress.h"

namespace stun::cli {

// Installs a SIGINT handler once; stop_requested() turns true on Ctrl-C.
void install_interrupt_handler();
bool stop_requested();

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
