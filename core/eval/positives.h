#pragma once
// Ground truth: for each query, the database images within a radius on UTM.

#include <cstdint>
#include <vector>

#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

// P[q] for every query in CSR form; each row's indices ascend.
struct Positives {
  std::vector<int64_t> offsets{0};  // size Nq + 1
  std::vector<int64_t> indices;

  int64_t num_queries() const { return offsets.empty() ? 0 : int64_t(offsets.size()) - 1; }
  int64_t count(int64_t q) const { return offsets[size_t(q + 1)] - offsets[size_t(q)]; }
  const int64_t* begin(int64_t q) const { return indices.data() + offsets[size_t(q)]; }
  const int64_t* end(int64_t q) const { return indices.data() + offsets[size_t(q + 1)]; }
  // Whether database index `db` is a positive of query q (binary search).
  bool contains(int64_t q, int64_t db) const;
};

// Exact: every database index whose position is within `radius_m` (Euclidean,
// <= radius) of the query, found through a k-d tree. utm_* are N x 2
// (easting, northing).
Positives positives_within_radius(const MatrixD& utm_db, const MatrixD& utm_q, double radius_m,
                                  const JobContext& ctx = {});

// Metres from each row of `from` to the nearest row of `to` (both N x 2 UTM),
// through the same k-d tree; +inf for every row when `to` is empty.
std::vector<double> nearest_metres(const MatrixD& from, const MatrixD& to);

// Checks the CSR structure against Nq and Ndb; throws StunError naming `what`.
void validate_positives(const Positives& p, int64_t num_queries, int64_t num_db,
                        const std::string& what);

// Queries with at least one positive, ascending. The others are culled.
std::vector<int64_t> evaluated_queries(const Positives& p);

}  // namespace stun
