#include "core/jobs/database_stats.h"

#include <algorithm>
#include <cmath>

#include "core/eval/positives.h"
#include "core/util/error.h"

namespace stun {

DatabaseStats database_stats(const PlaceDataset& d, const Retrieval& r, const MethodEvaluation& e,
                             const std::vector<double>* nearest_query_m) {
  if (r.num_queries() != d.num_queries() || r.k() < 1) {
    throw StunError("the retrieval has " + std::to_string(r.num_queries()) + " x " +
                    std::to_string(r.k()) + " entries for " + std::to_string(d.num_queries()) +
                    " queries");
  }
  const size_t n = size_t(d.num_db());
  DatabaseStats s;
  s.top1.assign(n, 0);
  s.wrong_top1.assign(n, 0);
  s.mean_u.assign(n, std::nan(""));
  std::vector<double> sum_u(n, 0.0);
  for (int64_t q : e.queries) {
    const int64_t db = r.preds(q, 0);
    if (db < 0 || db >= int64_t(n)) continue;
    ++s.top1[size_t(db)];
    if (!e.correct[size_t(q)]) ++s.wrong_top1[size_t(db)];
    if (e.has_uncertainty) sum_u[size_t(db)] += e.u[size_t(q)];
  }
  if (e.has_uncertainty) {
    for (size_t i = 0; i < n; ++i)
      if (s.top1[i] > 0) s.mean_u[i] = sum_u[i] / double(s.top1[i]);
  }
  if (nearest_query_m && nearest_query_m->size() != n) {
    throw StunError("the nearest-query distances have " + std::to_string(nearest_query_m->size()) +
                    " entries for " + std::to_string(n) + " database images");
  }
  s.nearest_query_m = nearest_query_m ? *nearest_query_m : nearest_metres(d.utm_db, d.utm_q);
  return s;
}

std::vector<Retriever> queries_retrieving(const Retrieval& r, const MethodEvaluation& e, int64_t db,
                                          int64_t k) {
  std::vector<Retriever> out;
  const int64_t depth = std::min(k, r.k());
  for (int64_t q : e.queries) {
    for (int64_t j = 0; j < depth; ++j) {
      if (r.preds(q, j) == db) {
        out.push_back({q, int(j + 1)});
        break;
      }
    }
  }
  return out;
}

std::vector<int64_t> hubness_histogram(const std::vector<int64_t>& top1) {
  const int64_t max = top1.empty() ? 0 : *std::max_element(top1.begin(), top1.end());
  std::vector<int64_t> count(size_t(max + 1), 0);
  for (int64_t c : top1) ++count[size_t(c)];
  return count;
}

}  // namespace stun
