#pragma once
// The contract between a job and whoever runs it: jobs report progress through
// a callback and poll a stop check; they know nothing of threads, terminals
// or Qt.

#include <functional>
#include <string>

namespace stun {

struct Progress {
  std::string stage;   // "kNN", "positives", "metrics", ...
  double done = 0.0;   // units finished in this stage
  double total = 0.0;  // units in this stage (0 when unknown)
  std::string detail;  // changing figures shown beside the bar ("loss 0.083")
};

using ProgressFn = std::function<void(const Progress&)>;
using StopFn = std::function<bool()>;

// Calls `progress` when set; throws Cancelled when `stop` says so.
struct JobContext {
  ProgressFn progress;
  StopFn stop;

  void report(const std::string& stage, double done, double total,
              const std::string& detail = {}) const {
    if (progress) progress(Progress{stage, done, total, detail});
  }
  void check_stop() const;
};

}  // namespace stun
