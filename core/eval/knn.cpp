#include "core/eval/knn.h"

#include <cblas.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {
namespace {

// Extra candidates kept per query beyond K, so that rounding in the BLAS
// expansion cannot push a true neighbour out before the exact re-ranking.
constexpr int64_t kCandidateSlack = 8;

// Block sizes, measured on 10,000 x 7,000 x 2,048 (2 cores, OpenBLAS): a
// 512 x 8,192 Gram block (16 MB) took 1.61 s, 1,024 x 16,384 (64 MB) 1.67 s,
// 2,048 x 16,384 1.87 s, 4,096 x 16,384 2.02 s, against 1.40 s for the one
// plain product. Smaller blocks stay nearer the caches while the top-K pass
// reads them.
constexpr int64_t kDefaultQueryBlock = 512;
constexpr int64_t kDefaultDbBlock = 8192;

// The best `cap` (distance, index) pairs seen so far for one query, sorted.
// Indices arrive in ascending order, so keeping strict `<` resolves ties to
// the lower index.
struct TopList {
  float* dist;
  int64_t* idx;
  int64_t size = 0;
  int64_t cap = 0;

  void offer(float d, int64_t i) {
    if (size == cap && !(d < dist[cap - 1])) return;
    int64_t pos = (size == cap) ? cap - 1 : size++;
    while (pos > 0 && d < dist[pos - 1]) {
      dist[pos] = dist[pos - 1];
      idx[pos] = idx[pos - 1];
      --pos;
    }
    dist[pos] = d;
    idx[pos] = i;
  }
};

// Exact squared L2 of float vectors in double precision; four partial sums
// let the compiler vectorise without reordering a single accumulator.
double exact_sq_l2(const float* a, const float* b, int64_t d) {
  double s[4] = {0, 0, 0, 0};
  int64_t j = 0;
  for (; j + 4 <= d; j += 4) {
    for (int l = 0; l < 4; ++l) {
      const double t = double(a[j + l]) - double(b[j + l]);
      s[l] += t * t;
    }
  }
  for (; j < d; ++j) {
    const double t = double(a[j]) - double(b[j]);
    s[0] += t * t;
  }
  return (s[0] + s[1]) + (s[2] + s[3]);
}

double squared_norm(const float* a, int64_t d) {
  double s[4] = {0, 0, 0, 0};
  int64_t j = 0;
  for (; j + 4 <= d; j += 4) {
    for (int l = 0; l < 4; ++l) s[l] += double(a[j + l]) * double(a[j + l]);
  }
  for (; j < d; ++j) s[0] += double(a[j]) * double(a[j]);
  return (s[0] + s[1]) + (s[2] + s[3]);
}

}  // namespace

void require_finite(const MatrixF& m, const std::string& what) {
  for (int64_t r = 0; r < m.rows; ++r) {
    const float* row = m.row(r);
    for (int64_t c = 0; c < m.cols; ++c) {
      if (!std::isfinite(row[c])) {
        throw StunError(what + ": value at row " + std::to_string(r) + ", column " +
                        std::to_string(c) + " is " + (std::isnan(row[c]) ? "NaN" : "infinite"));
      }
    }
  }
}

Retrieval knn_search(const MatrixF& db, const MatrixF& queries, const KnnOptions& opt,
                     const JobContext& ctx) {
  return knn_search_exact(db, queries, opt, nullptr, ctx);
}

Retrieval knn_search_exact(const MatrixF& db, const MatrixF& queries, const KnnOptions& opt,
                           std::vector<double>* exact_out, const JobContext& ctx) {
  if (db.rows == 0) throw StunError("kNN: the database is empty");
  if (db.cols != queries.cols) {
    throw StunError("kNN: database descriptors have D = " + std::to_string(db.cols) +
                    " but query descriptors have D = " + std::to_string(queries.cols));
  }
  if (opt.k < 1) throw StunError("kNN: K must be at least 1");
  const int64_t nq = queries.rows, ndb = db.rows, dim = db.cols;
  const int64_t k = std::min(opt.k, ndb);
  const int64_t cap = std::min(ndb, k + kCandidateSlack);
  const int64_t qblock = opt.query_block > 0 ? opt.query_block : kDefaultQueryBlock;
  const int64_t dblock = opt.db_block > 0 ? opt.db_block : kDefaultDbBlock;

  Retrieval out;
  out.preds = MatrixI64(nq, k);
  out.dists = MatrixF(nq, k);
  if (exact_out) exact_out->assign(size_t(nq * k), 0.0);
  if (nq == 0) return out;

  // Squared norms of the database rows, accumulated in double.
  std::vector<float> db_norm(static_cast<size_t>(ndb));
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < ndb; ++i) db_norm[size_t(i)] = float(squared_norm(db.row(i), dim));
  const float* dn = db_norm.data();

  // The block buffers, allocated once and reused by every block.
  const int64_t qb_max = std::min(qblock, nq), db_max = std::min(dblock, ndb);
  std::vector<float> cand_d(static_cast<size_t>(qb_max * cap));
  std::vector<int64_t> cand_i(cand_d.size());
  std::vector<float> gram(static_cast<size_t>(qb_max * db_max));
  std::vector<float> q_norm(static_cast<size_t>(qb_max));
  std::vector<TopList> lists(static_cast<size_t>(qb_max));

  for (int64_t q0 = 0; q0 < nq; q0 += qblock) {
    ctx.check_stop();
    ctx.report("kNN", double(q0), double(nq));
    const int64_t q1 = std::min(nq, q0 + qblock), nb = q1 - q0;
    for (int64_t i = 0; i < nb; ++i) {
      q_norm[size_t(i)] = float(squared_norm(queries.row(q0 + i), dim));
      lists[size_t(i)] = TopList{cand_d.data() + i * cap, cand_i.data() + i * cap, 0, cap};
    }
    const float* qn = q_norm.data();
    for (int64_t d0 = 0; d0 < ndb; d0 += dblock) {
      const int64_t d1 = std::min(ndb, d0 + dblock), nd = d1 - d0;
      // gram[i][j] = q_i . db_j, straight from BLAS (OpenBLAS, OpenMP threads).
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(nb), int(nd), int(dim), 1.0f,
                  queries.row(q0), int(dim), db.row(d0), int(dim), 0.0f, gram.data(), int(nd));
      const float* gp = gram.data();
#pragma omp parallel for schedule(dynamic, 16)
      for (int64_t i = 0; i < nb; ++i) {
        const float* grow = gp + i * nd;
        TopList& list = lists[size_t(i)];
        const float base = qn[i];
        for (int64_t j = 0; j < nd; ++j) list.offer(base + dn[d0 + j] - 2.0f * grow[j], d0 + j);
      }
    }
    // Exact re-ranking of the candidates in double precision.
#pragma omp parallel
    {
      std::vector<std::pair<double, int64_t>> exact(static_cast<size_t>(cap));
#pragma omp for schedule(dynamic, 16)
      for (int64_t i = 0; i < nb; ++i) {
        const TopList& list = lists[size_t(i)];
        const float* qrow = queries.row(q0 + i);
        for (int64_t c = 0; c < list.size; ++c) {
          exact[size_t(c)] = {exact_sq_l2(qrow, db.row(list.idx[c]), dim), list.idx[c]};
        }
        std::sort(exact.begin(), exact.begin() + list.size);
        int64_t* prow = out.preds.row(q0 + i);
        float* drow = out.dists.row(q0 + i);
        double* xrow = exact_out ? exact_out->data() + (q0 + i) * k : nullptr;
        for (int64_t c = 0; c < k; ++c) {
          prow[c] = exact[size_t(c)].second;
          drow[c] = float(exact[size_t(c)].first);
          if (xrow) xrow[c] = exact[size_t(c)].first;
        }
      }
    }
  }
  ctx.report("kNN", double(nq), double(nq));
  return out;
}

void validate_retrieval(const Retrieval& r, int64_t num_queries, int64_t num_db,
                        const std::string& what) {
  if (r.preds.rows != num_queries) {
    throw StunError(what + ": preds has " + std::to_string(r.preds.rows) + " rows, expected " +
                    std::to_string(num_queries) + " (one per query)");
  }
  if (r.dists.rows != r.preds.rows || r.dists.cols != r.preds.cols) {
    throw StunError(what + ": dists has shape " + r.dists.shape() + " but preds has shape " +
                    r.preds.shape());
  }
  for (int64_t v : r.preds.data) {
    if (v < 0 || v >= num_db) {
      throw StunError(what + ": preds holds index " + std::to_string(v) +
                      ", outside the database (0.." + std::to_string(num_db - 1) + ")");
    }
  }
  for (float v : r.dists.data) {
    if (std::isnan(v)) throw StunError(what + ": dists holds NaN");
  }
}

}  // namespace stun
