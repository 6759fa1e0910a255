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
  // Database rows [first_row, first_row + mu.rows), wherever they lie: the
  // blocks a rank of a data-parallel embedding takes are not consecutive.
  // Rows must not be added twice.
  void add_at(int64_t first_row, const MatrixF& mu, const MatrixF& sigma_sq,
              const JobContext& ctx = {});
  int64_t rows_seen() const { return seen_; }

  // The running K best, to merge streams over disjoint rows (a rank's each):
  // per query, `kept` (distance, row) pairs, ascending, in double precision.
  struct Kept {
    int64_t rows_seen = 0;
    int64_t kept = 0;
    std::vector<double> dists;  // Nq x kept
    std::vector<int64_t> rows;  // Nq x kept
  };
  Kept kept() const;
  // Merges another stream's K best over other rows into this one: the
  // result is the K best of both, ties to the lower row, exactly as one
  // stream over all the rows gives it.
  void merge(const Kept& other);

  // The K best per query over every row added (K clamped to rows_seen()).
  // Throws StunError when no row was added.
  Retrieval result() const;

 private:
  // Merges per query the ascending (distance, row + row_offset) lists
  // `dists`/`rows` (Nq x bk) into the kept K best.
  void merge_lists(const double* dists, const int64_t* rows, int64_t bk, int64_t row_offset);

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
