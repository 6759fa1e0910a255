#pragma once
// Scalar per-query uncertainty from per-dimension variances.

#include <string>
#include <vector>

#include "core/eval/knn.h"
#include "core/util/matrix.h"

namespace stun {

enum class Reduction {
  MeanSigmaSq,     // mean of sigma^2 (default, the paper's)
  MeanSigma,       // mean of sqrt(sigma^2)
  MeanLogSigmaSq,  // mean of log sigma^2
  HarmonicMean,    // Ds / sum(1 / sigma^2)
};

std::string to_string(Reduction r);
Reduction parse_reduction(const std::string& text);  // throws StunError

// u[q] for every row of sigma_sq (N x Ds, Ds >= 1).
std::vector<double> scalar_uncertainty(const MatrixF& sigma_sq,
                                       Reduction r = Reduction::MeanSigmaSq);

// Viewer's pair uncertainty: mean over d of sigma_sq_q[q] + sigma_sq_db[preds[q][rank]].
double pair_uncertainty(const MatrixF& q_sigma_sq, const MatrixF& db_sigma_sq, const Retrieval& r,
                        int64_t q, int64_t rank = 0);

// How much a set of per-query uncertainties varies, scale-free:
// ln(p90 / p10) of `u` (positive values; nearest-rank percentiles). It is
// the log-ratio of the uncertainty of a fairly uncertain query to that of a
// fairly certain one, the same for sigma^2 in [1, 1.001] as for sigma^2 in
// [1e-3, 1.001e-3]. Returns +inf when p10 <= 0 < p90 (spread by any
// measure) and 0 for fewer than two values or p90 <= 0.
double uncertainty_spread(std::vector<double> u);

// Below this spread the uncertainty counts as collapsed: the middle 80% of
// queries differ by less than 1% in sigma^2, so any ranking by it rests on
// differences in the fourth significant digit. For scale: the released
// loss's informative range (docs/method.md "Student loss") is sigma^2 in
// [1, e^0.08], a spread of 0.08; the demo student that started at its
// trained teacher's weights had every sigma^2 in [1.0000, 1.0012].
constexpr double kCollapsedSpread = 0.01;

}  // namespace stun
