#pragma once
// The database side of a method's retrieval: how often each database image
// is an evaluated query's top-1, how often wrongly (a distractor), its
// metres to the nearest query, and the mean uncertainty of the queries whose
// top-1 it is; the queries that have it in their top-k; the hubness
// histogram (how many images are the top-1 of exactly c queries).

#include <cstdint>
#include <vector>

#include "core/eval/evaluation.h"
#include "core/eval/knn.h"
#include "core/io/place_dataset.h"

namespace stun {

struct DatabaseStats {
  std::vector<int64_t> top1, wrong_top1;  // per database image, over evaluated queries
  std::vector<double> nearest_query_m;    // metres to the nearest query
  std::vector<double> mean_u;             // NaN: no query's top-1, or no uncertainty
};

// Throws StunError when the retrieval and the dataset disagree in size.
// `nearest_query_m`, when given, is nearest_metres(d.utm_db, d.utm_q): the
// same for every method of a run, so a viewer computes it once.
DatabaseStats database_stats(const PlaceDataset& d, const Retrieval& r, const MethodEvaluation& e,
                             const std::vector<double>* nearest_query_m = nullptr);

struct Retriever {
  int64_t query = 0;
  int rank = 0;  // 1-based rank of the database image in the query's list
};

// The evaluated queries that have database image `db` within their top `k`,
// in query order.
std::vector<Retriever> queries_retrieving(const Retrieval& r, const MethodEvaluation& e, int64_t db,
                                          int64_t k);

// count[c]: the number of database images that are the top-1 of exactly c
// queries, for c = 0 .. max.
std::vector<int64_t> hubness_histogram(const std::vector<int64_t>& top1);

}  // namespace stun
