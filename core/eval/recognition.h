#pragma once
// Recognition metrics (docs/metrics.md "Recall@N", "mAP@N", "Average
// precision") over a set of (non-culled) queries.

#include <cstdint>
#include <string>
#include <vector>

#include "core/eval/knn.h"
#include "core/eval/positives.h"

namespace stun {

// One of the metrics a bin can be scored with: recall@n, mAP@n or AP.
struct MetricSpec {
  enum class Kind { Recall, Map, Ap };
  Kind kind = Kind::Recall;
  int n = 1;  // unused for Ap

  std::string name() const;        // "recall@1", "map@5", "ap"
  std::string short_name() const;  // "r@1", "mAP@5", "AP"
  // Parses "recall@1", "r@1", "map@5", "mAP@5", "ap"; throws StunError.
  static MetricSpec parse(const std::string& text);
  bool operator==(const MetricSpec& o) const {
    return kind == o.kind && (kind == Kind::Ap || n == o.n);
  }
};

// recall@n for each n, mAP@n for each n, then AP: the seven metrics for 1/5/10.
std::vector<MetricSpec> standard_metrics(const std::vector<int>& n_values);

// Whether preds[q][0] is a positive of q.
bool top1_correct(const Retrieval& r, const Positives& p, int64_t q);

// Fraction of `queries` with a positive among their first n predictions.
double recall_at(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries,
                 int n);

// Mean of AP@n(q) over `queries` (docs/metrics.md "mAP@N"); mAP@1 == recall@1.
double map_at(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries, int n);

// AP@n of one query.
double average_precision_at(const Retrieval& r, const Positives& p, int64_t q, int n);

// The STUN threshold PR curve of the top-1 decision and its area.
struct PrCurve {
  std::vector<double> thresholds;  // kept thresholds, increasing
  std::vector<double> recall;
  std::vector<double> precision;
  double ap = 0.0;
};
PrCurve threshold_pr(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries,
                     int num_thresholds = 100);

// Standard ranked average precision of the top-1 decision: queries sorted by
// top-1 distance, precision at each correct one, averaged over correct ones.
double ranked_ap(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries);

// Any metric by spec. Throws StunError when n exceeds the retrieval's K.
double metric_value(const MetricSpec& m, const Retrieval& r, const Positives& p,
                    const std::vector<int64_t>& queries);

}  // namespace stun
