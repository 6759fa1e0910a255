#pragma once
// The local launcher of a data-parallel job (--nproc N): this process
// starts N copies of its own command line as ranks 0..N-1 of one job on
// this machine, with the environment torchrun would give them (RANK,
// WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR=127.0.0.1 and a free
// MASTER_PORT), each on the cores divided by N unless --threads says how
// many. It waits for them: a rank that fails makes it stop the others
// (SIGTERM, then SIGKILL after the grace period) and report which rank
// failed and how; a stop signal (Ctrl-C) is passed on to every rank, which
// stop together after the same step.

#include <CLI/CLI.hpp>
#include <string>

namespace stun::cli {

// The defaults of the data-parallel options as the help shows them: the
// environment variables they fall back to (after describe_dist_options).
void show_dist_defaults(CLI::App& cmd);

// `command` runs in one process: throws StunError when this process was
// started as a rank of a data-parallel job ($WORLD_SIZE above 1), which
// would run it once per rank into the same folder.
void refuse_distributed_environment(const std::string& command);

// Runs the job; returns its exit code: 0 when every rank succeeded, else
// the first failed rank's (128 + the signal for a rank killed by one).
int launch_local_ranks(int nproc, double grace_seconds);

}  // namespace stun::cli
