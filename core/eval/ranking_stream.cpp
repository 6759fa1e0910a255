#include "core/eval/ranking_stream.h"

#include <algorithm>
#include <utility>

#include "core/eval/mls.h"
#include "core/util/error.h"

namespace stun {

RankingStream::RankingStream(const MatrixF& queries, const MatrixF& q_sigma_sq, RankingScore score,
                             int64_t k)
    : queries_(queries), q_sigma_sq_(q_sigma_sq), score_(score), k_(k) {
  if (k < 1) throw StunError("ranking: K must be at least 1");
  if (score == RankingScore::kMls &&
      (q_sigma_sq.rows != queries.rows || q_sigma_sq.cols != queries.cols)) {
    throw StunError("MLS ranking: query sigma_sq is " + q_sigma_sq.shape() + ", expected " +
                    queries.shape() + " (a variance per dimension)");
  }
  best_d_.assign(size_t(queries.rows * k), 0.0);
  best_i_.assign(best_d_.size(), 0);
}

void RankingStream::add(const MatrixF& mu, const MatrixF& sigma_sq, const JobContext& ctx) {
  add_at(seen_, mu, sigma_sq, ctx);
}

void RankingStream::add_at(int64_t first_row, const MatrixF& mu, const MatrixF& sigma_sq,
                           const JobContext& ctx) {
  if (mu.rows == 0) return;
  if (mu.cols != queries_.cols) {
    throw StunError("ranking: database rows have D = " + std::to_string(mu.cols) +
                    " but the queries have D = " + std::to_string(queries_.cols));
  }
  // The block's own K best, exact, with indices within the block. Progress
  // is the caller's: a block is one step of a longer job.
  JobContext quiet;
  quiet.stop = ctx.stop;
  std::vector<double> exact;
  Retrieval block;
  if (score_ == RankingScore::kL2) {
    KnnOptions ko;
    ko.k = k_;
    block = knn_search_exact(mu, queries_, ko, &exact, quiet);
  } else {
    MlsOptions mo;
    mo.k = k_;
    block = mls_search_exact(mu, sigma_sq, queries_, q_sigma_sq_, mo, &exact, quiet);
  }
  merge_lists(exact.data(), block.preds.data.data(), block.k(), first_row);
  seen_ += mu.rows;
}

RankingStream::Kept RankingStream::kept() const {
  Kept k;
  k.rows_seen = seen_;
  k.kept = kept_;
  const int64_t nq = queries_.rows;
  k.dists.resize(size_t(nq * kept_));
  k.rows.resize(k.dists.size());
  for (int64_t q = 0; q < nq; ++q) {
    std::copy_n(best_d_.begin() + q * k_, kept_, k.dists.begin() + q * kept_);
    std::copy_n(best_i_.begin() + q * k_, kept_, k.rows.begin() + q * kept_);
  }
  return k;
}

void RankingStream::merge(const Kept& other) {
  STUN_CHECK(int64_t(other.dists.size()) == queries_.rows * other.kept &&
                 other.rows.size() == other.dists.size(),
             "RankingStream::merge: another stream's K best must cover the same queries");
  merge_lists(other.dists.data(), other.rows.data(), other.kept, 0);
  seen_ += other.rows_seen;
}

void RankingStream::merge_lists(const double* dists, const int64_t* rows, int64_t bk,
                                int64_t row_offset) {
  const int64_t nq = queries_.rows;
  const int64_t kept = std::min(k_, kept_ + bk);
  // Per query, by (distance, row): the kept list (lower rows) wins ties.
  std::vector<double> d(static_cast<size_t>(kept));
  std::vector<int64_t> idx(static_cast<size_t>(kept));
  for (int64_t q = 0; q < nq; ++q) {
    const double* ad = best_d_.data() + q * k_;
    const int64_t* ai = best_i_.data() + q * k_;
    const double* bd = dists + q * bk;
    const int64_t* bi = rows + q * bk;
    int64_t a = 0, b = 0;
    for (int64_t c = 0; c < kept; ++c) {
      const bool take_a = b >= bk || (a < kept_ && std::make_pair(ad[a], ai[a]) <
                                                       std::make_pair(bd[b], bi[b] + row_offset));
      d[size_t(c)] = take_a ? ad[a] : bd[b];
      idx[size_t(c)] = take_a ? ai[a++] : bi[b++] + row_offset;
    }
    std::copy(d.begin(), d.end(), best_d_.begin() + q * k_);
    std::copy(idx.begin(), idx.end(), best_i_.begin() + q * k_);
  }
  kept_ = kept;
}

Retrieval RankingStream::result() const {
  if (seen_ == 0) throw StunError("ranking: the database is empty");
  const int64_t nq = queries_.rows;
  Retrieval r;
  r.preds = MatrixI64(nq, kept_);
  r.dists = MatrixF(nq, kept_);
  for (int64_t q = 0; q < nq; ++q) {
    for (int64_t c = 0; c < kept_; ++c) {
      r.preds(q, c) = best_i_[size_t(q * k_ + c)];
      r.dists(q, c) = float(best_d_[size_t(q * k_ + c)]);
    }
  }
  return r;
}

}  // namespace stun
