#pragma once
// Data behind the figures that is not a metric: which queries the galleries
// show, the histogram spread of the query images, the missing images, and
// the weighted trend lines of the per-bin panel. No Qt: the GUI and the
// headless report both draw from it.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/eval/binning.h"
#include "core/eval/evaluation.h"
#include "core/io/place_dataset.h"
#include "core/util/progress.h"

namespace stun {

// The `count` evaluated queries with the lowest u (most_uncertain = false)
// or the highest u, from the extreme inward; ties by lower query index.
// Empty when the method has no uncertainty.
std::vector<int64_t> extreme_queries(const MethodEvaluation& e, int count, bool most_uncertain);

struct QueryImageStats {
  std::vector<double> hs;            // per query (all Nq); NaN when not computed or unreadable
  std::vector<std::string> missing;  // paths of the query images that could not be read
};

// Histogram spread of each of `queries` (indices into d.q_images), read from
// d.q_root in parallel. A missing or undecodable image is listed, not thrown.
QueryImageStats query_image_stats(const PlaceDataset& d, const std::vector<int64_t>& queries,
                                  const JobContext& ctx = {});

// Mean of values[q] over each bin's members, NaN values skipped; NaN for a
// bin with no value.
std::vector<double> mean_per_bin(const Bins& b, const std::vector<double>& values);

// Weighted least-squares line y = slope * x + intercept; points with a NaN y
// or a zero weight are skipped. Invalid with fewer than two distinct x.
struct LinearTrend {
  double slope = 0.0, intercept = 0.0;
  bool valid = false;
  double at(double x) const { return slope * x + intercept; }
};
LinearTrend weighted_trend(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& w);

}  // namespace stun
