#pragma once
// NetVLAD-style tuple mining (docs/method.md "Tuple mining"), as in the
// released training code: training queries are those with a non-trivial
// positive (within sqrt(nonTrivPosDistSqThr)); potential negatives lie beyond
// posDistThr. Each epoch, from cached embeddings: the positive is the query's
// non-trivial positive nearest in embedding space; the negatives are 1000
// random potential negatives plus the ones remembered from the last epoch, of
// which the 100 nearest are kept, then those violating the margin, then the
// first 10. A query without a violating negative is skipped for the epoch.

#include <cstdint>
#include <vector>

#include "core/eval/positives.h"
#include "core/io/place_dataset.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

struct MiningConfig {
  int64_t random_negatives = 1000;
  int64_t nearest_negatives = 100;
  int64_t negatives_per_tuple = 10;
  double margin = 0.1;       // the teacher loss's margin
  bool contrastive = false;  // violating means d_neg < sqrt(margin) instead of d_pos + sqrt(margin)
  uint64_t seed = 1;
};

// One training tuple: dataset indices (query into queries, the rest into the database).
struct Tuple {
  int64_t query = 0;
  int64_t positive = 0;
  std::vector<int64_t> negatives;  // nearest first
};

struct MinedEpoch {
  std::vector<Tuple> tuples;     // in query order
  int64_t skipped = 0;           // training queries without a violating negative
  int64_t training_queries = 0;  // queries with a non-trivial positive
};

class TupleMiner {
 public:
  // Ground truth from the split's positions and thresholds. Throws StunError
  // when no query has a non-trivial positive.
  TupleMiner(const PlaceDataset& train, const MiningConfig& config);

  // Mines one epoch from embeddings of every database image and query
  // (Ndb x D and Nq x D, the current model in eval mode). Deterministic for
  // (seed, epoch); updates the remembered negatives.
  MinedEpoch mine(const MatrixF& db_mu, const MatrixF& q_mu, int64_t epoch,
                  const JobContext& ctx = {});

  const std::vector<int64_t>& training_queries() const { return train_queries_; }
  const Positives& nontrivial_positives() const { return nontrivial_; }
  const Positives& potential_positives() const { return within_pos_thr_; }

  // Remembered negatives per query (for checkpoints and resume).
  const std::vector<std::vector<int64_t>>& remembered() const { return remembered_; }
  void set_remembered(std::vector<std::vector<int64_t>> r);

 private:
  MiningConfig config_;
  int64_t num_db_ = 0;
  Positives nontrivial_;      // db within sqrt(nonTrivPosDistSqThr)
  Positives within_pos_thr_;  // db within posDistThr: never negatives
  std::vector<int64_t> train_queries_;
  std::vector<std::vector<int64_t>> remembered_;
};

}  // namespace stun
