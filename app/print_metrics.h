#pragma once
// Prints an evaluated run as the terminal summary of `stun eval` and `stun demo`.

#include <functional>
#include <ostream>

#include "core/jobs/evaluate_run.h"

namespace stun::cli {

void print_evaluation(std::ostream& out, const EvaluatedRun& run);

// Evaluates `run` and prints it: for a run pooled from several cities (MSLS),
// each city alone and then the pooled set; then the Spearman correlation of
// every uncertainty with the query attributes, when the run has any. Returns
// the metrics JSON of the pooled set, with a "cities" object holding each
// city's. `before_print` runs first (to close a progress bar).
nlohmann::ordered_json evaluate_and_print(std::ostream& out, const RunFile& run,
                                          const EvaluateRunOptions& opt, const JobContext& ctx,
                                          const std::function<void()>& before_print = {});

}  // namespace stun::cli
