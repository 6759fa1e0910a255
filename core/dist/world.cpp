#include "core/dist/world.h"

// ProcessGroupGloo.hpp declares its class only under this macro, which
// LibTorch's own build defines; Debian's LibTorch is built with Gloo.
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO 1
#endif
#include <glog/logging.h>
#include <torch/torch.h>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/model/batch_norm.h"

namespace stun {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr int64_t kBucketBytes = int64_t(32) << 20;
constexpr milliseconds kHeartbeatPeriod{500};
// A rank whose heartbeat has not moved for this long is taken for gone.
constexpr milliseconds kSilence{2500};

int64_t wall_ms() {
  return std::chrono::duration_cast<milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::vector<uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }
std::string text(const std::vector<uint8_t>& b) { return {b.begin(), b.end()}; }

// The first line of a LibTorch or Gloo error (their backtraces follow it).
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string heartbeat_key(int rank) { return "stun/heartbeat/" + std::to_string(rank); }

bool loopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

// Gloo's device: $GLOO_SOCKET_IFNAME's interface when set (as PyTorch
// reads it), loopback for a job on 127.0.0.1, else the address this host's
// name resolves to.
std::shared_ptr<::gloo::transport::Device> gloo_device(const DistConfig& c) {
  if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
    return c10d::ProcessGroupGloo::createDeviceForInterface(ifname);
  if (loopback(c.host)) return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  return c10d::ProcessGroupGloo::createDefaultDevice();
}

c10::intrusive_ptr<c10d::TCPStore> connect_store(const DistConfig& c, bool server, int workers,
                                                 milliseconds timeout) {
  c10d::TCPStoreOptions o;
  o.port = uint16_t(c.port);
  o.isServer = server;
  if (workers > 0) o.numWorkers = size_t(workers);
  o.waitWorkers = workers > 0;
  o.timeout = timeout;
  return c10::make_intrusive<c10d::TCPStore>(c.host, o);
}

}  // namespace

struct World::Group {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
  milliseconds timeout{300000};
  // The heartbeat: its own store client, so it never waits behind a
  // collective; it publishes "<wall ms> <collective number> <step>".
  std::thread heartbeat;
  std::mutex mutex;
  std::condition_variable wake;
  bool stopping = false;
  int64_t sequence = 0;
  std::string step = "joining";

  void beat(const DistConfig& c) {
    c10::intrusive_ptr<c10d::TCPStore> client;
    try {
      client = connect_store(c, false, 0, milliseconds(5000));
    } catch (const std::exception&) {
      return;  // the job's own store reports what is wrong with the rendezvous
    }
    std::unique_lock<std::mutex> lock(mutex);
    while (!stopping) {
      const std::string value =
          std::to_string(wall_ms()) + " " + std::to_string(sequence) + " " + step;
      lock.unlock();
      try {
        client->set(heartbeat_key(c.rank), bytes(value));
      } catch (const std::exception&) {
        return;  // the store is gone: so is rank 0, which a collective will report
      }
      lock.lock();
      wake.wait_for(lock, kHeartbeatPeriod, [&] { return stopping; });
    }
  }
};

World& World::get() {
  static World world;
  return world;
}

Share World::share_of(int64_t begin, int64_t end, int r) const {
  const int64_t n = std::max<int64_t>(0, end - begin);
  return {begin + n * r / size_, begin + n * (r + 1) / size_};
}

void World::join(const DistConfig& c) {
  STUN_CHECK(!group_, "World::join: already in a job");
  auto g = std::make_shared<Group>();
  g->timeout = milliseconds(int64_t(c.timeout_seconds * 1000));
  const std::string where = c.host + ":" + std::to_string(c.port);
  // c10d and Gloo log their errors through glog before they throw them;
  // each of those reaches the user once, as this module's message.
  FLAGS_minloglevel = google::GLOG_FATAL;
  try {
    g->store = connect_store(c, c.rank == 0, c.world_size, g->timeout);
  } catch (const std::exception& e) {
    throw StunError("rank " + std::to_string(c.rank) + " of " + std::to_string(c.world_size) +
                    ": " +
                    (c.rank == 0 ? "cannot open the rendezvous at " + where
                                 : "cannot reach rank 0's rendezvous at " + where) +
                    " within " + std::to_string(int64_t(c.timeout_seconds)) +
                    " s (--dist-timeout): " + first_line(e.what()) +
                    (c.rank == 0 ? " (is the port in use?)"
                                 : " (is rank 0 running, and are the address and port right?)"));
  }
  try {
    auto opts = c10d::ProcessGroupGloo::Options::create(g->timeout);
    opts->devices.push_back(gloo_device(c));
    opts->threads = 1;
    auto prefixed = c10::make_intrusive<c10d::PrefixStore>("stun/pg", g->store);
    g->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(prefixed, c.rank, c.world_size, opts);
  } catch (const std::exception& e) {
    throw StunError("rank " + std::to_string(c.rank) + " of " + std::to_string(c.world_size) +
                    ": the Gloo process group did not form: " + first_line(e.what()));
  }
  group_ = g;
  config_ = c;
  rank_ = c.rank;
  size_ = c.world_size;
  sequence_ = 0;
  costs_.clear();
  g->heartbeat = std::thread([g, c] { g->beat(c); });
  // Training with several ranks normalises each BatchNorm over the whole
  // batch, every rank's share of it (core/model/batch_norm.h).
  set_batch_norm_reducer([this](const torch::Tensor& stats) {
    std::vector<torch::Tensor> t{stats};
    allreduce_sum(t, "BatchNorm statistics");
    return t[0];
  });
}

void World::leave() noexcept {
  if (!group_) return;
  set_batch_norm_reducer(nullptr);
  {
    std::lock_guard<std::mutex> lock(group_->mutex);
    group_->stopping = true;
  }
  group_->wake.notify_all();
  if (group_->heartbeat.joinable()) group_->heartbeat.join();
  group_.reset();
  rank_ = 0;
  size_ = 1;
  config_ = {};
}

template <typename Op>
void World::run(const std::string& what, int64_t bytes, Op&& op) {
  const auto t0 = Clock::now();
  ++sequence_;
  {
    std::lock_guard<std::mutex> lock(group_->mutex);
    group_->sequence = sequence_;
    group_->step = what;
  }
  try {
    op(*group_->pg);
  } catch (const DistributedFailure&) {
    throw;
  } catch (const std::exception& e) {
    fail(what, e.what());
  }
  Cost& cost = costs_[what];
  ++cost.calls;
  cost.bytes += bytes;
  cost.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
}

void World::fail(const std::string& what, const std::string& error) {
  // Which rank is at fault: heartbeats that stopped, or a rank behind.
  std::string diagnosis;
  try {
    auto client = connect_store(config_, false, 0, milliseconds(3000));
    auto read = [&] {
      std::map<int, std::string> beats;
      for (int r = 0; r < size_; ++r)
        if (r != rank_ && client->check({heartbeat_key(r)}))
          beats[r] = text(client->get(heartbeat_key(r)));
      return beats;
    };
    const auto before = read();
    std::this_thread::sleep_for(kSilence);
    const auto after = read();
    std::vector<std::string> faults;
    for (int r = 0; r < size_; ++r) {
      if (r == rank_) continue;
      const auto b = before.find(r), a = after.find(r);
      if (a == after.end()) {
        faults.push_back("rank " + std::to_string(r) + " never joined");
        continue;
      }
      std::istringstream in(a->second);
      int64_t ms = 0, seq = 0;
      std::string step;
      in >> ms >> seq;
      std::getline(in >> std::ws, step);
      if (b != before.end() && b->second == a->second) {
        faults.push_back("rank " + std::to_string(r) + " stopped responding (its process ended " +
                         "or hangs; last seen at '" + step + "')");
      } else if (seq < sequence_) {
        faults.push_back("rank " + std::to_string(r) + " is still at '" + step + "' (collective " +
                         std::to_string(seq) + "; this rank is at " + std::to_string(sequence_) +
                         ")");
      }
    }
    for (size_t i = 0; i < faults.size(); ++i) diagnosis += (i ? "; " : "") + faults[i];
  } catch (const std::exception&) {
    diagnosis = rank_ == 0 ? "" : "rank 0, which holds the rendezvous, is gone";
  }
  if (diagnosis.empty()) diagnosis = "no other rank is known to be at fault";
  throw DistributedFailure("rank " + std::to_string(rank_) + " of " + std::to_string(size_) +
                           ": the data-parallel job stopped during " + what + ": " + diagnosis +
                           " (" + first_line(error) + ")");
}

void World::allreduce_sum(std::vector<torch::Tensor>& tensors, const std::string& what) {
  if (!active() || tensors.empty()) return;
  // Buckets of tensors of one dtype, flattened into one CPU buffer each.
  size_t i = 0;
  while (i < tensors.size()) {
    const auto dtype = tensors[i].scalar_type();
    size_t j = i;
    int64_t bytes_in = 0;
    while (j < tensors.size() && tensors[j].scalar_type() == dtype &&
           (j == i || bytes_in + int64_t(tensors[j].nbytes()) <= kBucketBytes)) {
      bytes_in += int64_t(tensors[j].nbytes());
      ++j;
    }
    std::vector<torch::Tensor> flat_parts;
    for (size_t k = i; k < j; ++k) flat_parts.push_back(tensors[k].detach().reshape({-1}).cpu());
    torch::Tensor flat = j - i == 1 ? flat_parts[0].clone() : torch::cat(flat_parts);
    std::vector<torch::Tensor> io{flat};
    run(what, bytes_in, [&](c10d::ProcessGroup& pg) {
      auto work = pg.allreduce(io);
      work->wait(group_->timeout);
    });
    int64_t offset = 0;
    for (size_t k = i; k < j; ++k) {
      const int64_t n = tensors[k].numel();
      torch::NoGradGuard no_grad;
      tensors[k].copy_(io[0].narrow(0, offset, n).view_as(tensors[k]));
      offset += n;
    }
    i = j;
  }
}

torch::Tensor World::padded_rows(const torch::Tensor& local, const std::string& what,
                                 std::vector<int64_t>& counts) {
  // The row counts first, then this rank's rows padded to the largest.
  torch::Tensor mine = local.detach().cpu().contiguous();
  std::vector<torch::Tensor> count_in{torch::full({1}, mine.size(0), torch::kInt64)};
  std::vector<std::vector<torch::Tensor>> count_out(1);
  count_out[0].reserve(size_t(size_));
  for (int r = 0; r < size_; ++r) count_out[0].push_back(torch::zeros({1}, torch::kInt64));
  run(what + " (row counts)", 8,
      [&](c10d::ProcessGroup& pg) { pg.allgather(count_out, count_in)->wait(group_->timeout); });
  int64_t most = 0;
  counts.clear();
  for (const auto& t : count_out[0]) {
    counts.push_back(t.item<int64_t>());
    most = std::max(most, counts.back());
  }
  auto shape = mine.sizes().vec();
  shape[0] = most;
  torch::Tensor padded = torch::zeros(shape, mine.options());
  if (mine.size(0) > 0) padded.narrow(0, 0, mine.size(0)).copy_(mine);
  return padded;
}

torch::Tensor World::unpadded(const std::vector<torch::Tensor>& parts_in,
                              const std::vector<int64_t>& counts, const torch::Device& device) {
  std::vector<torch::Tensor> parts;
  parts.reserve(parts_in.size());
  for (size_t r = 0; r < parts_in.size(); ++r) parts.push_back(parts_in[r].narrow(0, 0, counts[r]));
  return torch::cat(parts, 0).to(device);
}

torch::Tensor World::allgather_rows(const torch::Tensor& local, const std::string& what) {
  if (!active()) return local;
  std::vector<int64_t> counts;
  const torch::Tensor padded = padded_rows(local, what, counts);
  const auto shape = padded.sizes().vec();
  const auto options = padded.options();
  std::vector<torch::Tensor> in{padded};
  std::vector<std::vector<torch::Tensor>> out(1);
  for (int r = 0; r < size_; ++r) out[0].push_back(torch::empty(shape, options));
  run(what, int64_t(padded.nbytes()),
      [&](c10d::ProcessGroup& pg) { pg.allgather(out, in)->wait(group_->timeout); });
  return unpadded(out[0], counts, local.device());
}

torch::Tensor World::gather_rows(const torch::Tensor& local, int root, const std::string& what,
                                 std::vector<int64_t>* counts_out) {
  if (!active()) {
    if (counts_out) *counts_out = {local.size(0)};
    return local;
  }
  std::vector<int64_t> counts;
  const torch::Tensor padded = padded_rows(local, what, counts);
  const auto shape = padded.sizes().vec();
  const auto options = padded.options();
  std::vector<torch::Tensor> in{padded};
  std::vector<std::vector<torch::Tensor>> out;
  if (rank_ == root) {
    out.resize(1);
    for (int r = 0; r < size_; ++r) out[0].push_back(torch::empty(shape, options));
  }
  c10d::GatherOptions o;
  o.rootRank = root;
  run(what, int64_t(padded.nbytes()),
      [&](c10d::ProcessGroup& pg) { pg.gather(out, in, o)->wait(group_->timeout); });
  if (counts_out) *counts_out = counts;
  if (rank_ != root) return torch::empty({0});
  return unpadded(out[0], counts, local.device());
}

void World::broadcast(std::vector<torch::Tensor>& tensors, int root, const std::string& what) {
  if (!active()) return;
  for (torch::Tensor& t : tensors) {
    std::vector<torch::Tensor> io{t.detach().cpu().contiguous().clone()};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    run(what, int64_t(io[0].nbytes()),
        [&](c10d::ProcessGroup& pg) { pg.broadcast(io, o)->wait(group_->timeout); });
    torch::NoGradGuard no_grad;
    t.copy_(io[0]);
  }
}

std::vector<std::string> World::allgather_text(const std::string& s, const std::string& what) {
  if (!active()) return {s};
  torch::Tensor local = torch::empty({int64_t(s.size()) + 1}, torch::kUInt8);
  std::memcpy(local.data_ptr<uint8_t>(), s.data(), s.size());
  local[int64_t(s.size())] = 0;  // every rank sends a row, even for ""
  const torch::Tensor all = allgather_rows(local, what);
  std::vector<std::string> out;
  const auto* p = all.data_ptr<uint8_t>();
  std::string cur;
  for (int64_t i = 0; i < all.size(0); ++i) {
    if (p[i] == 0) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += char(p[i]);
    }
  }
  return out;
}

void World::check_same(const std::string& settings, const std::string& what) {
  if (!active()) return;
  const auto all = allgather_text(settings, "comparing " + what);
  for (int r = 1; r < size_; ++r) {
    const std::string& other = all[size_t(r)];
    if (other == all[0]) continue;
    std::istringstream a(all[0]), b(other);
    std::string la, lb;
    int line = 0;
    while (true) {
      ++line;
      const bool ga = bool(std::getline(a, la)), gb = bool(std::getline(b, lb));
      if (!ga && !gb) break;
      if (!ga) la = "(nothing)";
      if (!gb) lb = "(nothing)";
      if (la != lb || !ga || !gb) break;
    }
    auto trim = [](std::string t) {
      t.erase(0, t.find_first_not_of(' '));
      while (!t.empty() && (t.back() == ',' || t.back() == ' ')) t.pop_back();
      return t;
    };
    la = trim(la);
    lb = trim(lb);
    throw StunError("rank " + std::to_string(r) + "'s " + what + " differ from rank 0's: rank 0 " +
                    "has '" + la + "', rank " + std::to_string(r) + " has '" + lb +
                    "': every rank must be started with the same options and data");
  }
}

WorldScope::WorldScope(const std::optional<DistConfig>& config) {
  if (!config) return;
  World::get().join(*config);
  joined_ = true;
}

WorldScope::~WorldScope() {
  if (joined_) World::get().leave();
}

}  // namespace stun
