#include "core/dist/dist_config.h"

#include <cerrno>
#include <cstdlib>

#include "core/util/error.h"

namespace stun {

void describe_dist_options(DistOptions& o, OptionSink& s) {
  using Doc = OptionDoc;
  s.integer(Doc("nproc", "N",
                "start N ranks on this machine and train (or embed) data-parallel across them; "
                "each gets the cores divided by N unless --threads is given")
                .in_range(0, 1024),
            o.nproc);
  s.text(Doc("dist-url", "URL",
             "the rendezvous of a job launched elsewhere: tcp://HOST:PORT (rank 0 listens there) "
             "or env:// ($MASTER_ADDR, $MASTER_PORT)"),
         o.url);
  s.integer(Doc("rank", "R", "this process's rank, 0 .. world size - 1").in_range(-1, 1e6), o.rank);
  s.integer(Doc("world-size", "N", "the number of ranks in the job").in_range(-1, 1e6),
            o.world_size);
  s.text(Doc("dist-backend", "NAME",
             "the collectives: gloo (CPU, every build), nccl (CUDA builds with NCCL), auto: "
             "nccl when available and the device is cuda, else gloo",
             {"auto", "gloo", "nccl"}),
         o.backend);
  s.real(Doc("dist-timeout", "SECONDS",
             "a rank waiting this long for the others stops, naming the rank it waited for")
             .in_range(1, 86400),
         o.timeout_seconds);
}

EnvFn process_environment() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    if (!v) return std::nullopt;
    return std::string(v);
  };
}

namespace {

// A whole decimal number in [lo, hi]; `what` names where it came from.
int parse_int(const std::string& text, const std::string& what, long lo, long hi) {
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0)
    throw StunError(what + " is '" + text + "', not a whole number");
  if (v < lo || v > hi)
    throw StunError(what + " is " + text + ", outside " + std::to_string(lo) + ".." +
                    std::to_string(hi));
  return int(v);
}

// HOST:PORT (HOST may be [IPv6]).
void parse_host_port(const std::string& text, const std::string& what, DistConfig& c) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw StunError(what + " '" + text + "': expected tcp://HOST:PORT");
  c.host = text.substr(0, colon);
  if (c.host.size() > 2 && c.host.front() == '[' && c.host.back() == ']')
    c.host = c.host.substr(1, c.host.size() - 2);
  c.port = parse_int(text.substr(colon + 1), what + "'s port", 1, 65535);
}

}  // namespace

std::optional<DistConfig> resolve_dist_config(const DistOptions& o, const EnvFn& env,
                                              bool nccl_available) {
  if (o.nproc > 0 && (!o.url.empty() || o.rank >= 0 || o.world_size >= 0))
    throw StunError(
        "--nproc starts the ranks itself: it does not take --dist-url, --rank or "
        "--world-size");
  const auto env_world = env("WORLD_SIZE");
  DistConfig c;
  if (o.world_size >= 0) {
    if (o.world_size < 1) throw StunError("--world-size is 0: a job needs at least one rank");
    c.world_size = o.world_size;
  } else if (env_world) {
    c.world_size = parse_int(*env_world, "$WORLD_SIZE", 1, 1000000);
  } else {
    if (o.rank >= 0 || !o.url.empty())
      throw StunError("--rank and --dist-url need the world size: --world-size N or $WORLD_SIZE");
    return std::nullopt;
  }
  if (o.rank >= 0) {
    c.rank = o.rank;
    if (c.rank >= c.world_size)
      throw StunError("--rank is " + std::to_string(c.rank) + ", outside 0.." +
                      std::to_string(c.world_size - 1) + " for a world of " +
                      std::to_string(c.world_size));
  } else if (const auto r = env("RANK")) {
    c.rank = parse_int(*r, "$RANK", 0, c.world_size - 1);
  } else if (c.world_size > 1) {
    throw StunError("a world of " + std::to_string(c.world_size) +
                    " ranks needs this process's rank: --rank R or $RANK");
  }
  if (c.world_size == 1) return std::nullopt;  // a world of one is one process

  const std::string url = o.url.empty() ? "env://" : o.url;
  if (url == "env://") {
    const auto addr = env("MASTER_ADDR");
    const auto port = env("MASTER_PORT");
    if (!addr || addr->empty() || !port)
      throw StunError(
          "the rendezvous is env:// but $MASTER_ADDR or $MASTER_PORT is not set: set "
          "both, or give --dist-url tcp://HOST:PORT");
    c.host = *addr;
    c.port = parse_int(*port, "$MASTER_PORT", 1, 65535);
  } else if (url.rfind("tcp://", 0) == 0) {
    parse_host_port(url.substr(6), "--dist-url", c);
  } else {
    throw StunError("--dist-url '" + url + "': expected tcp://HOST:PORT or env://");
  }
  if (o.backend == "nccl" && !nccl_available)
    throw StunError(
        "--dist-backend nccl: this build's LibTorch has no NCCL or no CUDA device is "
        "in use (Debian's LibTorch is CPU-only); use gloo");
  if (o.backend != "auto" && o.backend != "gloo" && o.backend != "nccl")
    throw StunError("--dist-backend '" + o.backend + "': expected auto, gloo or nccl");
  c.backend = o.backend == "auto" ? (nccl_available ? "nccl" : "gloo") : o.backend;
  c.timeout_seconds = o.timeout_seconds;
  return c;
}

std::string describe(const DistConfig& c) {
  return "rank " + std::to_string(c.rank) + " of " + std::to_string(c.world_size) + " (" +
         c.backend + ", rendezvous " + c.host + ":" + std::to_string(c.port) + ")";
}

}  // namespace stun
