#pragma once
// Exact k-nearest-neighbour retrieval on squared L2, blocked so memory stays
// bounded for any database size, using BLAS (through LibTorch) and all
// threads set by set_thread_count().

#include <cstdint>
#include <vector>

#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

// preds[q][k]: k-th nearest database index; dists[q][k]: its squared L2
// distance. Ascending distance, ties broken by lower database index.
struct Retrieval {
  MatrixI64 preds;  // Nq x K
  MatrixF dists;    // Nq x K
  int64_t k() const { return preds.cols; }
  int64_t num_queries() const { return preds.rows; }
};

struct KnnOptions {
  int64_t k = 10;
  // Queries and database rows per distance block; 0 takes the tuned
  // defaults of knn.cpp (kDefaultQueryBlock, kDefaultDbBlock).
  int64_t query_block = 0;
  int64_t db_block = 0;
};

// Searches `db` (Ndb x D) for each row of `queries` (Nq x D). K is clamped to
// Ndb. Candidates are chosen on the BLAS expansion |q|^2 + |d|^2 - 2 q.d and
// the final K distances recomputed directly in double precision, so the
// reported distances and tie order are exact for the float inputs.
Retrieval knn_search(const MatrixF& db, const MatrixF& queries, const KnnOptions& opt = {},
                     const JobContext& ctx = {});

// knn_search, also filling `exact` (when not null) with the K distances in
// double precision, Nq x K row-major, as they ranked: what RankingStream
// merges the rankings of database blocks by.
Retrieval knn_search_exact(const MatrixF& db, const MatrixF& queries, const KnnOptions& opt,
                           std::vector<double>* exact, const JobContext& ctx = {});

// Throws StunError (naming `what`) when a matrix holds NaN or infinity.
void require_finite(const MatrixF& m, const std::string& what);

// Checks preds/dists shapes and index ranges; throws StunError naming `what`.
void validate_retrieval(const Retrieval& r, int64_t num_queries, int64_t num_db,
                        const std::string& what);

}  // namespace stun
