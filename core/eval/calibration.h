#pragma once
// Expected and maximum calibration error of a metric over uncertainty bins.

#include <vector>

#include "core/eval/binning.h"
#include "core/eval/recognition.h"

namespace stun {

enum class ConfidenceKind {
  Rank,   // C_i = (M-1-i)/(M-1): the STUN targets (headline)
  Value,  // mean over the bin of 1 - (u - min u)/(max u - min u) (variant)
};

struct Calibration {
  MetricSpec metric;
  std::vector<double> per_bin;  // metric on each bin's queries; NaN for an empty bin
  std::vector<double> target;   // confidence per bin
  double ece = 0.0;             // sum over non-empty bins of |B_i|/N * |m(B_i) - C_i|
  double mce = 0.0;             // max over non-empty bins of |m(B_i) - C_i|
};

// `num_evaluated` is N, the number of evaluated queries (left-out ones count).
// ConfidenceKind::Value also needs `u` and the evaluated `queries`: min u and
// max u are taken over all of them, left-out queries included.
Calibration calibrate(const MetricSpec& m, const Bins& bins, const Retrieval& r, const Positives& p,
                      int64_t num_evaluated, ConfidenceKind conf = ConfidenceKind::Rank,
                      const std::vector<double>* u = nullptr,
                      const std::vector<int64_t>* queries = nullptr);

// Value-based confidence per bin (NaN for an empty bin).
std::vector<double> value_confidence(const Bins& bins, const std::vector<double>& u,
                                     const std::vector<int64_t>& queries);

}  // namespace stun
