#pragma once
// Retrieval over a database that arrives in consecutive row blocks, as
// `stun embed` computes it: each block is ranked against every query (by
// knn_search or mls_search), and the running K best are merged in double
// precision, ties to the lower database index. The result is the exact top
// K of the whole database, as knn_search and mls_search give it, while only
// the queries and one block are in memory.

#include <cstdint>
#include <vector>

#include "core/eval/knn.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

enum class RankingScore {
  kL2,   // squared L2 distance (knn_search)
  kMls,  // PFE's mutual likelihood score, dists = -MLS (mls_search)
};

class RankingStream {
 public:
  // `queries` (Nq x D) and, for kMls, `q_sigma_sq` (Nq x D) must outlive
  // the stream. Throws StunError for K < 1 or, for kMls, mismatched shapes.
  RankingStream(const MatrixF& queries, const MatrixF& q_sigma_sq, RankingScore score, int64_t k);

  // The next database rows, [rows_seen(), rows_seen() + mu.rows): descriptors
  // (rows x D) and, for kMls, their variances. Throws StunError for a block
  // of another D.
  void add(const MatrixF& mu, const MatrixF& sigma_sq, const JobContext& ctx = {});
  int64_t rows_seen() const { return seen_; }

  // The K best per query over every row added (K clamped to rows_seen()).
  // Throws StunError when no row was added.
  Retrieval result() const;

 private:
  const MatrixF& queries_;
  const MatrixF& q_sigma_sq_;
  RankingScore score_;
  int64_t k_;
  int64_t seen_ = 0;
  int64_t kept_ = 0;             // entries per query in best_*: min(k_, seen_)
  std::vector<double> best_d_;   // Nq x k_, ascending
  std::vector<int64_t> best_i_;  // Nq x k_
};

}  // namespace stun
