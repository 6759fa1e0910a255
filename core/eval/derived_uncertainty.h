#pragma once
// Training-free per-query uncertainties from a retrieval alone
// (docs/metrics.md "Derived uncertainties"; Zaffar et al., CVPR
// 2024, "On the estimation of image-matching uncertainty in visual place
// recognition", and its baselines). Larger means more uncertain, as for a
// learned sigma^2.
//
// `dists` holds squared L2 distances, as the run file stores them; d_i
// below is the unsquared distance sqrt(dists[i]) to the i-th match.
//   l2   u = d_1.
//   pa   u = d_1 / d_2, in [0, 1] for sorted distances; d_2 = 0 gives 1 (the
//        two best matches are exact duplicates of the query descriptor).
//        Not defined for K < 2.
//   sue  with the top K_s = min(k, K) matches: weights exp(-slope * d_i)
//        normalised to sum to 1 (computed as exp(-slope * (d_i - d_1)),
//        identical after normalising and free of underflow), the weighted
//        mean position m, and u = (sum w_i min(cap, dx_i)^2 + sum w_i
//        min(cap, dy_i)^2) / 2 with (dx_i, dy_i) = x_i - m in metres: the cap
//        applies to the signed offset, as in SUE's released code.
//        SueOptions::squared puts the squared distances in the weights
//        instead: what SUE's released script computes when it reads STUN's
//        result pickle, whose distances are faiss's squared L2.

#include <string>
#include <vector>

#include "core/eval/knn.h"
#include "core/util/matrix.h"

namespace stun {

enum class DerivedKind { L2, PA, SUE };

// "l2", "pa", "sue".
std::string to_string(DerivedKind k);
// A comma-separated list of kinds ("l2,pa,sue"), "all" for the three, or
// "none" for an empty list. Throws StunError naming an unknown kind.
std::vector<DerivedKind> parse_derived_kinds(const std::string& text);
// The smallest K a kind is defined for: 1 for l2 and sue, 2 for pa.
int64_t derived_min_k(DerivedKind k);

struct SueOptions {
  int64_t k = 10;        // nearest neighbours K_s (SUE's num_NN); fewer when K is smaller
  double slope = 350.0;  // of the weights, on L2 distances of L2-normalised descriptors
  double cap_m = 500.0;  // cap of each signed offset; <= 0: no cap
  bool squared = false;  // weights on squared distances (SUE's script on faiss output)
};

// One value per query (row of `r`). Throw StunError when K is too small
// for the kind (pa: K < 2) or (sue) a database index has no position.
std::vector<double> l2_uncertainty(const Retrieval& r);
std::vector<double> pa_uncertainty(const Retrieval& r);
std::vector<double> sue_uncertainty(const Retrieval& r, const MatrixD& utm_db,
                                    const SueOptions& opt = {});
std::vector<double> derived_uncertainty(DerivedKind kind, const Retrieval& r, const MatrixD& utm_db,
                                        const SueOptions& opt = {});

}  // namespace stun
