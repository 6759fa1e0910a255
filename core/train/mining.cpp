#include "core/train/mining.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/util/error.h"

namespace stun {
namespace {

uint64_t mix(uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double distance(const float* a, const float* b, int64_t d) {
  double s = 0.0;
  for (int64_t j = 0; j < d; ++j) {
    const double t = double(a[j]) - double(b[j]);
    s += t * t;
  }
  return std::sqrt(s);
}

}  // namespace

TupleMiner::TupleMiner(const PlaceDataset& train, const MiningConfig& config)
    : config_(config), num_db_(train.num_db()) {
  if (config.negatives_per_tuple < 1 || config.nearest_negatives < 1 ||
      config.random_negatives < 0) {
    throw StunError("mining: negatives per tuple and nearest negatives must be at least 1");
  }
  nontrivial_ = positives_within_radius(train.utm_db, train.utm_q, train.stun_radius());
  within_pos_thr_ = positives_within_radius(train.utm_db, train.utm_q, train.pos_dist_thr);
  train_queries_ = evaluated_queries(nontrivial_);
  if (train_queries_.empty()) {
    throw StunError("training split '" + train.split +
                    "' has no query with a database image within " +
                    std::to_string(train.stun_radius()) + " m: nothing to train on");
  }
  remembered_.assign(size_t(train.num_queries()), {});
}

void TupleMiner::set_remembered(std::vector<std::vector<int64_t>> r) {
  if (r.size() != remembered_.size())
    throw StunError("mining state does not match the training split");
  for (const auto& row : r) {
    for (int64_t i : row) {
      if (i < 0 || i >= num_db_)
        throw StunError("mining state holds a database index out of range");
    }
  }
  remembered_ = std::move(r);
}

MinedEpoch TupleMiner::mine(const MatrixF& db_mu, const MatrixF& q_mu, int64_t epoch,
                            const JobContext& ctx) {
  if (db_mu.rows != num_db_ || q_mu.rows != int64_t(remembered_.size()) ||
      db_mu.cols != q_mu.cols) {
    throw StunError("mining: cached embeddings have shapes " + db_mu.shape() + " and " +
                    q_mu.shape() + ", expected " + std::to_string(num_db_) + " x D and " +
                    std::to_string(remembered_.size()) + " x D");
  }
  const int64_t dim = q_mu.cols;
  const double slack = std::sqrt(config_.margin);
  std::vector<Tuple> found(train_queries_.size());
  std::vector<char> has(train_queries_.size(), 0);
  std::vector<std::vector<int64_t>> next_memory(remembered_.size());
  ctx.report("mining", 0, double(train_queries_.size()));
  at::parallel_for(0, int64_t(train_queries_.size()), 16, [&](int64_t i0, int64_t i1) {
    std::vector<std::pair<double, int64_t>> cand;
    for (int64_t t = i0; t < i1; ++t) {
      const int64_t q = train_queries_[size_t(t)];
      const float* qv = q_mu.row(q);
      // Positive: the non-trivial positive nearest in embedding space (ties: lower index).
      double d_pos = INFINITY;
      int64_t pos = -1;
      for (const int64_t* p = nontrivial_.begin(q); p != nontrivial_.end(q); ++p) {
        const double d = distance(qv, db_mu.row(*p), dim);
        if (d < d_pos) d_pos = d, pos = *p;
      }
      // Candidates: random potential negatives plus the remembered ones.
      std::vector<int64_t> ids = remembered_[size_t(q)];
      const int64_t available = num_db_ - within_pos_thr_.count(q);
      const int64_t want = std::min(config_.random_negatives, available);
      uint64_t state = mix(config_.seed ^ mix(uint64_t(epoch) * 0x100000001b3ULL + uint64_t(q)));
      std::vector<int64_t> drawn;
      if (2 * want >= available) {
        // Most potential negatives are wanted: enumerate them and pick `want`
        // by a partial Fisher-Yates shuffle.
        for (int64_t c = 0; c < num_db_; ++c) {
          if (!within_pos_thr_.contains(q, c)) drawn.push_back(c);
        }
        for (int64_t k = 0; k < want; ++k) {
          state = mix(state);
          const int64_t j = k + int64_t(state % uint64_t(int64_t(drawn.size()) - k));
          std::swap(drawn[size_t(k)], drawn[size_t(j)]);
        }
        drawn.resize(size_t(want));
      } else {
        // A few of many: draw distinct ones by rejection.
        std::unordered_set<int64_t> seen;
        while (int64_t(drawn.size()) < want) {
          state = mix(state);
          const int64_t c = int64_t(state % uint64_t(num_db_));
          if (!within_pos_thr_.contains(q, c) && seen.insert(c).second) drawn.push_back(c);
        }
      }
      ids.insert(ids.end(), drawn.begin(), drawn.end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      cand.clear();
      for (int64_t c : ids) cand.emplace_back(distance(qv, db_mu.row(c), dim), c);
      const size_t keep = std::min(cand.size(), size_t(config_.nearest_negatives));
      std::partial_sort(cand.begin(), cand.begin() + long(keep), cand.end());
      cand.resize(keep);
      Tuple tuple{q, pos, {}};
      for (const auto& [d, c] : cand) {
        const bool violating = config_.contrastive ? d < slack : d < d_pos + slack;
        if (!violating) continue;
        tuple.negatives.push_back(c);
        if (int64_t(tuple.negatives.size()) == config_.negatives_per_tuple) break;
      }
      if (!tuple.negatives.empty()) {
        next_memory[size_t(q)] = tuple.negatives;
        found[size_t(t)] = std::move(tuple);
        has[size_t(t)] = 1;
      } else {
        next_memory[size_t(q)] = remembered_[size_t(q)];
      }
    }
  });
  MinedEpoch out;
  out.training_queries = int64_t(train_queries_.size());
  for (size_t t = 0; t < found.size(); ++t) {
    if (has[t])
      out.tuples.push_back(std::move(found[t]));
    else
      ++out.skipped;
  }
  remembered_ = std::move(next_memory);
  ctx.report("mining", double(train_queries_.size()), double(train_queries_.size()));
  return out;
}

}  // namespace stun
