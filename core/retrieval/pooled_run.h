#pragma once
// Runs pooled from several places (MSLS cities): the text attribute "city"
// of the database and of the queries partitions the run. Each query's
// positives and retrieval lie within its own city (UTM coordinates of
// different cities are in different zones and may coincide), so a pooled
// run's metrics are those of the cities' queries taken together, and each
// city's run can be taken out of it exactly.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/io/run_file.h"
#include "core/util/progress.h"

namespace stun {

inline constexpr const char* kCityAttribute = "city";

struct Partition {
  std::vector<std::string> names;           // in order of first appearance
  std::vector<std::vector<int64_t>> db, q;  // indices per group
};

// The run's partition by "city" when both sides have that text attribute
// and it has at least two values; otherwise none. Throws StunError when
// only one side has it, or a city has queries but no database images.
std::optional<Partition> partition_of(const PlaceDataset& d);

// Pools the cities' runs (same methods, kinds and dimensions, in the same
// order) into one: images, descriptors and retrieval concatenated with the
// database indices offset, the attribute "city" added on both sides, and
// attributes that not every city has dropped. Throws StunError naming the
// city that does not match.
RunFile pool_runs(const std::vector<std::pair<std::string, RunFile>>& cities);

// City g of a pooled run, as if it had been embedded alone. Throws
// StunError when a query's retrieval leaves its city.
RunFile city_run(const RunFile& pooled, const Partition& p, size_t g);

// A slice of `run`: the queries `queries` (indices, in that order, each
// once) with the whole database, their positives, descriptors, variances,
// rankings, derived uncertainties and attribute values. What the GUI's
// slice control evaluates. Throws StunError for an index out of range or
// given twice.
RunFile query_slice(const RunFile& run, const std::vector<int64_t>& queries);

// Positives at `radius_m`, within each query's own group when `p` is set.
Positives partitioned_positives(const PlaceDataset& d, const std::optional<Partition>& p,
                                double radius_m, const JobContext& ctx = {});

// kNN within each query's own group when `p` is set (K: the smallest of
// opt.k and every group's database size).
Retrieval partitioned_knn(const MatrixF& db, const MatrixF& q, const KnnOptions& opt,
                          const std::optional<Partition>& p, const JobContext& ctx = {});

}  // namespace stun
