#pragma once
// Which student epoch is kept as best.pt (docs/method.md "Student training and
// epoch selection").
//
// Rule "ece" (the default): the lowest validation ECE_r@1 among the epochs
// whose validation recall@1 is within `tolerance` (0.01) of the best
// validation recall@1 so far. The released code takes the lowest-ECE epoch
// after recall has converged (epochs 30-35 of 40 on Pittsburgh); this rule
// says "after recall has converged" explicitly, so an early, half-trained
// student whose ECE happens to be low is not chosen.
//
// Because the best recall can still rise, an epoch that is not the best now
// can become it later (the current best may fall out of the tolerance band).
// The selector therefore keeps a set of candidates: every epoch within the
// band that no other candidate dominates (at least its recall@1 and at most
// its ECE). That set is exact (whatever comes later, the chosen epoch is
// in it) and small in practice. The trainer keeps a checkpoint of each
// candidate until the selector drops it.
//
// Rule "recall": the highest validation recall@1 (earliest on ties).
//
// No torch: tests use it directly.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace stun {

struct EpochScore {
  int epoch = 0;
  double recall1 = 0;  // validation recall@1 (higher is better)
  double ece = 0;      // validation ECE_r@1 (lower is better)
};

class EpochSelector {
 public:
  // `rule` is "ece" or "recall" (StunError otherwise); `tolerance` >= 0.
  explicit EpochSelector(const std::string& rule = "ece", double tolerance = 0.01);

  struct Decision {
    bool keep = false;          // the new epoch is a candidate: save its checkpoint
    std::vector<int> dropped;   // earlier candidates no longer needed
    int best = -1;              // the chosen epoch after this one
    bool best_changed = false;  // best.pt must be replaced
  };
  Decision add(const EpochScore& score);

  int best() const { return best_; }
  const std::vector<EpochScore>& candidates() const { return candidates_; }

  // The state for a resumable sidecar, and back; from_json throws StunError
  // naming `what` on a malformed record.
  nlohmann::ordered_json to_json() const;
  static EpochSelector from_json(const nlohmann::json& j, const std::string& what);

 private:
  std::string rule_;
  double tolerance_;
  double max_recall_ = -1;
  int best_ = -1;
  std::vector<EpochScore> candidates_;  // in epoch order
};

}  // namespace stun
