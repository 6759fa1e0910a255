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

}  // namespace stun
