#pragma once
// The process group of a data-parallel job on c10d (PyTorch's distributed
// engine): a TCPStore rendezvous at rank 0 and Gloo collectives, one per
// process, as torch.distributed's default group. A world of one (no job)
// makes every collective the identity, so the trainers call them
// unconditionally.
//
// A failed collective (a rank that died, or one that does not arrive
// within the timeout) throws DistributedFailure naming the rank: every
// rank publishes a heartbeat and how far it has got to the store, and the
// rank that fails reads the others' before it reports.
//
// Internal to torch-heavy targets: includes ATen's Tensor (c10d is in the .cpp).

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "core/dist/dist_config.h"
#include "core/util/error.h"

namespace stun {

// A collective that failed: the job cannot go on.
class DistributedFailure : public StunError {
 public:
  using StunError::StunError;
};

// [begin, end) of a range of items that one rank takes.
struct Share {
  int64_t begin = 0, end = 0;
  int64_t size() const { return end - begin; }
};

class World {
 public:
  // The process's world: size 1 until a WorldScope joins a job.
  static World& get();

  bool active() const { return size_ > 1; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_main() const { return rank_ == 0; }
  const DistConfig& config() const { return config_; }

  // Rank r's contiguous share of [begin, end): the items split as evenly as
  // they go, lower ranks first (a rank's share may be empty).
  Share share(int64_t begin, int64_t end) const { return share_of(begin, end, rank_); }
  Share share_of(int64_t begin, int64_t end, int r) const;

  // Sums each tensor over the ranks, in place (float or double, any device:
  // non-CPU tensors go through a CPU copy). Packed into buckets of about
  // 32 MiB: one collective per bucket, not per tensor. `what` names the
  // step in a failure's message.
  void allreduce_sum(std::vector<at::Tensor>& tensors, const std::string& what);
  // Every rank's rows of `local` ([n_r, ...], n_r may differ and be 0), in
  // rank order: [sum n_r, ...] on every rank.
  at::Tensor allgather_rows(const at::Tensor& local, const std::string& what);
  // allgather_rows to rank `root` alone: there the rows of every rank, in
  // rank order, and `counts` (when not null) each rank's number of rows;
  // elsewhere an empty tensor.
  at::Tensor gather_rows(const at::Tensor& local, int root, const std::string& what,
                         std::vector<int64_t>* counts = nullptr);
  // Rank `root`'s values into every rank's tensors (same shapes everywhere).
  void broadcast(std::vector<at::Tensor>& tensors, int root, const std::string& what);
  // Every rank's `text`, in rank order.
  std::vector<std::string> allgather_text(const std::string& text, const std::string& what);

  // Throws StunError naming the first rank whose `settings` differ from
  // rank 0's, and the first line where they do: `what` says what they are
  // ("the training settings").
  void check_same(const std::string& settings, const std::string& what);

  // What this rank's collectives cost since it joined, by step name (the
  // `what` of each call): calls, payload bytes (each bucket once; what the
  // backend's ring adds on the wire is not counted) and seconds waited,
  // which include waiting for slower ranks.
  struct Cost {
    int64_t calls = 0, bytes = 0;
    double seconds = 0;
  };
  const std::map<std::string, Cost>& costs() const { return costs_; }

 private:
  friend class WorldScope;
  struct Group;
  World() = default;
  void join(const DistConfig& config);
  void leave() noexcept;
  // Runs `op` (one collective) as collective number sequence_ + 1, turning
  // its failure into a DistributedFailure that says which rank is at fault.
  template <typename Op>
  void run(const std::string& what, int64_t bytes, Op&& op);
  [[noreturn]] void fail(const std::string& what, const std::string& error);
  // The gathers' first half: every rank's row count (into `counts`), and
  // this rank's rows padded to the largest count.
  at::Tensor padded_rows(const at::Tensor& local, const std::string& what,
                         std::vector<int64_t>& counts);
  // The gathered padded blocks, each cut to its rank's count, concatenated.
  static at::Tensor unpadded(const std::vector<at::Tensor>& parts,
                             const std::vector<int64_t>& counts, const c10::Device& device);

  int rank_ = 0, size_ = 1;
  DistConfig config_;
  std::shared_ptr<Group> group_;
  int64_t sequence_ = 0;
  std::map<std::string, Cost> costs_;
};

// Joins the job `config` describes for the scope's lifetime (nothing for
// nullopt): the rendezvous at rank 0's store, then the process group.
// Throws StunError when rank 0 cannot be reached (or, at rank 0, its port
// cannot be bound) within the timeout, naming the address.
class WorldScope {
 public:
  explicit WorldScope(const std::optional<DistConfig>& config);
  ~WorldScope();
  WorldScope(const WorldScope&) = delete;
  WorldScope& operator=(const WorldScope&) = delete;

 private:
  bool joined_ = false;
};

}  // namespace stun
