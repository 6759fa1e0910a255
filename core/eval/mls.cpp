#include "core/eval/mls.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/util/eigen.h"
#include "core/util/error.h"

namespace stun {

double mls_score(const float* mu1, const float* s1, const float* mu2, const float* s2, int64_t d) {
  // -sum over dimensions of (mu1 - mu2)^2 / v + log v, v = s1 + s2, in double.
  // Lazy expressions: nothing is allocated in this innermost loop of MLS retrieval.
  const auto v =
      eigen_vector(s1, d).cast<double>().array() + eigen_vector(s2, d).cast<double>().array();
  const auto diff =
      eigen_vector(mu1, d).cast<double>().array() - eigen_vector(mu2, d).cast<double>().array();
  return -(diff.square() / v + v.log()).sum();
}

namespace {

void check_shapes(const MatrixF& mu, const MatrixF& s, const std::string& what) {
  if (s.rows != mu.rows || s.cols != mu.cols) {
    throw StunError("MLS retrieval: " + what + " sigma_sq is " + s.shape() + ", expected " +
                    mu.shape() + " (a variance per dimension)");
  }
  for (float v : s.data) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw StunError("MLS retrieval: " + what + " sigma_sq holds a value that is not positive");
    }
  }
}

// Sorted (by -MLS ascending, then index) list of at most k candidates.
struct TopK {
  std::vector<std::pair<double, int64_t>> items;
  size_t k;
  void offer(double dist, int64_t idx) {
    if (items.size() == k && !(std::make_pair(dist, idx) < items.back())) return;
    const auto pos = std::lower_bound(items.begin(), items.end(), std::make_pair(dist, idx));
    items.insert(pos, {dist, idx});
    if (items.size() > k) items.pop_back();
  }
};

}  // namespace

Retrieval mls_search(const MatrixF& db_mu, const MatrixF& db_sigma_sq, const MatrixF& q_mu,
                     const MatrixF& q_sigma_sq, const MlsOptions& opt, const JobContext& ctx) {
  return mls_search_exact(db_mu, db_sigma_sq, q_mu, q_sigma_sq, opt, nullptr, ctx);
}

Retrieval mls_search_exact(const MatrixF& db_mu, const MatrixF& db_sigma_sq, const MatrixF& q_mu,
                           const MatrixF& q_sigma_sq, const MlsOptions& opt,
                           std::vector<double>* exact, const JobContext& ctx) {
  if (db_mu.cols != q_mu.cols) {
    throw StunError("MLS retrieval: database D = " + std::to_string(db_mu.cols) +
                    " but queries D = " + std::to_string(q_mu.cols));
  }
  check_shapes(db_mu, db_sigma_sq, "database");
  check_shapes(q_mu, q_sigma_sq, "query");
  if (opt.k < 1) throw StunError("MLS retrieval: K must be at least 1");
  const int64_t nq = q_mu.rows, ndb = db_mu.rows, d = q_mu.cols;
  const int64_t k = std::min(opt.k, ndb);
  // 0 in KnnOptions: the blocks MLS has always used.
  const int64_t qb = opt.query_block > 0 ? opt.query_block : 1024;
  const int64_t dbb = opt.db_block > 0 ? opt.db_block : 16384;
  Retrieval r;
  r.preds = MatrixI64(nq, k);
  r.dists = MatrixF(nq, k);
  if (exact) exact->assign(size_t(nq * k), 0.0);
  if (nq == 0 || k == 0) return r;
  const int64_t blocks = (nq + qb - 1) / qb;
  std::atomic<int64_t> done{0};
  std::atomic<bool> stop{false};
#pragma omp parallel for schedule(dynamic)
  for (int64_t b = 0; b < blocks; ++b) {
    if (stop.load()) continue;
    const int64_t q0 = b * qb, q1 = std::min(nq, q0 + qb);
    std::vector<TopK> tops(size_t(q1 - q0), TopK{{}, size_t(k)});
    for (int64_t d0 = 0; d0 < ndb; d0 += dbb) {
      const int64_t d1 = std::min(ndb, d0 + dbb);
      for (int64_t q = q0; q < q1; ++q) {
        TopK& top = tops[size_t(q - q0)];
        for (int64_t j = d0; j < d1; ++j) {
          top.offer(-mls_score(q_mu.row(q), q_sigma_sq.row(q), db_mu.row(j), db_sigma_sq.row(j), d),
                    j);
        }
      }
    }
    for (int64_t q = q0; q < q1; ++q) {
      const auto& items = tops[size_t(q - q0)].items;
      for (int64_t i = 0; i < k; ++i) {
        r.preds(q, i) = items[size_t(i)].second;
        r.dists(q, i) = float(items[size_t(i)].first);
        if (exact) (*exact)[size_t(q * k + i)] = items[size_t(i)].first;
      }
    }
    done += q1 - q0;
    // Progress and the stop check from one thread only (callbacks need not be thread-safe).
#ifdef _OPENMP
    const bool master = omp_get_thread_num() == 0;
#else
    const bool master = true;
#endif
    if (master) {
      ctx.report("MLS ranking", double(done.load()), double(nq));
      if (ctx.stop && ctx.stop()) stop = true;
    }
  }
  ctx.check_stop();
  ctx.report("MLS ranking", double(nq), double(nq));
  return r;
}

}  // namespace stun
