#pragma once
// Prints an evaluated run as the terminal summary of `stun eval` and `stun demo`.

#include <ostream>

#include "core/jobs/evaluate_run.h"

namespace stun::cli {

void print_evaluation(std::ostream& out, const EvaluatedRun& run);

}  // namespace stun::cli
