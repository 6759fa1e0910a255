#pragma once
// PFE's mutual likelihood score (Shi and Jain, ICCV 2019; docs/metrics.md
// "MLS ranking"):
//   MLS(x1, x2) = -sum_d ((mu1_d - mu2_d)^2 / (s1_d + s2_d) + log(s1_d + s2_d))
// with s = sigma^2, and "PFE w/ MLS" retrieval: every query against the whole
// database by MLS score (higher is more similar). The score does not split
// into a matrix product, so the search is blocked over queries and database
// rows and runs on all threads (OpenMP).

#include <cstdint>
#include <vector>

#include "core/eval/knn.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

// MLS of two embeddings of dimension d (double accumulation).
double mls_score(const float* mu1, const float* s1, const float* mu2, const float* s2, int64_t d);

struct MlsOptions {
  int64_t k = 10;
  int64_t query_block = 64;  // queries per block (one thread's work unit)
  int64_t db_block = 512;    // database rows per block (stay in cache)
};

// The K best database rows per query by MLS score, descending; ties to the
// lower database index. dists[q][k] = -MLS (ascending, distance-like, as the
// run file stores it for kind pfe_mls). K is clamped to Ndb. Throws
// StunError for mismatched shapes or non-positive variances.
Retrieval mls_search(const MatrixF& db_mu, const MatrixF& db_sigma_sq, const MatrixF& q_mu,
                     const MatrixF& q_sigma_sq, const MlsOptions& opt = {},
                     const JobContext& ctx = {});

// mls_search, also filling `exact` (when not null) with -MLS in double
// precision, Nq x K row-major (for RankingStream's merge).
Retrieval mls_search_exact(const MatrixF& db_mu, const MatrixF& db_sigma_sq, const MatrixF& q_mu,
                           const MatrixF& q_sigma_sq, const MlsOptions& opt,
                           std::vector<double>* exact, const JobContext& ctx = {});

}  // namespace stun
