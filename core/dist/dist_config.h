#pragma once
// Where a process stands in a data-parallel job (docs/commands/distributed.md):
// its rank, the world size, the rendezvous (the TCP address of rank 0's
// store) and the backend, from the options a training or embedding command
// takes or from the environment torchrun and cluster schedulers set (RANK,
// WORLD_SIZE, MASTER_ADDR, MASTER_PORT). Torch-free: the CLI,
// the GUI and the jobs include it; the process group itself is in
// core/dist/world.h.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "core/util/options.h"

namespace stun {

// The options, as a command describes them.
struct DistOptions {
  int nproc = 0;                 // the local launcher: start this many ranks here (0: none)
  std::string url;               // tcp://HOST:PORT, or env:// (MASTER_ADDR, MASTER_PORT)
  int rank = -1;                 // -1: $RANK
  int world_size = -1;           // -1: $WORLD_SIZE
  std::string backend = "auto";  // auto | gloo | nccl
  double timeout_seconds = 300;  // a collective waiting longer names the late rank
};

// --nproc, --dist-url, --rank, --world-size, --dist-backend, --dist-timeout.
void describe_dist_options(DistOptions& options, OptionSink& sink);

// One process's place in a job of world_size > 1 processes.
struct DistConfig {
  int rank = 0;
  int world_size = 1;
  std::string host;  // rank 0's address, where its TCP store listens
  int port = 0;
  std::string backend = "gloo";  // after auto is resolved
  double timeout_seconds = 300;
};

// The environment as a function, so tests can give their own.
using EnvFn = std::function<std::optional<std::string>(const std::string& name)>;
EnvFn process_environment();

// The job this process belongs to: the options first, the environment for
// what they leave out; nullopt for a single process (no world size
// anywhere, or a world of one). Throws StunError naming the option or the
// variable for a world size below 1, a rank outside [0, world size), a URL
// that is not tcp://HOST:PORT or env://, a port outside 1..65535, a
// backend this build lacks, or options that contradict each other. `nccl`
// says whether the build and the device have NCCL; auto takes it when so.
std::optional<DistConfig> resolve_dist_config(const DistOptions& options, const EnvFn& env,
                                              bool nccl_available);

// "rank 1 of 2 (gloo, rendezvous 127.0.0.1:29500)"
std::string describe(const DistConfig& config);

}  // namespace stun
