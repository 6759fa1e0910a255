#include "core/eval/knn.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {
namespace {

// Extra candidates kept per query beyond K, so that rounding in the BLAS
// expansion cannot push a true neighbour out before the exact re-ranking.
constexpr int64_t kCandidateSlack = 8;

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

at::Tensor view_rows(const MatrixF& m, int64_t begin, int64_t end) {
  // from_blob on the caller's storage: read only, never written.
  return at::from_blob(const_cast<float*>(m.row(begin)), {end - begin, m.cols}, at::kFloat);
}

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
  if (db.rows == 0) throw StunError("kNN: the database is empty");
  if (db.cols != queries.cols) {
    throw StunError("kNN: database descriptors have D = " + std::to_string(db.cols) +
                    " but query descriptors have D = " + std::to_string(queries.cols));
  }
  if (opt.k < 1) throw StunError("kNN: K must be at least 1");
  const int64_t nq = queries.rows, ndb = db.rows, dim = db.cols;
  const int64_t k = std::min(opt.k, ndb);
  const int64_t cap = std::min(ndb, k + kCandidateSlack);
  const int64_t qblock = std::max<int64_t>(1, opt.query_block);
  const int64_t dblock = std::max<int64_t>(1, opt.db_block);

  Retrieval out;
  out.preds = MatrixI64(nq, k);
  out.dists = MatrixF(nq, k);
  if (nq == 0) return out;

  c10::InferenceMode guard;
  at::Tensor db_all = view_rows(db, 0, ndb);
  // Squared norms of the database rows, accumulated in double.
  std::vector<float> db_norm(static_cast<size_t>(ndb));
  at::parallel_for(0, ndb, 256, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) db_norm[size_t(i)] = float(squared_norm(db.row(i), dim));
  });
  const float* dn = db_norm.data();

  std::vector<float> cand_d(size_t(std::min(qblock, nq) * cap));
  std::vector<int64_t> cand_i(cand_d.size());
  at::Tensor gram = at::empty({std::min(qblock, nq), std::min(dblock, ndb)}, at::kFloat);

  for (int64_t q0 = 0; q0 < nq; q0 += qblock) {
    ctx.check_stop();
    ctx.report("kNN", double(q0), double(nq));
    const int64_t q1 = std::min(nq, q0 + qblock), nb = q1 - q0;
    at::Tensor qt = view_rows(queries, q0, q1);
    std::vector<float> q_norm(static_cast<size_t>(nb));
    for (int64_t i = 0; i < nb; ++i)
      q_norm[size_t(i)] = float(squared_norm(queries.row(q0 + i), dim));
    const float* qn = q_norm.data();
    std::vector<TopList> lists(static_cast<size_t>(nb));
    for (int64_t i = 0; i < nb; ++i) {
      lists[size_t(i)] = TopList{cand_d.data() + i * cap, cand_i.data() + i * cap, 0, cap};
    }
    for (int64_t d0 = 0; d0 < ndb; d0 += dblock) {
      const int64_t d1 = std::min(ndb, d0 + dblock), nd = d1 - d0;
      at::Tensor g = gram.narrow(0, 0, nb).narrow(1, 0, nd);
      if (!g.is_contiguous()) g = at::empty({nb, nd}, at::kFloat);
      at::mm_out(g, qt, db_all.narrow(0, d0, nd).t());
      const float* gp = g.data_ptr<float>();
      at::parallel_for(0, nb, 16, [&](int64_t i0, int64_t i1) {
        for (int64_t i = i0; i < i1; ++i) {
          const float* grow = gp + i * nd;
          TopList& list = lists[size_t(i)];
          const float base = qn[i];
          for (int64_t j = 0; j < nd; ++j) {
            list.offer(base + dn[d0 + j] - 2.0f * grow[j], d0 + j);
          }
        }
      });
    }
    // Exact re-ranking of the candidates in double precision.
    at::parallel_for(0, nb, 16, [&](int64_t i0, int64_t i1) {
      std::vector<std::pair<double, int64_t>> exact(static_cast<size_t>(cap));
      for (int64_t i = i0; i < i1; ++i) {
        const TopList& list = lists[size_t(i)];
        const float* qrow = queries.row(q0 + i);
        for (int64_t c = 0; c < list.size; ++c) {
          exact[size_t(c)] = {exact_sq_l2(qrow, db.row(list.idx[c]), dim), list.idx[c]};
        }
        std::sort(exact.begin(), exact.begin() + list.size);
        int64_t* prow = out.preds.row(q0 + i);
        float* drow = out.dists.row(q0 + i);
        for (int64_t c = 0; c < k; ++c) {
          prow[c] = exact[size_t(c)].second;
          drow[c] = float(exact[size_t(c)].first);
        }
      }
    });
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
